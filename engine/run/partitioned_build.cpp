#include "run/partitioned_build.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <unordered_map>
#include <utility>
#include <vector>

#include <unistd.h>

#include "core/error.hpp"
#include "core/log.hpp"
#include "core/parallel.hpp"
#include "core/stage_clock.hpp"
#include "core/utf8.hpp"
#include "core/version.hpp"
#include "dictionary/acquisition.hpp"
#include "dictionary/merge.hpp"
#include "io/gdal_errors.hpp"
#include "io/result_source.hpp"
#include "partition/plan.hpp"
#include "run/detail/dictionary_stages.hpp"
#include "run/detail/partitioned_clusters.hpp"
#include "run/detail/partitioned_layers.hpp"
#include "run/partition_state.hpp"
#include "run/report_run.hpp"
#include "run/results.hpp"
#include "run/rows.hpp"
#include "run/steps.hpp"

namespace urbandict::run {
namespace {

using nlohmann::json;
constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();
// Two candidate words within this share of eps of each other are copies of one shape. At 2 %
// the tiled cities' copies are found (they differ by how the rays fall on a turned copy); a
// diverse city's stretched shapes are not.
constexpr double duplicate_tolerance = 0.02;
// The merge measures a partition's structures against the candidate words this many at a
// time: their spectra and bounds (some 6 KB a word with buildings) are then held for a block
// beside the partition's, whatever the number of candidates (a tenth of a diverse city's
// structures). A constant, so that the pairs do not depend on the machine.
constexpr std::size_t candidate_block = 32768;


// A partition's candidate word, offered to the merge.
struct candidate_word {
  geom::structure structure;  // its id the city's
  std::uint32_t partition = 0;
  std::size_t local = 0;      // its index among its partition's structures
  std::int64_t cluster = 0;   // its cluster in the city (city_clusters), once grown
};

// This machine's physical memory in bytes (0 where the system does not say).
double physical_memory() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  return pages > 0 && page > 0 ? static_cast<double>(pages) * static_cast<double>(page) : 0.0;
}

// Where partition p of k starts within a stage that runs from `from` to `to`.
double share(double from, double to, std::size_t p, std::size_t k) { return from + (to - from) * static_cast<double>(p) / static_cast<double>(k); }

class partitioned_writer final : public result_writer {
public:
  // `merge_only`: the partitions' files are in `work_dir` already.
  partitioned_writer(const algorithms::build_params& parameters, context& c, const partition::plan& plan, std::size_t size, const geom::metric_frame& frame,
                     const geom::point& centre, std::string work_dir, bool merge_only, std::vector<geom::rejected_feature>& rejected,
                     stage_clock& clock)
      : m_parameters(parameters), m_context(c), m_plan(plan), m_size(size), m_frame(frame), m_centre(centre), m_work_dir(std::move(work_dir)),
        m_merge_only(merge_only), m_key(partition_key(c, plan)), m_rejected(rejected), m_clock(clock) {}

  // A merge that stops (an error, a full disk, a cancel) takes its pairs' files with it: the
  // work directory is the user's, and a later merge would never read them. One that finished
  // removed each as it read it.
  ~partitioned_writer() override {
    for (const std::string& file : m_pairs_files) std::remove(file.c_str());
  }

  void prepare(json&) override {}
  std::pair<double, double> span(std::size_t, std::size_t) const override { return {0.05, 0.99}; }

  void write(std::size_t, const eps_result&, json& one, io::output_dataset& output, json& layers, const progress& progress) override {
    const std::size_t k = m_plan.partitions();
    // Each partition built into its file of the work directory (a distributed build's workers
    // have built them already), then every file read back: one path for both, the same bytes.
    if (!m_merge_only) build_partitions(progress.sub(0.0, 0.6));
    for (std::uint32_t p = 0; p < k; ++p) {
      const std::string file = partition_file(m_work_dir, p);
      partition_state state = load_partition(file);
      // A work directory another build used (other inputs or parameters) must not be merged.
      if (state.key != m_key || state.partition != p)
        throw error(status::input_invalid, "the partition's file '" + file + "' was built from other inputs or parameters than this merge's "
                                           "(a work directory holds one build's partitions: give each build its own)");
      absorb(std::move(state));
    }
    number_structures();
    m_timing["partitions_s"] = m_clock.lap();
    if (m_structures == 0) throw_none_usable();
    std::stable_sort(m_rejected.begin(), m_rejected.end(), geom::rejected_before);  // as assemble() orders them
    describe(one);
    find_duplicates(progress.sub(0.6, 0.62));
    m_timing["merge_duplicates_s"] = m_clock.lap();
    dictionary::cover_problem problem{m_structures, std::vector<std::vector<std::uint32_t>>(m_words.size())};
    // Per candidate, the elements it covers: 4 bytes a pair, the merge's largest holding at
    // city scale (their distances wait in the work directory until the instances).
    for (std::uint32_t p = 0; p < k; ++p) pair_partition(p, problem, progress.sub(share(0.62, 0.75, p, k), share(0.62, 0.75, p + 1, k)));
    m_timing["merge_pairs_s"] = m_clock.lap();
    grow_clusters();
    m_timing["merge_clusters_s"] = m_clock.lap();
    progress.report(0.75, "merging words");
    choose_words(problem);
    problem = {};
    const chosen_pairs near = pairs_with_chosen();
    m_timing["merge_cover_s"] = m_clock.lap();
    for (std::uint32_t p = 0; p < k; ++p)
      write_partition(p, near, output, progress.sub(share(0.76, 0.96, p, k), share(0.76, 0.96, p + 1, k)));
    m_timing["instances_s"] = m_clock.lap();
    write_city_layers(output, layers);
    m_timing["write_s"] = m_clock.lap();
    one["dictionary"] = metrics();
  }

