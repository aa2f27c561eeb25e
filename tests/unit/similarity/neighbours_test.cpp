// k nearest structures by aligned distance: the exact method against brute force (every pair,
// exact compare) on the real sample layers and on a 20 000-structure layer made of rotated,
// translated copies of the real Tenerife parcels; the size-window approximation; threads,
// progress and cancelling.
#include <gtest/gtest.h>

#include <thread>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>

#include <ogrsf_frmts.h>

#include "core/error.hpp"
#include "similarity/align.hpp"
#include "similarity/neighbours.hpp"
#include "similarity/signature.hpp"
#include "support/engine_support.hpp"
#include "support/test_support.hpp"
#include "support/tiled_city.hpp"

namespace urbandict {
namespace {

using similarity::knn_options;
using similarity::neighbour;

struct layer_signatures {
  test::built_structures built;
  std::vector<similarity::signature> sigs;
  std::vector<similarity::prepared> prepared;
};

// Structures, signatures (K = 64, N = 512) and spectra of a real layer.
void sign(layer_signatures& s, const test::layer_ref& parcels, const test::layer_ref& buildings = {},
          const geom::assembly_options& options = {}) {
  test::build_structures(s.built, parcels, buildings, options);
  s.sigs.reserve(s.built.result.structures.size());
  for (const auto& st : s.built.result.structures) s.sigs.push_back(similarity::boundary_signature(st, 64));
  for (const auto& sig : s.sigs) s.prepared.push_back(similarity::prepare(sig));
}

bool closer(const neighbour& a, const neighbour& b) {
  return a.distance < b.distance || (a.distance == b.distance && a.index < b.index);
}

// Every other structure, exact compare, sorted by (distance, index): the whole row.
std::vector<neighbour> brute_row(std::size_t q, const std::vector<similarity::prepared>& all,
                                 const similarity::compare_options& o) {
  std::vector<neighbour> row;
  row.reserve(all.size());
  for (std::size_t j = 0; j < all.size(); ++j) {
    if (j == q) continue;
    const auto c = similarity::compare(all[q], all[j], o);
    row.push_back({.index = static_cast<std::uint32_t>(j), .mirrored = c.mirrored, .distance = c.distance, .rotation_deg = c.rotation_deg});
  }
  std::sort(row.begin(), row.end(), closer);
  return row;
}

// Brute-force rows of the given queries, on two threads (each row is computed by one thread
// alone, so the rows do not depend on the split).
std::vector<std::vector<neighbour>> brute_rows(const std::vector<std::size_t>& queries, const std::vector<similarity::prepared>& all,
                                               const similarity::compare_options& o) {
  std::vector<std::vector<neighbour>> rows(queries.size());
  auto work = [&](std::size_t first) {
    for (std::size_t i = first; i < queries.size(); i += 2) rows[i] = brute_row(queries[i], all, o);
  };
  std::thread other(work, 1);
  work(0);
  other.join();
  return rows;
}

std::vector<std::size_t> every(std::size_t n) {
  std::vector<std::size_t> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = i;
  return v;
}

// The k first of a brute-force row must be the result, exactly: same indices in the same
// order, the same distances and alignments to the bit.
void expect_same(const std::vector<neighbour>& got, const std::vector<neighbour>& row, std::size_t k, const std::string& what) {
  const std::size_t expected = std::min(k, row.size());
  ASSERT_EQ(got.size(), expected) << what;
  for (std::size_t i = 0; i < expected; ++i) {
    ASSERT_EQ(got[i].index, row[i].index) << what << " rank " << i << ": distance " << got[i].distance << " vs " << row[i].distance;
    ASSERT_EQ(got[i].distance, row[i].distance) << what << " rank " << i;
    ASSERT_EQ(got[i].rotation_deg, row[i].rotation_deg) << what << " rank " << i;
    ASSERT_EQ(got[i].mirrored, row[i].mirrored) << what << " rank " << i;
  }
}

struct sample_case {
  std::string name;
  test::layer_ref parcels;
  test::layer_ref buildings;
  geom::assembly_options assembly;
};

std::vector<sample_case> sample_cases() {
  geom::assembly_options floors;
  floors.height_per_unit = 3.0;
  return {
      {"bubenec plots", {test::sample_data("bubenec.gpkg"), "plots"}, {}, {}},
      {"tenerife parcels", {test::sample_data("tenerife.gpkg"), "parcels"}, {}, {}},
      // Buildings on their lots and heights from floors: both channels and the height term.
      {"tenerife parcels+buildings", {test::sample_data("tenerife.gpkg"), "parcels"},
       {test::sample_data("tenerife.gpkg"), "buildings", "floors"}, floors},
  };
}

TEST(Neighbours, ExactEqualsBruteForceOnTheSampleLayers) {
  for (const auto& sample : sample_cases()) {
    layer_signatures s;
    sign(s, sample.parcels, sample.buildings, sample.assembly);
    const std::size_t n = s.prepared.size();
    if (sample.name == "bubenec plots") {
      EXPECT_EQ(n, 406u);
    }
    if (sample.name == "tenerife parcels") {
      EXPECT_EQ(n, 186u);
    }
    for (const bool mirror : {false, true}) {
      knn_options options;
      options.compare.mirror = mirror;
      if (sample.buildings.path.size() > 0) options.compare.height_weight = 0.5;
      const auto rows = brute_rows(every(n), s.prepared, options.compare);
      for (const int k : {8, 32}) {
        options.k = k;
        similarity::knn_statistics stats;
        const auto knn = similarity::nearest_neighbours(s.prepared, options, progress(), &stats);
        ASSERT_EQ(knn.size(), n);
        const std::string what = sample.name + (mirror ? " mirror" : "") + " k " + std::to_string(k);
        for (std::size_t q = 0; q < n; ++q) expect_same(knn[q], rows[q], static_cast<std::size_t>(k), what + " query " + std::to_string(q));
        EXPECT_EQ(stats.queries, n);
        const double per_query = static_cast<double>(stats.compares) / static_cast<double>(n);
        std::printf("[ stats    ] %s: %.1f exact compares per query of %zu (%.1f %% pruned)\n", what.c_str(), per_query, n - 1,
                    100.0 * (1.0 - per_query / static_cast<double>(n - 1)));
        // The index must prune: on real lots most pairs are far apart.
        if (sample.name == "bubenec plots") {
          EXPECT_LT(per_query, 0.5 * static_cast<double>(n - 1)) << what;
        }
      }
    }
  }
}

TEST(Neighbours, ExactEqualsBruteForceInRelativeUnitsAndMaxNorm) {
  for (const auto& sample : sample_cases()) {
    if (sample.name == "bubenec plots") continue;  // the Tenerife layers cover it, at a fifth of the cost
    layer_signatures s;
    sign(s, sample.parcels, sample.buildings, sample.assembly);
    const std::size_t n = s.prepared.size();
    for (const auto units : {similarity::error_units::metres, similarity::error_units::relative})
      for (const auto norm : {similarity::error_norm::rms, similarity::error_norm::max}) {
        if (units == similarity::error_units::metres && norm == similarity::error_norm::rms) continue;
        knn_options options;
        options.k = 8;
        options.compare.units = units;
        options.compare.norm = norm;
        options.compare.mirror = true;
        options.compare.building_weight = 2.0;
        if (sample.buildings.path.size() > 0) options.compare.height_weight = units == similarity::error_units::relative ? 0.01 : 0.5;
        const auto rows = brute_rows(every(n), s.prepared, options.compare);
        similarity::knn_statistics stats;
        const auto knn = similarity::nearest_neighbours(s.prepared, options, progress(), &stats);
        const std::string what = sample.name + (units == similarity::error_units::relative ? " relative" : " metres") +
                                 (norm == similarity::error_norm::max ? " max" : " rms");
        for (std::size_t q = 0; q < n; ++q) expect_same(knn[q], rows[q], 8, what + " query " + std::to_string(q));
        std::printf("[ stats    ] %s k 8: %.1f exact compares per query of %zu\n", what.c_str(),
                    static_cast<double>(stats.compares) / static_cast<double>(n), n - 1);
        // And the single query agrees with the whole run.
        for (const std::size_t q : {std::size_t{0}, n / 2, n - 1}) expect_same(similarity::nearest_of(q, s.prepared, options), rows[q], 8, what + " nearest_of");
      }
  }
}

// Every candidate within a radius of a structure is among what the index gives, in every norm
// and unit (the bounds are the exact search's), the structure itself never is, and the index
// prunes: on real lots most candidates are far.
TEST(Neighbours, CandidateIndexHoldsEveryCandidateWithinItsReach) {
  for (const auto& sample : sample_cases()) {
    layer_signatures s;
    sign(s, sample.parcels, sample.buildings, sample.assembly);
    const std::size_t n = s.prepared.size();
    // Every other structure is a candidate, and the structure itself too for the first half.
    std::vector<std::uint32_t> among;
    for (std::uint32_t i = 0; i < n; i += 2) among.push_back(i);
    for (std::uint32_t i = 1; i < n / 2; i += 2) among.push_back(i);
    for (const auto units : {similarity::error_units::metres, similarity::error_units::relative})
      for (const auto norm : {similarity::error_norm::rms, similarity::error_norm::max}) {
        similarity::compare_options o;
        o.units = units;
        o.norm = norm;
        o.mirror = norm == similarity::error_norm::max;
        if (sample.buildings.path.size() > 0) o.height_weight = units == similarity::error_units::relative ? 0.01 : 0.5;
        const double radius = units == similarity::error_units::relative ? 0.05 : 1.0;
        const similarity::candidate_index index(s.prepared, among, o);
        std::vector<std::uint32_t> near;
        std::size_t given = 0, within = 0;
        for (std::size_t q = 0; q < n; q += 3) {
          index.within(q, radius, near);
          EXPECT_TRUE(std::is_sorted(near.begin(), near.end()));
          EXPECT_EQ(std::count(near.begin(), near.end(), static_cast<std::uint32_t>(q)), 0);
          given += near.size();
          // The nearest few: as many as asked (or all there are), all among the others.
          std::vector<std::uint32_t> few, all_of_them;
          index.nearest_within(q, radius, 5, few);
          EXPECT_EQ(few.size(), std::min<std::size_t>(5, near.size()));
          EXPECT_TRUE(std::includes(near.begin(), near.end(), few.begin(), few.end()));
          index.nearest_within(q, radius, near.size() + 1, all_of_them);
          EXPECT_EQ(all_of_them, near);
          for (const std::uint32_t c : among) {
            if (c == q || !(similarity::compare(s.prepared[q], s.prepared[c], o).distance <= radius)) continue;
            ++within;
            EXPECT_TRUE(std::binary_search(near.begin(), near.end(), c)) << sample.name << ": candidate " << c << " of " << q;
          }
        }
        std::printf("[ stats    ] %s: %zu candidates given, %zu within the radius\n", sample.name.c_str(), given, within);
        if (sample.name == "bubenec plots" && units == similarity::error_units::metres && norm == similarity::error_norm::rms) {
          EXPECT_LT(given, (n / 3 + 1) * among.size() / 4);
        }
      }
  }
  EXPECT_THROW(similarity::candidate_index(std::vector<similarity::prepared>(), {0}, {}), std::invalid_argument);
}

TEST(Neighbours, TiesAreBrokenByIndexAsBruteForceBreaksThem) {
  // Every Tenerife parcel twice and some three times (the same prepared spectra again): every
  // distance from a query comes in equal pairs or triples, so ties straddle the k-th place.
  layer_signatures s;
  sign(s, {test::sample_data("tenerife.gpkg"), "parcels"});
  std::vector<similarity::prepared> all = s.prepared;
  all.insert(all.end(), s.prepared.begin(), s.prepared.end());
  all.insert(all.end(), s.prepared.begin(), s.prepared.begin() + 60);
  const std::size_t n = all.size();
  for (const bool mirror : {false, true}) {
    knn_options options;
    options.compare.mirror = mirror;
    const auto rows = brute_rows(every(n), all, options.compare);
    std::size_t straddling = 0;
    for (const int k : {1, 2, 3, 8, 9}) {
      options.k = k;
      const auto knn = similarity::nearest_neighbours(all, options, progress());
      for (std::size_t q = 0; q < n; ++q) {
        expect_same(knn[q], rows[q], static_cast<std::size_t>(k), "k " + std::to_string(k) + " query " + std::to_string(q));
        const auto kk = static_cast<std::size_t>(k);
        straddling += rows[q][kk].distance == rows[q][kk - 1].distance ? 1 : 0;
      }
      for (std::size_t q = 0; q < n; q += 23) expect_same(similarity::nearest_of(q, all, options), rows[q], static_cast<std::size_t>(k), "nearest_of");
    }
    EXPECT_GT(straddling, n);  // the test is about ties: there must be many at the cut
  }
}

TEST(Neighbours, ThreadsAndSingleQueriesGiveTheSameResults) {
  layer_signatures s;
  sign(s, {test::sample_data("bubenec.gpkg"), "plots"});
  knn_options options;
  options.k = 8;
  options.compare.mirror = true;
  options.threads = 1;
  const auto one = similarity::nearest_neighbours(s.prepared, options, progress());
  options.threads = 2;
  const auto two = similarity::nearest_neighbours(s.prepared, options, progress());
  options.threads = 5;  // more threads than cores
  const auto five = similarity::nearest_neighbours(s.prepared, options, progress());
  ASSERT_EQ(one.size(), s.prepared.size());
  for (std::size_t q = 0; q < one.size(); ++q) {
    expect_same(two[q], one[q], 8, "2 threads, query " + std::to_string(q));
    expect_same(five[q], one[q], 8, "5 threads, query " + std::to_string(q));
  }
  for (std::size_t q = 0; q < one.size(); q += 37) expect_same(similarity::nearest_of(q, s.prepared, options), one[q], 8, "nearest_of");
}

TEST(Neighbours, SmallInputsAndOddK) {
  layer_signatures s;
  sign(s, {test::sample_data("tenerife.gpkg"), "parcels"});
  std::vector<similarity::prepared> few(s.prepared.begin(), s.prepared.begin() + 5);
  knn_options options;
  options.k = 32;  // more than there are others
  for (const auto how : {knn_options::method::exact, knn_options::method::size_window}) {
    options.how = how;
    const auto knn = similarity::nearest_neighbours(few, options, progress());
    ASSERT_EQ(knn.size(), 5u);
    for (std::size_t q = 0; q < 5; ++q) expect_same(knn[q], brute_row(q, few, options.compare), 32, "5 structures");
  }
  options.how = knn_options::method::exact;
  options.k = 0;
  for (const auto& row : similarity::nearest_neighbours(few, options, progress())) EXPECT_TRUE(row.empty());
  EXPECT_TRUE(similarity::nearest_of(2, few, options).empty());
  EXPECT_TRUE(similarity::nearest_neighbours({}, options, progress()).empty());
  options.k = 1;
  const std::vector<similarity::prepared> single(s.prepared.begin(), s.prepared.begin() + 1);
  const auto alone = similarity::nearest_neighbours(single, options, progress());
  ASSERT_EQ(alone.size(), 1u);
  EXPECT_TRUE(alone[0].empty());
  EXPECT_THROW(similarity::nearest_of(5, few, options), std::out_of_range);
  // Any prefix length is a valid index, from one bin to the whole half spectrum.
  for (const int bins : {1, 3, 40, 257, 1000}) {
    options.k = 5;
    options.prefix_bins = bins;
    const auto knn = similarity::nearest_neighbours(s.prepared, options, progress());
    for (std::size_t q = 0; q < s.prepared.size(); q += 11)
      expect_same(knn[q], brute_row(q, s.prepared, options.compare), 5, "prefix " + std::to_string(bins));
  }
}

int count_calls(double, const char*, void* user) {
  ++*static_cast<int*>(user);
  return 1;
}

int refuse_after_first(double complete, const char*, void*) { return complete > 0 ? 0 : 1; }

TEST(Neighbours, ReportsProgressAndCanBeCancelled) {
  layer_signatures s;
  sign(s, {test::sample_data("bubenec.gpkg"), "plots"});
  knn_options options;
  options.k = 8;
  int calls = 0;
  similarity::nearest_neighbours(s.prepared, options, progress(&count_calls, &calls, nullptr));
  EXPECT_GE(calls, 3);
  EXPECT_THROW(similarity::nearest_neighbours(s.prepared, options, progress(&refuse_after_first, nullptr, nullptr)), interrupted);
  const std::atomic<bool> cancelled{true};
  for (const auto how : {knn_options::method::exact, knn_options::method::size_window}) {
    options.how = how;
    EXPECT_THROW(similarity::nearest_neighbours(s.prepared, options, progress(nullptr, nullptr, &cancelled)), interrupted);
  }
}

TEST(Neighbours, SizeWindowIsNeverBetterThanExact) {
  layer_signatures s;
  sign(s, {test::sample_data("bubenec.gpkg"), "plots"});
  const std::size_t n = s.prepared.size();
  ASSERT_EQ(n, 406u);
  knn_options options;
  options.k = 32;
  const auto exact = similarity::nearest_neighbours(s.prepared, options, progress());
  options.how = knn_options::method::size_window;
  similarity::knn_statistics stats;
  const auto window = similarity::nearest_neighbours(s.prepared, options, progress(), &stats);
  EXPECT_EQ(stats.compares, n * 128u);  // 64 on each side, shifted at the ends
  ASSERT_EQ(window.size(), n);
  std::size_t same_kth = 0;
  for (std::size_t q = 0; q < n; ++q) {
    ASSERT_EQ(window[q].size(), 32u) << q;
    for (std::size_t i = 0; i < window[q].size(); ++i) {
      const auto& w = window[q][i];
      EXPECT_NE(w.index, q);
      if (i > 0) {
        EXPECT_TRUE(closer(window[q][i - 1], w)) << q << " rank " << i;
      }
      // Each is the true distance of that pair.
      const auto c = similarity::compare(s.prepared[q], s.prepared[w.index], options.compare);
      EXPECT_EQ(w.distance, c.distance);
      EXPECT_EQ(w.rotation_deg, c.rotation_deg);
      // And no rank is better than the exact one.
      EXPECT_GE(w.distance, exact[q][i].distance) << q << " rank " << i;
    }
    EXPECT_GE(window[q].back().distance, exact[q].back().distance) << q;
    same_kth += window[q].back().distance == exact[q].back().distance ? 1 : 0;
  }
  std::printf("[ stats    ] size window 64: k-th distance exact for %zu of %zu queries\n", same_kth, n);
  // The approximation is not useless either: sizes do cluster shapes.
  EXPECT_GT(same_kth, n / 10);
  // A window as wide as the layer is the exact method.
  options.window = static_cast<int>(n);
  const auto wide = similarity::nearest_neighbours(s.prepared, options, progress());
  for (std::size_t q = 0; q < n; ++q) expect_same(wide[q], exact[q], 32, "full window " + std::to_string(q));
  for (std::size_t q = 0; q < n; q += 50) expect_same(similarity::nearest_of(q, s.prepared, options), wide[q], 32, "window nearest_of");
}

// `copies` copies of the whole Tenerife parcel block, each turned by a random angle and put in
// its own cell of a grid far apart (UTM 28N, so turns are rigid motions on the ground). Returns
// the source parcel (0..185) of each written FID.
std::map<std::int64_t, std::size_t> write_tiled_tenerife(const std::string& path, std::size_t copies, unsigned seed) {
  test::tiling t;
  t.sample = "tenerife.gpkg";
  t.layer = t.output_layer = "parcels";
  t.copies = copies;
  t.seed = seed;
  t.source_fields = true;
  return test::write_tiled_city(path, t);
}

TEST(Neighbours, ExactOnTwentyThousandCopiesOfRealParcels) {
  const std::string dir = test::scratch_dir("knn20k");
  const std::string path = dir + "/tiled.gpkg";
  const auto source_of = write_tiled_tenerife(path, 108, 20240611u);
  layer_signatures s;
  sign(s, {path, "parcels"});
  const std::size_t n = s.prepared.size();
  ASSERT_EQ(n, 108u * 186u);
  std::vector<std::size_t> source(n);
  for (std::size_t i = 0; i < n; ++i) source[i] = source_of.at(s.built.result.structures[i].source_fid);

  knn_options options;
  options.k = 8;
  similarity::knn_statistics stats;
  const auto knn = similarity::nearest_neighbours(s.prepared, options, progress(), &stats);
  ASSERT_EQ(knn.size(), n);

  std::vector<std::size_t> queries = every(n);
  std::mt19937 random(7u);
  std::shuffle(queries.begin(), queries.end(), random);
  queries.resize(200);
  const auto rows = brute_rows(queries, s.prepared, options.compare);
  for (std::size_t i = 0; i < queries.size(); ++i) expect_same(knn[queries[i]], rows[i], 8, "query " + std::to_string(queries[i]));

  // A copy's nearest are its siblings: the same real parcel at another angle, the nearest of
  // them within 1 % of its mean radius (ray sampling at another angle is all that differs).
  // Not all k of them always: the farthest-crossing signature of a lot that is not star-shaped
  // about its centroid jumps where the farthest edge changes, and a rotation moves the jumps
  // between rays (Tenerife parcel 90, 12.8 m: some copies have only a few siblings within 1 %,
  // the k-th at 2.6 %).
  std::size_t siblings = 0, within = 0, all = 0;
  double worst = 0;
  for (std::size_t q = 0; q < n; ++q) {
    const double radius = s.sigs[q].mean_radius;
    for (const auto& nb : knn[q]) {
      ++all;
      siblings += source[nb.index] == source[q] ? 1 : 0;
      within += source[nb.index] == source[q] && nb.distance <= 0.01 * radius ? 1 : 0;
    }
    worst = std::max(worst, knn[q].back().distance / radius);
    ASSERT_EQ(knn[q].size(), 8u);
    EXPECT_EQ(source[knn[q].front().index], source[q]) << "query " << q << " (parcel " << source[q] << ")";
    EXPECT_LE(knn[q].front().distance, 0.01 * radius) << "query " << q << " (parcel " << source[q] << ")";
  }
  const double per_query = static_cast<double>(stats.compares) / static_cast<double>(n);
  // Its time is BM_ExactKnn's (tests/bench/neighbours_bench.cpp).
  std::printf("[ stats    ] %zu structures: kNN k 8 with %.1f exact compares per query, %.2f %% of brute force\n", n, per_query,
              100.0 * per_query / static_cast<double>(n - 1));
  std::printf("[ stats    ] neighbours that are siblings %zu of %zu, siblings within 1 %% of the radius %zu; worst k-th %.4f radius\n",
              siblings, all, within, worst);
  EXPECT_GE(static_cast<double>(siblings), 0.99 * static_cast<double>(all));
  EXPECT_GE(static_cast<double>(within), 0.999 * static_cast<double>(all));
  // The index does its work: a few siblings' worth of compares, not the layer.
  EXPECT_LT(per_query, 0.05 * static_cast<double>(n));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace urbandict
