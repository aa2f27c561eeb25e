// The dictionary's options for one result, and the checks on the shapes it runs with.
#include <algorithm>

#include "core/parallel.hpp"
#include "run/detail/dictionary_stages.hpp"
#include "run/similarity_run.hpp"

namespace urbandict::run::detail {

dictionary::options dictionary_options(const algorithms::build_params& p, const tree_cut* cut) {
  dictionary::options o;
  o.compare = compare_options_from(p);
  o.eps = cut != nullptr ? cut->eps : p.eps.front();
  o.lambda = p.lambda;
  o.cluster_radius_max_m = p.cluster_radius_max_m;
  o.candidates = p.k;
  o.retire = p.local_search == algorithms::choice::local_search::retire;
  return o;
}

shape_checks::shape_checks(const geom::assembly& built, const geom::geos_context& geos, const dictionary_layer& layer, int threads)
    : m_built(built), m_geos(geos), m_layer(layer), m_slots(worker_count(threads)) {}

void shape_checks::attach(dictionary::options& o, double min_iou) {
  // A minimum IoU is checked in the queue itself, so the guarantee covers it too.
  if (min_iou > 0) {
    o.admissible = [this, min_iou](std::size_t word, std::size_t member, const similarity::comparison& c) { return admissible(word, member, c, min_iou); };
  }
  // Every instance is finally measured on the shapes too (the rays of the word as written
  // onto the structure, turned to the layer's axes: layer.layer_turn), so an independent check
  // of the written layers confirms each error.
  o.held_alignment = [this, compare = o.compare, eps = o.eps](std::size_t word, std::size_t member, const similarity::comparison& found, bool turns) {
    return held(word, member, found, turns, compare, eps);
  };
}

bool shape_checks::admissible(std::size_t word, std::size_t member, const similarity::comparison& c, double min_iou) {
  const auto& structures = m_built.structures;
  const auto& sigs = m_layer.sigs;
  const reconstruct::placement at{sigs[word].centroid, sigs[member].centroid, c.rotation_deg, c.mirrored};
  std::lock_guard<std::mutex> lock(m_iou_lock);
  const auto overlap = reconstruct::iou(m_geos, structures[member].shape, reconstruct::place(structures[word].shape, at));
  return overlap && *overlap >= min_iou;
}

similarity::comparison shape_checks::held(std::size_t word, std::size_t member, const similarity::comparison& found, bool turns,
                                          const similarity::compare_options& o, double eps) {
  const auto& structures = m_built.structures;
  const auto& all = m_layer.all;
  kept_rays* slot = claim();
  if (slot == nullptr) {
    // More threads than slots (work nested in a worker): the rays are cast for this call alone.
    return reconstruct::held_alignment(structures[word], all[word], structures[member], all[member], found, o, m_layer.layer_turn[member], eps, turns);
  }
  struct releasing {
    shape_checks& checks;
    kept_rays* slot;
    ~releasing() { checks.release(slot); }
  } release_after{*this, slot};
  if (!slot->rays || slot->member != member) {
    slot->rays.emplace(structures[member], all[member], m_layer.layer_turn[member]);
    slot->member = member;
  }
  return reconstruct::held_alignment(structures[word], all[word], *slot->rays, all[member], found, o, eps, turns);
}

shape_checks::kept_rays* shape_checks::claim() {
  const std::thread::id me = std::this_thread::get_id();
  std::lock_guard<std::mutex> lock(m_slot_lock);
  // This thread's own slot first (its rays are the member it measured last), else one never
  // used, else any free one.
  auto mine = std::find_if(m_slots.begin(), m_slots.end(), [&](const kept_rays& s) { return !s.busy && s.owner == me; });
  if (mine == m_slots.end()) mine = std::find_if(m_slots.begin(), m_slots.end(), [](const kept_rays& s) { return s.owner == std::thread::id(); });
  if (mine == m_slots.end()) mine = std::find_if(m_slots.begin(), m_slots.end(), [](const kept_rays& s) { return !s.busy; });
  if (mine == m_slots.end()) return nullptr;
  mine->owner = me;
  mine->busy = true;
  return &*mine;
}

void shape_checks::release(kept_rays* slot) {
  std::lock_guard<std::mutex> lock(m_slot_lock);
  slot->busy = false;
}

}  // namespace urbandict::run::detail