  json html(const json&, const eps_result& result, io::publication& published) override {
    io::result_dataset written = io::read_result(published.temporary_of(result.output));
    written.path = result.output;
    return write_html_report(written, result.html, published, urbandict::progress());
  }

private:
  // Every partition built into its files, as many at once as the run has threads, each on one
  // thread (or on its share of them): a partition's build leaves cores idle in its serial
  // stages (the queue, the reading and writing), which another partition then uses. The memory
  // is that many partitions' builds. A partition's files do not depend on which thread built it
  // or when, so the merge reads the same bytes however they ran. Only the run's own thread
  // reports progress (the C ABI calls callbacks on it alone); every thread hears a cancel and
  // stops once any partition fails. GDAL's warnings reach the report in partition order.
  void build_partitions(const progress& progress) {
    const std::size_t k = m_plan.partitions();
    const std::size_t threads = worker_count(0);
    const std::size_t at_once = partitions_at_once(threads, k, m_size, physical_memory());
    const int each = static_cast<int>(std::max<std::size_t>(1, threads / at_once));
    if (at_once < std::min(threads, k))
      log::emit(log::level::notice, "building " + std::to_string(at_once) + " partition" + (at_once == 1 ? "" : "s") + " at a time, not " +
                                        std::to_string(std::min(threads, k)) + ": more would not fit beside each other in half this machine's memory");
    std::atomic<std::uint32_t> next{0};
    std::vector<std::vector<std::string>> gdal_warnings(k);
    urbandict::detail::first_failure failure;
    urbandict::detail::on_threads(at_once, [&](bool caller) {
      const scoped_thread_cap cap(each);
      std::optional<geom::geos_context> own;  // a GEOS context is one thread's
      if (!caller) own.emplace();
      const geom::geos_context& geos = caller ? m_context.geos : *own;
      const urbandict::progress quiet = progress.on_worker(&failure.stop);
      try {
        for (std::uint32_t p = next++; p < k && !failure.stop; p = next++) {
          const io::gdal_error_capture errors;
          const urbandict::progress mine =
              caller ? progress.sub(share(0.0, 1.0, p, k), share(0.0, 1.0, p + 1, k)).stopping_on(&failure.stop) : quiet;
          partition_state state = build_partition(m_parameters, m_context, geos, m_plan, m_frame, m_centre, p, structures_file(m_work_dir, p), mine);
          state.key = m_key;
          save_partition(state, geos, partition_file(m_work_dir, p));
          gdal_warnings[p] = errors.warnings();
        }
      } catch (...) {
        failure.keep(std::current_exception());
      }
    });
    failure.rethrow();
    for (const auto& partition : gdal_warnings)
      for (const auto& w : partition) m_context.warnings.push_back("GDAL: " + as_utf8(w));
  }

  // Partition p's structures as its build assembled them, from its file: ids the city's.
  geom::assembly read(std::uint32_t p, const progress& progress) {
    geom::assembly a;
    a.structures = load_structures(structures_file(m_work_dir, p));
    progress.report(1.0, "read partition " + std::to_string(p + 1));
    const detail::partition_record& r = m_partitions[p];
    if (a.structures.size() != r.count)
      throw error(status::input_invalid, "the structures file of partition " + std::to_string(p + 1) + " holds " + std::to_string(a.structures.size()) +
                                             " structures, not the " + std::to_string(r.count) + " its state says");
    for (std::size_t i = 0; i < a.structures.size(); ++i) a.structures[i].id = r.ids[i];
    return a;
  }

  // The dictionary's options with the checks on the shapes of `a`, as a build's.
  struct held_options {
    held_options(const algorithms::build_params& p, const geom::assembly& a, const geom::geos_context& geos, const dictionary_layer& layer)
        : o(detail::dictionary_options(p, nullptr)), checks(a, geos, layer, o.threads) {
      checks.attach(o, p.min_iou);
    }
    dictionary::options o;
    detail::shape_checks checks;
  };

  // A partition's state taken into the city's: its structures after those before it, its
  // candidates after theirs, its clusters numbered after theirs.
  void absorb(partition_state state) {
    m_counts.parcels_accepted += state.counts.parcels_accepted;
    m_counts.parcels_repaired += state.counts.parcels_repaired;
    m_counts.buildings_accepted += state.counts.buildings_accepted;
    m_counts.buildings_repaired += state.counts.buildings_repaired;
    m_counts.buildings_on_no_parcel += state.counts.buildings_on_no_parcel;
    m_counts.heights_with_value += state.counts.heights_with_value;
    m_counts.heights_missing += state.counts.heights_missing;
    for (auto& r : state.rejected) m_rejected.push_back(std::move(r));
    m_tally.areas.insert(m_tally.areas.end(), state.tally.areas.begin(), state.tally.areas.end());
    m_tally.joined += state.tally.joined;
    m_tally.with_buildings += state.tally.with_buildings;
    detail::partition_record record;
    record.first = m_structures;
    record.count = state.count;
    m_structures += record.count;
    record.source_fids = std::move(state.source_fids);
    m_extents.push_back(state.extent);
    m_partition_sites.push_back(std::move(state.sites));
    m_partition_adjacency.push_back(std::move(state.adjacency));
    const auto base = static_cast<std::uint32_t>(m_words.size());
    record.own = std::move(state.own);
    for (auto& o : record.own) o.candidate += base;
    record.words = state.words;
    record.clusters = state.clusters;
    record.word_sites = state.word_sites;
    for (std::size_t k = 0; k < state.candidates.size(); ++k)
      m_words.push_back({std::move(state.candidates[k]), state.partition, state.candidate_index[k], 0});
    m_partitions.push_back(std::move(record));
  }

