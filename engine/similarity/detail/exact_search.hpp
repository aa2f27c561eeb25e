#pragma once
// The exact k nearest neighbours: a best-first search of the k-d tree of the spectral bounds
// (neighbours.hpp states the method), reusing what the queries already finished found.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/progress.hpp"
#include "similarity/detail/kd_tree.hpp"
#include "similarity/detail/knn_search.hpp"
#include "similarity/detail/spectral_bounds.hpp"
#include "similarity/neighbours.hpp"

namespace urbandict::similarity::detail {

// A comparison a query made that did not end among its k nearest, kept for the other structure's
// query: the pair's distance and canonical rotation, as found keeps them.
struct compared_pair {
  double distance = 0;
  double canonical_rotation = 0;
  std::uint32_t index = 0;
  bool mirrored = false;
};

// What finished queries leave for the others. d(a, b) = d(b, a) exactly (compare() aligns every
// pair in structure-id order), so when q meets a candidate c whose own query has finished:
// if q is among c's k nearest, the pair's comparison is there; if not, and c has k, then
// d(q, c) >= c's k-th distance, a lower bound as good as any other; and if that bound is not
// enough, the comparison may still be among those c made and kept (farther_kept). The results
// are the same whichever queries have finished (a query being answered on another thread
// simply does not count yet), so they do not depend on the threads; only the number of
// compare() calls does.
struct finished_queries {
  const std::vector<std::vector<neighbour>>* results = nullptr;
  std::vector<std::vector<double>> canonical;  // per query, its neighbours' canonical rotations (NaN: not reusable)
  std::vector<std::vector<compared_pair>> farther;  // per query, comparisons kept beyond the k nearest
  std::unique_ptr<std::atomic<bool>[]> done;   // set (release) once results[q], canonical[q] and farther[q] are written

  explicit finished_queries(const std::vector<std::vector<neighbour>>& out)
      : results(&out), canonical(out.size()), farther(out.size()), done(new std::atomic<bool>[out.size()]) {
    for (std::size_t i = 0; i < out.size(); ++i) done[i].store(false, std::memory_order_relaxed);
  }
};

// Best-first search of the k-d tree: cells and candidates in increasing lower bound, exact
// distances while the next bound is not above the current k-th best.
class exact_search {
public:
  exact_search(const std::vector<prepared>& all, const knn_options& options)
      : m_all(all), m_o(options), m_bounds(all, options), m_tree(m_bounds) {
    m_bounds.arrange(m_tree.order());
  }

  // The i-th structure in the tree's leaf order. Queries taken in this order come in runs of
  // alike structures (the same leaf, then its neighbouring cells), which visit mostly the same
  // candidates: their features and spectra are still in the cache from the previous query,
  // where in input order every query reads its candidates afresh from memory. The results do
  // not depend on the order.
  std::size_t in_tree_order(std::size_t i) const { return m_tree.point(i); }

  // The k nearest of q into `out` (and, with `shared`, their canonical rotations into
  // shared->canonical[q], q then marked done).
  void query(std::size_t q, std::size_t k, std::vector<neighbour>& out, counters& c, const progress& p,
             finished_queries* shared = nullptr) const;

private:
  void search(std::size_t q, std::size_t k, std::vector<found>& best, counters& c, const progress& p,
              const finished_queries* shared) const;
  // What a finished query of j says about the pair (q, j): its comparison, or that it is
  // farther than `kth` (true), or nothing (false).
  bool from_finished(std::size_t q, std::uint32_t j, std::size_t k, double kth, std::vector<found>& best,
                     const finished_queries& shared) const;

  const std::vector<prepared>& m_all;
  const knn_options& m_o;
  bounds m_bounds;
  kd_tree m_tree;
};

}  // namespace urbandict::similarity::detail
