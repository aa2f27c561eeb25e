#include "similarity/detail/exact_search.hpp"

#include <algorithm>
#include <cmath>

namespace urbandict::similarity::detail {
namespace {

// Comparisons beyond the k nearest that a finished query keeps: the nearest of them, which are
// the ones the other structure's query is likely to need (its k-th distance is about the same).
// Without them a fifth of the comparisons were made a second time, of pairs whose first query
// had compared and dropped them; the nearest 16 hold about four fifths of what all of them
// would save (on 100 000 tiled Tenerife parcels 37.5 -> 32.5 comparisons a query, all 31.3;
// Bubenec plots 42.9 -> 37.2, all 35.0) for at most 384 bytes a structure while the search runs.
constexpr std::size_t farther_kept = 16;

// compare(all[q], all[j]) from the canonical rotation of the pair: what compare() does when
// the second structure has the lower id.
neighbour oriented(std::size_t j, double distance, double canonical_rotation, bool mirrored, bool q_is_lower) {
  double rotation = canonical_rotation;
  if (!q_is_lower && !mirrored && rotation != 0) rotation = 360.0 - rotation;
  return {.index = static_cast<std::uint32_t>(j), .mirrored = mirrored, .distance = distance, .rotation_deg = rotation};
}

// compare(all[q], all[j]), with the pair's canonical rotation: the comparison is made in
// structure-id order and turned to q's order as compare() itself does, bit for bit.
found exact_found(std::size_t q, std::size_t j, const std::vector<prepared>& all, const compare_options& o, counters& c,
                  const progress& p) {
  const std::int64_t iq = all[q].sig->structure_id, ij = all[j].sig->structure_id;
  if (iq == ij) return {as_neighbour(j, exact(all[q], all[j], o, c, p)), 0.0, false};
  const bool q_is_lower = iq < ij;
  const comparison r = q_is_lower ? exact(all[q], all[j], o, c, p) : exact(all[j], all[q], o, c, p);
  return {oriented(j, r.distance, r.rotation_deg, r.mirrored, q_is_lower), r.rotation_deg, true};
}

// The nearest farther_kept of the comparisons that did not end among the k nearest (with
// fewer than k found, every comparison did), in (distance, index) order, the pairs of equal
// ids left out (they have no canonical order).
void keep_farther(std::size_t k, const std::vector<found>& best, std::vector<found>& compared, std::vector<compared_pair>& out) {
  if (best.size() < k) return;
  const auto beyond = std::partition(compared.begin(), compared.end(), [&](const found& f) { return f.reusable && closer(best.back().n, f.n); });
  const auto kept = compared.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(farther_kept, static_cast<std::size_t>(beyond - compared.begin())));
  std::partial_sort(compared.begin(), kept, beyond, closer_found);
  out.reserve(static_cast<std::size_t>(kept - compared.begin()));
  for (auto f = compared.begin(); f != kept; ++f)
    out.push_back({f->n.distance, f->canonical_rotation, static_cast<std::uint32_t>(f->n.index), f->n.mirrored});
}

}  // namespace

void exact_search::query(std::size_t q, std::size_t k, std::vector<neighbour>& out, counters& c, const progress& p,
                         finished_queries* shared) const {
  std::vector<entry>& heap = c.heap;
  std::vector<found>& best = c.best;
  best.clear();
  heap.clear();
  c.compared.clear();
  if (k > 0 && !m_tree.nodes().empty()) search(q, k, best, c, p, shared);
  out.resize(best.size());
  for (std::size_t i = 0; i < best.size(); ++i) out[i] = best[i].n;
  out.shrink_to_fit();
  if (shared != nullptr) {
    auto& rotations = shared->canonical[q];
    rotations.resize(best.size());
    for (std::size_t i = 0; i < best.size(); ++i) rotations[i] = best[i].reusable ? best[i].canonical_rotation : NAN;
    keep_farther(k, best, c.compared, shared->farther[q]);
    shared->done[q].store(true, std::memory_order_release);
  }
  ++c.queries;
}

bool exact_search::from_finished(std::size_t q, std::uint32_t j, std::size_t k, double kth, std::vector<found>& best,
                                 const finished_queries& shared) const {
  if (!shared.done[j].load(std::memory_order_acquire)) return false;
  const std::vector<neighbour>& theirs = (*shared.results)[j];
  auto reuse = [&](double distance, double canonical, bool mirrored) {
    const bool q_is_lower = m_all[q].sig->structure_id < m_all[j].sig->structure_id;
    offer(best, k, found{oriented(j, distance, canonical, mirrored, q_is_lower), canonical, true});
    return true;
  };
  for (std::size_t i = 0; i < theirs.size(); ++i) {
    if (theirs[i].index != q) continue;
    const double canonical = shared.canonical[j][i];
    if (std::isnan(canonical)) return false;  // same ids: no canonical order, compare afresh
    return reuse(theirs[i].distance, canonical, theirs[i].mirrored);
  }
  // Not among j's k nearest: d(q, j) >= j's k-th distance (ties go by index, so equal is possible).
  if (theirs.size() == k && theirs.back().distance > kth) return true;
  for (const compared_pair& f : shared.farther[j])
    if (f.index == q) return reuse(f.distance, f.canonical_rotation, f.mirrored);
  return false;
}

void exact_search::search(std::size_t q, std::size_t k, std::vector<found>& best, counters& c, const progress& p,
                          const finished_queries* shared) const {
  std::vector<entry>& heap = c.heap;
  const std::size_t qs = m_bounds.slot_of(q);
  const double* fq = m_bounds.row(qs);
  heap.push_back({m_bounds.cell(qs, m_tree.box_distance2(0, fq)), 0, false});
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), later{});
    const entry top = heap.back();
    heap.pop_back();
    const double kth = kth_distance(best, k);
    if (top.key > kth) break;
    if (top.is_point) {
      if (shared != nullptr && from_finished(q, top.id, k, kth, best, *shared)) continue;
      const found f = exact_found(q, top.id, m_all, m_o.compare, c, p);
      if (shared != nullptr) c.compared.push_back(f);
      offer(best, k, f);
      continue;
    }
    const kd_tree::node& n = m_tree.nodes()[top.id];
    if (n.left < 0) {
      // The candidate goes into the queue under its bound with every bin: candidates are
      // then compared in the order of the tighter bound, so the k-th distance falls sooner
      // and fewer candidates are compared before the search ends.
      for (std::uint32_t first = n.begin; first < n.end; first += bounds::leaf_capacity) {
        const std::size_t count = std::min<std::size_t>(bounds::leaf_capacity, n.end - first);
        double prefix[bounds::leaf_capacity], full[bounds::leaf_capacity];
        m_bounds.leaf(qs, first, count, prefix, full);
        for (std::size_t i = 0; i < count; ++i) {
          const std::uint32_t j = m_tree.point(first + i);
          if (j == q || prefix[i] > kth || full[i] > kth) continue;
          heap.push_back({full[i], j, true});
          std::push_heap(heap.begin(), heap.end(), later{});
        }
      }
      continue;
    }
    for (const std::int32_t child : {n.left, n.right}) {
      const double b = m_bounds.cell(qs, m_tree.box_distance2(static_cast<std::size_t>(child), fq));
      if (b > kth) continue;
      heap.push_back({b, static_cast<std::uint32_t>(child), false});
      std::push_heap(heap.begin(), heap.end(), later{});
    }
  }
}

}  // namespace urbandict::similarity::detail