  // The city's structure ids, as a build of the whole layer numbers them: 1..N in the order of
  // source_fid (a structure's lowest FID, one structure's alone).
  void number_structures() {
    std::vector<std::pair<std::int64_t, std::pair<std::uint32_t, std::size_t>>> order;
    order.reserve(m_structures);
    for (std::uint32_t p = 0; p < m_partitions.size(); ++p)
      for (std::size_t i = 0; i < m_partitions[p].count; ++i) order.push_back({m_partitions[p].source_fids[i], {p, i}});
    std::sort(order.begin(), order.end());
    for (auto& r : m_partitions) r.ids.resize(r.count);
    for (std::size_t k = 0; k < order.size(); ++k) m_partitions[order[k].second.first].ids[order[k].second.second] = static_cast<std::int64_t>(k) + 1;
    for (auto& w : m_words) w.structure.id = m_partitions[w.partition].ids[w.local];
    m_city.emplace(std::move(m_extents), m_structures, m_parameters.adjacency_gap_m, m_parameters.cluster_radius_max_m);
    for (std::size_t p = 0; p < m_partitions.size(); ++p) m_city->add_partition(m_partition_sites[p], m_partition_adjacency[p], m_partitions[p].ids);
    m_partition_sites = {};
    m_partition_adjacency = {};
  }

  // The city's clusters, joined across the partitions' borders; each candidate's, and the
  // hulls of those a word may stand in.
  void grow_clusters() {
    m_city->grow(m_context.geos);
    m_clusters = static_cast<std::int64_t>(m_city->count());
    for (auto& w : m_words) {
      w.cluster = m_city->cluster_of(w.structure.id);
      m_city->want_hull(w.cluster);
    }
  }

  // The candidate words moved in front of a partition's structures, and back.
  geom::assembly with_words_first(const std::vector<std::uint32_t>& words, geom::assembly a) {
    geom::assembly combined;
    combined.structures.reserve(words.size() + a.structures.size());
    for (const std::uint32_t w : words) combined.structures.push_back(std::move(m_words[w].structure));
    for (auto& s : a.structures) combined.structures.push_back(std::move(s));
    return combined;
  }
  void words_back(const std::vector<std::uint32_t>& words, geom::assembly& combined) {
    for (std::size_t i = 0; i < words.size(); ++i) m_words[words[i]].structure = std::move(combined.structures[i]);
  }

  // The candidates that are copies of a lower one (partitions that saw copies of one shape
  // each offer it) leave the merge: m_kept holds the rest, ascending, and each candidate's
  // structures are paired with its first copy's pairs instead.
  void find_duplicates(const progress& progress) {
    std::vector<std::uint32_t> everyone(m_words.size());
    for (std::uint32_t w = 0; w < everyone.size(); ++w) everyone[w] = w;
    geom::assembly words = with_words_first(everyone, {});
    {
      const dictionary_layer layer(m_parameters, words, m_context.geos, m_frame, nullptr, progress.sub(0.0, 0.5), {&m_centre, true});
      const dictionary::options o = detail::dictionary_options(m_parameters, nullptr);
      m_copy_of = dictionary::duplicate_of(layer.all, duplicate_tolerance * o.eps, o, progress.sub(0.5, 1.0));
    }
    words_back(everyone, words);
    m_kept.clear();
    m_kept_at.assign(m_words.size(), none);
    for (std::uint32_t w = 0; w < m_words.size(); ++w)
      if (m_copy_of[w] == w) {
        m_kept_at[w] = static_cast<std::uint32_t>(m_kept.size());
        m_kept.push_back(w);
      }
  }

