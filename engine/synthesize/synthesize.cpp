#include "synthesize/synthesize.hpp"

#include <algorithm>
#include <memory>
#include <numeric>
#include <stdexcept>

#include "core/parallel.hpp"
#include "reconstruct/placement.hpp"
#include "similarity/sampled_error.hpp"
#include "similarity/signature.hpp"

namespace urbandict::synthesize {
namespace {

// The spectra are single precision: a bound a hair above eps may still hide a pair within it.
constexpr double bound_slack = 1e-6;

struct candidate {
  double error = 0;
  std::size_t word = 0;
  similarity::comparison alignment;
};

bool before(const candidate& a, const candidate& b) { return a.error < b.error || (a.error == b.error && a.word < b.word); }

}  // namespace

bool buildings_fit(const geom::geos_context& geos, const geom::local_shape& parcel, const std::vector<geom::local_shape>& buildings,
                   double setback_m) {
  if (buildings.empty()) return true;
  const GEOSContextHandle_t h = geos.handle();
  const auto area = reconstruct::local_geometry(geos, parcel);
  if (!area) return false;
  const auto tolerant = geom::own(geos, GEOSBuffer_r(h, area.get(), containment_tolerance_m, 8));
  const auto boundary = geom::own(geos, GEOSBoundary_r(h, area.get()));
  if (!tolerant || !boundary) return false;
  const GEOSPreparedGeometry* prepared = GEOSPrepare_r(h, tolerant.get());
  if (prepared == nullptr) return false;
  bool fits = true;
  for (const auto& b : buildings) {
    const auto g = reconstruct::local_geometry(geos, b);
    if (!g || GEOSPreparedCovers_r(h, prepared, g.get()) != 1) {
      fits = false;
      break;
    }
    double distance = 0;
    if (setback_m > 0 && (GEOSDistance_r(h, g.get(), boundary.get(), &distance) != 1 || distance < setback_m)) {
      fits = false;
      break;
    }
  }
  GEOSPreparedGeom_destroy_r(h, prepared);
  return fits;
}

std::vector<choice> synthesize(const std::vector<word>& words, const std::vector<geom::structure>& parcels, const options& o,
                               const progress& p) {
  if (!o.layer_turn.empty() && o.layer_turn.size() != parcels.size()) throw std::invalid_argument("synthesize: one layer turn per parcel is needed");
  std::vector<similarity::signature> word_sigs(words.size()), parcel_sigs(parcels.size());
  std::vector<similarity::prepared> word_prepared(words.size()), parcel_prepared(parcels.size());
  parallel_for(words.size(), o.threads, p, [&](std::size_t w) {
    word_sigs[w] = similarity::boundary_signature(words[w].structure, o.angles, o.oversample);
    word_prepared[w] = similarity::prepare(word_sigs[w]);
  });
  parallel_for(parcels.size(), o.threads, p, [&](std::size_t i) {
    parcel_sigs[i] = similarity::boundary_signature(parcels[i], o.angles, o.oversample);
    parcel_prepared[i] = similarity::prepare(parcel_sigs[i]);
  });
  p.report(0.1, "signatures");

  std::vector<choice> out(parcels.size());
  // A GEOS context per thread: contexts are not shared between threads.
  const auto own_context = [] { return std::make_unique<geom::geos_context>(); };
  parallel_for_with(parcels.size(), o.threads, p.sub(0.1, 1.0), own_context, [&](const auto& own_geos, std::size_t i) {
    const auto& target = parcel_prepared[i];
    auto measured = [&](std::size_t w) {
      candidate c{0, w, similarity::compare(word_prepared[w], target, o.compare)};
      if (!o.layer_turn.empty())
        c.alignment = reconstruct::held_alignment(words[w].structure, word_prepared[w], parcels[i], target, c.alignment, o.compare, o.layer_turn[i], o.eps);
      else
        c.alignment.distance = similarity::sampled_error(word_prepared[w], target, c.alignment, o.compare);
      c.error = c.alignment.distance;
      return c;
    };
    // Words in the order of their lower bound: every word within eps has its bound within eps,
    // so the scan stops at the first bound beyond it (or beyond the best error, when none is).
    std::vector<std::pair<double, std::size_t>> bounds(words.size());
    for (std::size_t w = 0; w < words.size(); ++w)
      bounds[w] = {similarity::spectral_lower_bound(word_prepared[w], target, o.compare) * (1 - bound_slack), w};
    std::sort(bounds.begin(), bounds.end());
    std::vector<candidate> within;
    std::optional<candidate> best;
    for (const auto& [bound, w] : bounds) {
      if (bound > o.eps && (!within.empty() || (best && bound > best->error))) break;
      const candidate c = measured(w);
      if (!best || before(c, *best)) best = c;
      if (c.error <= o.eps) within.push_back(c);
    }
    std::sort(within.begin(), within.end(), before);
    choice& ch = out[i];
    ch.words_within_eps = within.size();
    if (best) {
      ch.word = best->word;
      ch.alignment = best->alignment;
    }
    if (within.empty()) return;
    ch.result = outcome::no_room;
    for (const auto& c : within) {
      ++ch.words_tried;
      const word& wd = words[c.word];
      const reconstruct::placement at{word_sigs[c.word].centroid, parcel_sigs[i].centroid, c.alignment.rotation_deg, c.alignment.mirrored};
      std::optional<double> overlap;
      if (o.min_iou > 0) {
        overlap = reconstruct::iou(*own_geos, parcels[i].shape, reconstruct::place(wd.structure.shape, at));
        if (!overlap || *overlap < o.min_iou) {
          ++ch.below_min_iou;
          continue;
        }
      }
      std::vector<geom::local_shape> placed;
      placed.reserve(wd.footprints.size());
      for (const auto& f : wd.footprints) placed.push_back(reconstruct::place(f, at));
      if (!buildings_fit(*own_geos, parcels[i].shape, placed, o.setback_m)) {
        ++ch.left_parcel;
        continue;
      }
      if (!overlap) overlap = reconstruct::iou(*own_geos, parcels[i].shape, reconstruct::place(wd.structure.shape, at));
      ch.result = outcome::fitted;
      ch.word = c.word;
      ch.alignment = c.alignment;
      ch.iou = overlap;
      ch.buildings = std::move(placed);
      return;
    }
    ch.word = within.front().word;
    ch.alignment = within.front().alignment;
  }, 4);
  p.report(1.0, "placed");
  return out;
}

}  // namespace urbandict::synthesize
