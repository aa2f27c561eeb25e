#pragma once
// The k nearest structures of every structure by the aligned distance of align.hpp.
//
// Exact method: every structure gets a rotation- and mirror-invariant feature vector, the
// magnitudes of the first `prefix_bins` bins of both channels' spectra scaled by
// sqrt(bin weight x channel weight) / N, plus its height x height_weight. By Parseval the
// Euclidean distance of two such vectors never exceeds compare().distance (for the metres RMS
// norm; for relative units and the max norm a derived bound is used, see
// detail/spectral_bounds.hpp). The vectors are indexed by a k-d tree (detail/kd_tree.hpp); a
// query visits candidates in increasing lower bound and runs the exact compare() only while
// that bound is not above its current k-th best distance, so the result is the brute-force
// one, ties included (detail/exact_search.hpp).
//
// Size-window method (the paper's section 5 option, approximate): structures sorted by mean
// radius, each compared only with the `window` structures on either side in that order
// (detail/size_window.hpp).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/progress.hpp"
#include "similarity/align.hpp"
#include "similarity/candidate_index.hpp"  // (callers had it from here)

namespace urbandict::similarity {

// 24 bytes (index and flag side by side): the lists hold k of them for every structure, at
// city scale a large part of the memory while the search runs.
struct neighbour {
  std::uint32_t index = 0;     // into the `all` vector
  bool mirrored = false;       // the alignment of compare(all[query], all[index], options.compare)
  double distance = 0;         // compare(all[query], all[index], options.compare).distance
  double rotation_deg = 0;     // and its rotation
};

struct knn_options {
  int k = 32;
  compare_options compare;
  int prefix_bins = 16;        // spectral bins per channel in the index's feature vectors
  enum class method { exact, size_window } how = method::exact;
  int window = 64;             // size_window: structures compared on each side in radius order
  int threads = 0;             // worker threads; 0: one per hardware thread (one while compare() is not
                               // thread-safe: see neighbours.cpp). Results never depend on it.
};

// What a call did, for benchmarks and tests: exact compare() calls made, queries answered.
struct knn_statistics {
  std::size_t compares = 0;
  std::size_t queries = 0;
};

// For every structure its k nearest others (fewer if there are not k others), sorted by
// (distance, index). The exact method returns exactly what comparing all pairs would.
// Calls p.check() between queries and p.report(fraction, "neighbours") from the calling thread.
std::vector<std::vector<neighbour>> nearest_neighbours(const std::vector<prepared>& all, const knn_options& options,
                                                       const progress& p, knn_statistics* statistics = nullptr);

// The k nearest of one structure, as nearest_neighbours(...)[query] would give them.
std::vector<neighbour> nearest_of(std::size_t query, const std::vector<prepared>& all, const knn_options& options,
                                  knn_statistics* statistics = nullptr);

}  // namespace urbandict::similarity