  // The second read: every structure's pairs with the kept candidate words, candidate_block
  // of them at a time against the partition's structures, whose layer is made once: every
  // block to find each structure's nearest candidates, then every block again to measure
  // those (dictionary::merge_pairing).
  void pair_partition(std::uint32_t p, dictionary::cover_problem& problem, const progress& progress) {
    const detail::partition_record& r = m_partitions[p];
    if (r.count == 0) return;
    geom::assembly members = read(p, progress.sub(0.0, 0.3));
    m_city->keep_border(p, members.structures, m_context.geos);
    const dictionary_layer members_layer(m_parameters, members, m_context.geos, m_frame, nullptr, progress.sub(0.3, 0.35), {&m_centre, true});
    // A structure whose own word is a copy: its copy's first stands for it, at its error
    // (the instances hold it on the shapes, or take the structure's own word back).
    std::vector<dictionary::own_word> own = r.own;
    for (auto& w : own) w.candidate = m_kept_at[m_copy_of[w.candidate]];
    dictionary::merge_pairing pairing(std::move(own));
    const std::size_t blocks = (m_kept.size() + candidate_block - 1) / candidate_block;
    // Block b's words' layer, joined to the partition's, and its shapes' checks, for `use`:
    // made in both passes (holding every block's is the memory the blocks are for; a layer
    // costs a fraction of its block's measuring), but once for the last block, which the
    // measuring takes first.
    const auto with_block = [&](std::size_t b, const urbandict::progress& part, const auto& use) {
      const std::size_t from = b * candidate_block, to = std::min(m_kept.size(), from + candidate_block);
      const std::vector<std::uint32_t> block(m_kept.begin() + static_cast<std::ptrdiff_t>(from), m_kept.begin() + static_cast<std::ptrdiff_t>(to));
      geom::assembly words = with_words_first(block, {});
      {
        const dictionary_layer words_layer(m_parameters, words, m_context.geos, m_frame, nullptr, part.sub(0.0, 0.1), {&m_centre, true});
        const dictionary_layer layer(words_layer, members_layer);
        geom::assembly combined = one_after_another(std::move(words), std::move(members));
        {
          const held_options held_by(m_parameters, combined, m_context.geos, layer);
          use(layer.all, block.size(), static_cast<std::uint32_t>(from), held_by.o, part.sub(0.1, 1.0));
        }
        split(std::move(combined), block.size(), words, members);
      }
      words_back(block, words);
    };
    // Progress: the first pass to 0.5 (the whole of it with one block), the second after it.
    const double reached = blocks > 1 ? 0.5 : 1.0;
    const auto reach_share = [&](std::size_t b) { return progress.sub(share(0.35, reached, b, blocks), share(0.35, reached, b + 1, blocks)); };
    const auto measure_share = [&](std::size_t b) {
      return progress.sub(share(0.5, 1.0, blocks - 2 - b, blocks - 1), share(0.5, 1.0, blocks - 1 - b, blocks - 1));
    };
    for (std::size_t b = 0; b < blocks; ++b)
      with_block(b, reach_share(b), [&](const auto& all, std::size_t first, std::uint32_t offset, const dictionary::options& o,
                                        const urbandict::progress& part) {
        const bool last = b + 1 == blocks;
        pairing.reach(all, first, offset, o, last ? part.sub(0.0, 0.3) : part);
        if (last) pairing.measure(all, first, offset, o, part.sub(0.3, 1.0));
      });
    for (std::size_t b = blocks > 0 ? blocks - 1 : 0; b-- > 0;)
      with_block(b, measure_share(b), [&](const auto& all, std::size_t first, std::uint32_t offset, const dictionary::options& o,
                                          const urbandict::progress& part) {
        pairing.measure(all, first, offset, o, part);
      });
    std::vector<std::vector<dictionary::cover_entry>> pairs = pairing.finish();
    // Each candidate's pairs grown by exactly this partition's: grown by doubling, they would
    // hold up to twice their bytes.
    std::unordered_map<std::uint32_t, std::size_t> added;
    for (const auto& mine : pairs)
      for (const auto& e : mine) ++added[m_kept[e.candidate]];
    for (const auto& [c, n] : added) {
      problem.covers[c].reserve(problem.covers[c].size() + n);
      m_pairs += n;
    }
    std::vector<std::vector<std::pair<std::uint32_t, float>>> kept(r.count);
    for (std::size_t i = 0; i < r.count; ++i) {
      const auto element = static_cast<std::uint32_t>(r.first + i);
      kept[i].reserve(pairs[i].size());
      for (const auto& e : pairs[i]) {
        problem.covers[m_kept[e.candidate]].push_back(element);
        kept[i].push_back({m_kept[e.candidate], static_cast<float>(e.distance)});
      }
      std::vector<dictionary::cover_entry>().swap(pairs[i]);
    }
    m_pairs_files.push_back(pairs_file(m_work_dir, p, m_merge));
    save_pairs(kept, m_pairs_files.back());
  }

  // One assembly of a's structures then b's, and back.
  static geom::assembly one_after_another(geom::assembly a, geom::assembly b) {
    for (auto& s : b.structures) a.structures.push_back(std::move(s));
    return a;
  }
  static void split(geom::assembly combined, std::size_t first, geom::assembly& a, geom::assembly& b) {
    a.structures.assign(std::make_move_iterator(combined.structures.begin()), std::make_move_iterator(combined.structures.begin() + static_cast<std::ptrdiff_t>(first)));
    b.structures.assign(std::make_move_iterator(combined.structures.begin() + static_cast<std::ptrdiff_t>(first)), std::make_move_iterator(combined.structures.end()));
  }

  void choose_words(const dictionary::cover_problem& problem) {
    std::vector<std::uint32_t> own;
    for (const auto& r : m_partitions)
      for (const auto& o : r.own) own.push_back(m_copy_of[o.candidate]);
    m_chosen = dictionary::merge_cover(problem, std::move(own));
    std::sort(m_chosen.begin(), m_chosen.end());
    m_word_of.assign(m_words.size(), none);
    for (std::size_t g = 0; g < m_chosen.size(); ++g) m_word_of[m_chosen[g]] = static_cast<std::uint32_t>(g);
    m_words_chosen = m_chosen.size();
    m_word_members.assign(m_chosen.size(), 0);
    m_word_error_max.assign(m_chosen.size(), 0.0);
    m_word_error_sum.assign(m_chosen.size(), 0.0);
  }

  // The third read: each structure under the nearest chosen word its shapes hold it to (or its
  // partition's own word, which then becomes a word of the city), its rows written.
  // Per structure, the chosen words it pairs with, nearest first (ties to the lower word): what
  // the instances need of the merge's pairs, in one block.
  struct chosen_pairs {
    std::vector<std::size_t> first;  // per element, where its words start in `words` (and one past the last)
    std::vector<std::uint32_t> words;
  };

  chosen_pairs pairs_with_chosen() const {
    chosen_pairs out;
    out.first.reserve(m_structures + 1);
    out.first.push_back(0);
    std::vector<std::pair<float, std::uint32_t>> mine;
    for (std::uint32_t p = 0; p < m_partitions.size(); ++p) {
      if (m_partitions[p].count == 0) continue;  // pair_partition wrote none
      const std::string file = pairs_file(m_work_dir, p, m_merge);
      const auto pairs = load_pairs(file);
      if (pairs.size() != m_partitions[p].count)
        throw error(status::input_invalid, "the merge's file '" + file + "' holds the pairs of " + std::to_string(pairs.size()) + " structures, not " +
                                               std::to_string(m_partitions[p].count));
      for (const auto& element : pairs) {
        mine.clear();
        for (const auto& [candidate, distance] : element)
          if (m_word_of[candidate] != none) mine.push_back({distance, m_word_of[candidate]});
        std::sort(mine.begin(), mine.end());
        for (const auto& [distance, g] : mine) out.words.push_back(g);
        out.first.push_back(out.words.size());
      }
      std::remove(file.c_str());
    }
    return out;
  }

