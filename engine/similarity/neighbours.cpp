#include "similarity/neighbours.hpp"

#include <algorithm>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>

#include "core/parallel.hpp"
#include "similarity/detail/exact_search.hpp"
#include "similarity/detail/knn_search.hpp"
#include "similarity/detail/size_window.hpp"
#include "similarity/detail/spectral_bounds.hpp"

namespace urbandict::similarity {
namespace {

using detail::as_neighbour;
using detail::bounds;
using detail::check_inputs;
using detail::counters;
using detail::exact;
using detail::exact_search;
using detail::finished_queries;
using detail::kth_distance;
using detail::offer;
using detail::radius_order;
using detail::window_query;

// compare() is reentrant (align.cpp keeps its KISS FFT plans per thread), so queries run on
// several threads; the switch stays so a change there can be undone here in one place.
constexpr bool compare_is_thread_safe = true;

// Runs fn(query, counters&) for every query on `threads` threads (this one included), in
// chunks taken in turn (core/parallel.hpp); reports progress from this thread. Each query's
// result depends on nothing but its own inputs, so the threads change nothing but the time.
template <class Fn>
counters for_each_query(std::size_t queries, int threads, const progress& p, Fn&& fn) {
  std::mutex serial;
  counters total;
  parallel_for_balanced(
      queries, threads, p,
      [&] {
        counters mine;
        if (!compare_is_thread_safe) mine.serial = &serial;
        return mine;
      },
      [&](counters& mine, std::size_t q) { fn(q, mine); },
      [&](const counters& mine) {
        total.compares += mine.compares;
        total.queries += mine.queries;
      },
      "neighbours", compare_is_thread_safe ? std::thread::hardware_concurrency() : 1u);
  return total;
}

void publish(knn_statistics* statistics, const counters& c) {
  if (statistics != nullptr) *statistics = {c.compares, c.queries};
}

}  // namespace

std::vector<std::vector<neighbour>> nearest_neighbours(const std::vector<prepared>& all, const knn_options& options,
                                                       const progress& p, knn_statistics* statistics) {
  check_inputs(all);
  std::vector<std::vector<neighbour>> out(all.size());
  const std::size_t k = all.empty() ? 0 : std::min(static_cast<std::size_t>(std::max(options.k, 0)), all.size() - 1);
  p.report(0.0, "neighbours");
  counters c;
  if (options.how == knn_options::method::size_window) {
    const radius_order r(all);
    c = for_each_query(all.size(), options.threads, p, [&](std::size_t q, counters& mine) {
      window_query(q, k, all, options, r, out[q], mine, p);
    });
  } else {
    const exact_search search(all, options);
    finished_queries shared(out);
    c = for_each_query(all.size(), options.threads, p, [&](std::size_t i, counters& mine) {
      const std::size_t q = search.in_tree_order(i);
      search.query(q, k, out[q], mine, p, &shared);
    });
  }
  p.report(1.0, "neighbours");
  publish(statistics, c);
  return out;
}

std::vector<neighbour> nearest_of(std::size_t query, const std::vector<prepared>& all, const knn_options& options,
                                  knn_statistics* statistics) {
  if (query >= all.size()) throw std::out_of_range("no structure number " + std::to_string(query));
  check_inputs(all);
  const std::size_t k = std::min(static_cast<std::size_t>(std::max(options.k, 0)), all.size() - 1);
  std::vector<neighbour> best;
  counters c;
  const progress none;
  if (k == 0) {
    publish(statistics, c);
    return best;
  }
  if (options.how == knn_options::method::size_window) {
    window_query(query, k, all, options, radius_order(all), best, c, none);
    publish(statistics, c);
    return best;
  }
  // One query: no tree, the candidates in increasing lower bound.
  const bounds b(all, options);
  std::vector<std::pair<double, std::size_t>> candidates;
  candidates.reserve(all.size());
  for (std::size_t j = 0; j < all.size(); ++j)
    if (j != query) candidates.emplace_back(b.pair(query, j), j);
  std::sort(candidates.begin(), candidates.end());
  for (const auto& [bound, j] : candidates) {
    const double kth = kth_distance(best, k);
    if (bound > kth) break;
    if (b.refinable() && best.size() == k && b.refined_above(query, j, kth)) continue;
    offer(best, k, as_neighbour(j, exact(all[query], all[j], options.compare, c, none)));
  }
  c.queries = 1;
  publish(statistics, c);
  return best;
}

}  // namespace urbandict::similarity