  void write_partition(std::uint32_t p, const chosen_pairs& near, io::output_dataset& output,
                       const progress& progress) {
    const detail::partition_record& r = m_partitions[p];
    if (r.count == 0) return;
    const std::vector<std::uint32_t> words = m_chosen;  // the city's words so far, in word order
    const std::size_t first = words.size();
    geom::assembly combined = with_words_first(words, read(p, progress.sub(0.0, 0.25)));
    m_city->add_hulls(combined.structures, first, m_context.geos);
    {
      const dictionary_layer layer(m_parameters, combined, m_context.geos, m_frame, nullptr, progress.sub(0.25, 0.35), {&m_centre, true});
      const held_options held_by(m_parameters, combined, m_context.geos, layer);
      const dictionary::options& o = held_by.o;
      dictionary::discovery d;
      for (std::size_t g = 0; g < first; ++g) d.words.push_back({g, {}, 0, 0, m_words[words[g]].cluster, 0});
      d.instances.resize(combined.structures.size());
      d.cluster_of.assign(combined.structures.size(), 0);
      for (std::size_t g = 0; g < first; ++g) d.cluster_of[g] = d.words[g].cluster;
      std::vector<char> held(r.count, 0);
      std::vector<std::size_t> city_word(first);  // per entry of d.words, the city's word index
      for (std::size_t g = 0; g < first; ++g) city_word[g] = g;
      // The chosen words at their spectra's angle first, nearest first; then turned (80
      // measurements a word), as a build settles a structure its word's shapes refuse.
      parallel_for(r.count, o.threads, progress.sub(0.35, 0.5), [&](std::size_t i) {
        const std::size_t s = first + i, element = r.first + i;
        for (const bool turns : {false, true})
          for (std::size_t k = near.first[element]; k < near.first[element + 1]; ++k) {
            const std::uint32_t g = near.words[k];
            const similarity::comparison c = o.held_alignment(g, s, similarity::compare(layer.all[g], layer.all[s], o.compare), turns);
            if (c.distance <= o.eps && (!o.admissible || o.admissible(g, s, c))) {
              d.instances[s] = {g, c};
              held[i] = 1;
              return;
            }
          }
      }, 16, "holding words");
      // A structure no chosen word holds on its shapes keeps its partition's word, held there.
      for (std::size_t i = 0; i < r.count; ++i) {
        if (held[i]) continue;
        const std::size_t s = first + i;
        const dictionary::own_word& own = r.own[i];
        const candidate_word& w = m_words[own.candidate];
        const std::size_t rep = first + w.local;
        similarity::comparison c;  // a word of its own is exact
        for (const bool turns : {false, true}) {
          if (rep == s) break;
          c = o.held_alignment(rep, s, similarity::compare(layer.all[rep], layer.all[s], o.compare), turns);
          if (c.distance <= o.eps && (!o.admissible || o.admissible(rep, s, c))) break;
        }
        if (!(c.distance <= o.eps))
          throw error(status::internal, "structure " + std::to_string(combined.structures[s].id) + ": its partition's word no longer holds it within eps");
        if (m_word_of[own.candidate] == none) add_word(own.candidate);
        auto it = std::find_if(d.words.begin() + static_cast<std::ptrdiff_t>(first), d.words.end(), [&](const auto& x) { return x.representative == rep; });
        if (it == d.words.end()) {
          d.words.push_back({rep, {}, 0, 0, w.cluster, 0});
          it = d.words.end() - 1;
          d.cluster_of[rep] = w.cluster;
          city_word.push_back(m_word_of[own.candidate]);
        }
        d.instances[s] = {static_cast<std::size_t>(it - d.words.begin()), c};
        ++m_shape_kept;
      }
      std::vector<detail::instance_shapes> shapes = detail::reconstruct_instances(combined, m_frame, layer, d, progress.sub(0.5, 0.85), first, combined.structures.size());
      for (std::size_t s = first; s < combined.structures.size(); ++s) d.instances[s].word = city_word[d.instances[s].word];
      // make_instance_rows reads each word's representative by its city index.
      dictionary::discovery by_city = d;
      by_city.words.assign(m_chosen.size(), {});
      for (std::size_t j = 0; j < d.words.size(); ++j) by_city.words[city_word[j]] = d.words[j];
      detail::instance_rows rows = detail::make_instance_rows(combined, m_context.geos, by_city, shapes, progress, 0.85, 0.9, first);
      for (std::size_t i = 0; i < r.count; ++i) {
        const std::size_t s = first + i;
        const std::size_t g = by_city.instances[s].word;
        const double e = by_city.instances[s].alignment.distance;
        ++m_word_members[g];
        m_word_error_max[g] = std::max(m_word_error_max[g], e);
        m_word_error_sum[g] += e;
        m_sums.add(combined.structures[s], rows.measures.errors[i], rows.measures.ious[i], rows.measures.hausdorff[i]);
        m_instance_word.emplace_back(static_cast<std::int64_t>(m_instance_word.size()) + 1, static_cast<std::int64_t>(g) + 1);  // the row's FID
      }
      m_sums.failed_fits += rows.measures.failed_fits;
      m_sums.bytes_before += rows.measures.bytes_before;
      output.append_layer("structures", detail::structure_rows(m_context.geos, combined.structures, first));
      output.append_layer("instances", rows.instances);
      m_instance_buildings += output.append_layer("instance_buildings", rows.buildings);
    }
    words_back(words, combined);
    progress.report(1.0, "wrote partition " + std::to_string(p + 1));
  }

  void add_word(std::uint32_t candidate) {
    m_word_of[candidate] = static_cast<std::uint32_t>(m_chosen.size());
    m_chosen.push_back(candidate);
    m_word_members.push_back(0);
    m_word_error_max.push_back(0.0);
    m_word_error_sum.push_back(0.0);
  }

  // The layers of the whole city: its words, their sites, the class tree and the steps.
  void write_city_layers(io::output_dataset& output, json& layers) {
    const auto& geos = m_context.geos;
    auto add_layer = [&](const char* name, std::int64_t features) { layers.push_back({{"name", name}, {"features", features}}); };
    add_layer("structures", static_cast<std::int64_t>(m_structures));
    // Each word's site (its cluster in the city); each site's words and the structures its
    // words serve, in the order of the clusters' ids.
    std::map<std::int64_t, dictionary::cluster_site> sites;
    std::vector<io::output_row> word_rows;
    io::row_builder word_row("dictionary");
    std::size_t bytes_after = 0;
    for (std::size_t g = 0; g < m_chosen.size(); ++g) {
      const candidate_word& w = m_words[m_chosen[g]];
      dictionary::cluster_site& site = sites[w.cluster];
      site.id = w.cluster;
      site.words.push_back(g);
      site.served += m_word_members[g];
      const auto& st = w.structure;
      word_rows.push_back(word_row.set("word_id", static_cast<std::int64_t>(g) + 1)
                              .set("structure_id", st.id)
                              .set("source_fid", st.source_fid)
                              .set("parcel_fids", joined(st.parcel_fids))
                              .set("member_count", static_cast<std::int64_t>(m_word_members[g]))
                              .set("max_error_m", m_word_error_max[g])
                              .set("mean_error_m", m_word_members[g] > 0 ? m_word_error_sum[g] / static_cast<double>(m_word_members[g]) : 0.0)
                              .set("area_m2", st.area_m2)
                              .set("building_count", static_cast<std::int64_t>(st.building_fids.size()))
                              .set("height_m", optional_field(st.height_m))
                              .set("cluster_id", w.cluster)
                              .take(geom::geometry_wkb(geos, st)));
      bytes_after += word_rows.back().wkb.size();
    }
    constexpr std::size_t transform_bytes = 8 + 8 + 1 + 8 + 8;  // word id, rotation, mirror, dx, dy
    m_bytes_after = bytes_after + m_structures * transform_bytes;
    add_layer("dictionary", output.write_layer("dictionary", word_rows));
    add_layer("instances", static_cast<std::int64_t>(m_structures));
    add_layer("instance_buildings", m_instance_buildings);
    // The word sites: the city's clusters that hold a word.
    dictionary::discovery d;
    std::vector<io::output_row> cluster_rows;
    io::row_builder cluster_row("clusters");
    for (auto& [id, site] : sites) {
      const dictionary::grown_clusters::cluster& grown = m_city->cluster(id);
      site.radius_m = grown.radius_m;
      site.x = grown.x;
      site.y = grown.y;
      std::string ids;
      for (const std::size_t w : site.words) ids += (ids.empty() ? "" : ",") + std::to_string(w + 1);
      cluster_rows.push_back(cluster_row.set("cluster_id", id)
                                 .set("word_count", static_cast<std::int64_t>(site.words.size()))
                                 .set("structure_count", static_cast<std::int64_t>(grown.structures))
                                 .set("structures_served", static_cast<std::int64_t>(site.served))
                                 .set("radius_m", site.radius_m)
                                 .set("word_ids", ids)
                                 .take(m_city->hull(id, geos)));
      d.sites.push_back(std::move(site));
    }
    m_word_sites = d.sites.size();
    for (const auto& s : d.sites) m_site_radius_sum += s.radius_m;
    add_layer("clusters", output.write_layer("clusters", cluster_rows));
    add_layer("acquisition_sites", output.write_layer("acquisition_sites", detail::acquisition_rows(d, m_structures, cluster_rows)));
    // The partitions' class trees and steps, from their files again.
    const auto history = [&](std::size_t p) {
      partition_state state = load_partition(partition_file(m_work_dir, static_cast<std::uint32_t>(p)), false);
      return detail::partition_history{std::move(state.tree), std::move(state.steps)};
    };
    const auto [tree_rows, step_rows] = detail::write_city_history(output, m_partitions, m_structures, merge_step(), history);
    add_layer("class_tree", tree_rows);
    add_layer("steps", step_rows);
    std::vector<std::pair<std::int64_t, std::int64_t>> word_site;
    std::vector<std::int64_t> site_fid(static_cast<std::size_t>(m_clusters) + 1, 0);
    for (std::size_t i = 0; i < d.sites.size(); ++i) site_fid[static_cast<std::size_t>(d.sites[i].id)] = static_cast<std::int64_t>(i) + 1;
    for (std::size_t g = 0; g < m_chosen.size(); ++g) word_site.emplace_back(static_cast<std::int64_t>(g) + 1, site_fid[static_cast<std::size_t>(m_words[m_chosen[g]].cluster)]);
    output.add_relation({"instances", "dictionary", "instance_word", std::move(m_instance_word)});
    output.add_relation({"dictionary", "clusters", "word_site", std::move(word_site)});
  }

  // The merge's own step, after every partition's: its words and sites are the city's.
  dictionary::step_record merge_step() const {
    dictionary::step_record merged;
    merged.kind = dictionary::step_kind::retire;
    merged.words = static_cast<std::int64_t>(m_chosen.size());
    merged.clusters = m_clusters;
    merged.word_sites = static_cast<std::int64_t>(m_word_sites);
    merged.mean_site_radius_m = m_word_sites > 0 ? m_site_radius_sum / static_cast<double>(m_word_sites) : 0.0;
    return merged;
  }

  [[noreturn]] void throw_none_usable() const {
    std::string why;
    for (const auto& [reason, n] : rejected_json(m_rejected)["by_reason"].items()) why += (why.empty() ? "" : ", ") + reason + " " + std::to_string(n.get<std::int64_t>());
    const io::vector_layer& layer = m_plan.parcels ? *m_plan.parcels : *m_plan.buildings;
    throw error(status::input_invalid, layer.role + " layer '" + layer.layer + "' of '" + layer.path + "': none of its " +
                                           std::to_string(m_plan.parcels ? m_plan.parcel_features : m_plan.building_features) +
                                           " features is a usable polygon (" + why + ")");
  }

  // The report's inputs, structures and rejected sections, once every partition has been read.
  void describe(json& one) const {
    one["inputs"] = detail::partition_inputs_json(m_context.request().inputs, m_plan, m_counts, m_rejected);
    one["structures"] = m_tally.section();
    one["rejected"] = rejected_json(m_rejected);
    one["partitions"] = {{"count", m_plan.partitions()}, {"size", m_plan.frame_features}, {"candidate_words", m_words.size()}};
  }

  json metrics() const {
    json out = m_sums.section(detail::dictionary_options(m_parameters, nullptr), m_chosen.size(), m_bytes_after);
    out["word_sites"] = {{"count", m_word_sites}, {"mean_radius_m", m_word_sites > 0 ? m_site_radius_sum / static_cast<double>(m_word_sites) : 0.0},
                         {"clusters", m_clusters}};
    out["partitions"] = {{"count", m_partitions.size()}, {"candidate_words", m_words.size()}, {"duplicate_words", m_words.size() - m_kept.size()},
                         {"border_structures", m_city->border_structures()}, {"border_edges", m_city->border_edges()}, {"words_chosen_by_cover", m_words_chosen},
                         {"kept_partition_word", m_shape_kept}, {"pairs", m_pairs}};
    out["timing"] = m_timing;
    return out;
  }

  const algorithms::build_params& m_parameters;
  context& m_context;
  const partition::plan& m_plan;
  const std::size_t m_size;  // the most structures a partition holds
  const geom::metric_frame& m_frame;
  const geom::point& m_centre;
  const std::string m_work_dir;
  const bool m_merge_only;
  const std::string m_key;  // what this build's partitions are built from (partition_key)
  std::vector<geom::rejected_feature>& m_rejected;
  stage_clock& m_clock;
  json m_timing = json::object();

  std::vector<detail::partition_record> m_partitions;
  std::vector<candidate_word> m_words;     // every partition's words, in partition order
  std::vector<std::uint32_t> m_copy_of;    // per candidate, the first it is a copy of (itself if none)
  std::vector<std::uint32_t> m_kept;       // the candidates that are no copy, ascending
  std::vector<std::uint32_t> m_kept_at;    // per kept candidate, its index in m_kept; none for copies
  std::vector<io::window> m_extents;  // per partition, until the city's clusters are made
  std::vector<std::vector<dictionary::site>> m_partition_sites;
  std::vector<std::vector<dictionary::adjacency_edge>> m_partition_adjacency;
  std::optional<detail::city_clusters> m_city;
  std::size_t m_structures = 0;
  std::int64_t m_instance_buildings = 0;
  std::int64_t m_clusters = 0;
  structure_tally m_tally;
  geom::assembly m_counts;  // the partitions' accepted, repaired and height counts, summed (no structures)

  std::vector<std::uint32_t> m_chosen;     // the city's words, as candidates, in word order
  std::vector<std::uint32_t> m_word_of;    // per candidate, its word index, or none
  std::size_t m_words_chosen = 0, m_shape_kept = 0, m_word_sites = 0, m_bytes_after = 0;
  std::size_t m_pairs = 0;  // the merge's pairs of a structure and a kept candidate word
  const std::string m_merge = merge_name();  // names its pairs' files in the work directory
  std::vector<std::string> m_pairs_files;    // those written so far
  double m_site_radius_sum = 0;
  std::vector<std::size_t> m_word_members;
  std::vector<double> m_word_error_max, m_word_error_sum;
  std::vector<std::pair<std::int64_t, std::int64_t>> m_instance_word;
  detail::metric_sums m_sums;
};

}  // namespace

std::optional<std::size_t> partition_size_for(const algorithms::build_params& parameters, const context& c) {
  if (parameters.partition_size) return static_cast<std::size_t>(*parameters.partition_size);
  const auto& in = c.request().inputs;
  // What a partitioned build refuses stays one build, however large.
  if ((parameters.eps_listed && parameters.eps.size() > 1) || (parameters.image_weight > 0 && !in.raster.empty())) return std::nullopt;
  const auto count = io::count_features(in.parcels ? "parcels" : "buildings", in.parcels ? *in.parcels : *in.buildings);
  if (count && *count > static_cast<std::int64_t>(auto_partition_above)) return auto_partition_size;
  return std::nullopt;
}

std::size_t partitions_at_once(std::size_t threads, std::size_t partitions, std::size_t size, double physical_bytes) {
  std::size_t at_once = std::max<std::size_t>(1, std::min(threads, partitions));
  const double one = partition_bytes_per_structure * static_cast<double>(size);
  if (physical_bytes > 0 && one > 0) at_once = std::min(at_once, static_cast<std::size_t>(std::max(1.0, std::floor(0.5 * physical_bytes / one))));
  return at_once;
}

std::string partitioned_build(const algorithms::build_params& parameters, context& c, std::size_t size, const progress& progress) {
  if (parameters.eps_listed && parameters.eps.size() > 1)
    throw error(status::bad_request, "parameters.partition_size: a build in partitions takes one eps (build each eps on its own)");
  if (parameters.image_weight > 0 && !c.request().inputs.raster.empty())
    throw error(status::bad_request, "parameters.partition_size: a build in partitions has no image term (image_weight 0, or no partition_size)");
  stage_clock clock;
  using step = algorithms::choice::partition_step;
  // Before any reading: a work directory that is not there would fail only at the first file
  // written, after the plan or the partition's build.
  if (parameters.work_dir && !std::filesystem::is_directory(*parameters.work_dir))
    throw error(status::bad_request, "parameters.work_dir: '" + *parameters.work_dir +
                                         "' is not a folder (make it first, where every worker of the build can reach it)");
  // A distributed build's plan step writes its plan into the work directory; its partition and
  // merge steps read it there rather than plan again, when it is this build's, of the inputs as
  // they are.
  const bool a_worker = parameters.work_dir && (parameters.partition_step == step::partition || parameters.partition_step == step::merge);
  std::optional<planned> given = a_worker ? load_plan(plan_file(*parameters.work_dir), plan_key(c)) : std::nullopt;
  if (a_worker && !given) log::emit(log::level::notice, "no plan of this build in '" + plan_file(*parameters.work_dir) + "': planning the partitions");
  partition::plan plan = given ? std::move(given->plan) : partition::make_plan(c.request().inputs, size, progress.sub(0.0, 0.05));
  if (plan.parcel_features + plan.building_features == 0) throw error(status::input_invalid, "the " + plan.frame_role + " layer has no features");
  const io::vector_layer& frame_layer = plan.parcels ? *plan.parcels : *plan.buildings;
  const geom::metric_frame frame(c.proj, frame_layer.crs.wkt, frame_layer.role + " layer '" + frame_layer.layer + "' of '" + frame_layer.path + "'");
  const geom::point centre = given ? given->centre : detail::plane_centre(frame, plan.centroids);
  std::vector<std::pair<double, double>>().swap(plan.centroids);
  log::emit(log::level::notice, "building in " + std::to_string(plan.partitions()) + " partitions of at most " + std::to_string(size) + " " + plan.frame_role);
  if (parameters.partition_step == step::plan && parameters.work_dir) save_plan(plan, centre, plan_key(c), plan_file(*parameters.work_dir));

  json report;
  report["urbandict_version"] = version_string();
  report["algorithm"] = c.asked().algorithm;
  report["parameters"] = c.asked().parameters;
  report["versions"] = versions_json();
  report["partitions"] = {{"count", plan.partitions()}, {"size", plan.frame_features}};
  if (parameters.work_dir && parameters.partition_step != step::all)
    report["partitions"]["plan"] = {{"file", plan_file(*parameters.work_dir)}, {"read", given.has_value()}};
  report["inputs"] = detail::partition_inputs_json(c.request().inputs, plan, geom::assembly{}, {});
  report["structures"] = {{"count", 0}};  // a plan makes none; a partition step says its own
  report["rejected"] = {{"count", 0}, {"by_reason", json::object()}};
  if (parameters.partition_step == step::plan) return finished_report(report, c.warnings, c.gdal_errors);
  if (parameters.partition_step == step::partition) {
    if (!parameters.partition_index || !parameters.work_dir)
      throw error(status::bad_request, "parameters.partition_step: a partition step needs partition_index and work_dir");
    if (*parameters.partition_index >= static_cast<std::int64_t>(plan.partitions()))
      throw error(status::bad_request, "parameters.partition_index: " + std::to_string(*parameters.partition_index) + " is past the plan's " +
                                           std::to_string(plan.partitions()) + " partitions (0 to " + std::to_string(plan.partitions() - 1) + ")");
    const auto p = static_cast<std::uint32_t>(*parameters.partition_index);
    partition_state state = build_partition(parameters, c, c.geos, plan, frame, centre, p, structures_file(*parameters.work_dir, p), progress.sub(0.05, 0.95));
    state.key = partition_key(c, plan);
    const std::string file = partition_file(*parameters.work_dir, p);
    save_partition(state, c.geos, file);
    report["partition"] = {{"index", p}, {"structures", state.count}, {"candidate_words", state.candidates.size()}, {"words", state.words}, {"file", file}};
    report["inputs"] = detail::partition_inputs_json(c.request().inputs, plan, state.counts, state.rejected);
    report["structures"] = state.tally.section();
    report["rejected"] = rejected_json(state.rejected);
    progress.report(1.0, "partition " + std::to_string(p + 1) + " built");
    return finished_report(report, c.warnings, c.gdal_errors);
  }
  if (parameters.partition_step == step::merge && !parameters.work_dir)
    throw error(status::bad_request, "parameters.partition_step: a merge needs the work_dir its partitions were built into");
  // On one machine, unless told where: a folder of its own, removed whatever happens.
  std::optional<detail::scratch_folder> scratch;
  if (!parameters.work_dir) scratch.emplace();
  const std::string work_dir = parameters.work_dir ? *parameters.work_dir : scratch->path;
  std::vector<geom::rejected_feature> rejected;
  partitioned_writer writer(parameters, c, plan, size, frame, centre, work_dir, parameters.partition_step == step::merge, rejected, clock);
  return write_results(c, result_inputs{report, frame_layer.crs.wkt, rejected}, writer, progress);
}

}  // namespace urbandict::run
