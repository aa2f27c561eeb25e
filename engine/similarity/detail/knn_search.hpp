#pragma once
// What the nearest-neighbour searches share (neighbours.cpp, exact_search.cpp, size_window.cpp):
// the sorted lists of the k best, the search queue's entries, and the counted compare().
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <mutex>
#include <vector>

#include "core/progress.hpp"
#include "similarity/align.hpp"
#include "similarity/neighbours.hpp"

namespace urbandict::similarity::detail {

constexpr std::size_t check_every = 128;  // compare() calls between two progress checks

inline bool closer(const neighbour& a, const neighbour& b) {
  return a.distance < b.distance || (a.distance == b.distance && a.index < b.index);
}

// Keeps the best k of the offered neighbours, sorted by (distance, index).
inline void offer(std::vector<neighbour>& best, std::size_t k, const neighbour& n) {
  if (best.size() == k && !closer(n, best.back())) return;
  best.insert(std::upper_bound(best.begin(), best.end(), n, closer), n);
  if (best.size() > k) best.pop_back();
}

inline double kth_distance(const std::vector<neighbour>& best, std::size_t k) {
  return best.size() == k ? best.back().distance : std::numeric_limits<double>::infinity();
}

inline neighbour as_neighbour(std::size_t index, const comparison& c) {
  return {.index = static_cast<std::uint32_t>(index), .mirrored = c.mirrored, .distance = c.distance, .rotation_deg = c.rotation_deg};
}

struct entry {
  double key;
  std::uint32_t id;
  bool is_point;
};

// Min-heap order on the key; ties in a fixed order so the search is the same on every run.
// A function object, not a function, so that std::push_heap and pop_heap can inline it
// instead of calling through a pointer.
struct later {
  bool operator()(const entry& a, const entry& b) const {
    if (a.key != b.key) return a.key > b.key;
    if (a.is_point != b.is_point) return !a.is_point;
    return a.id > b.id;
  }
};

// A neighbour as the search keeps it: with the rotation of the pair in structure-id order (as
// compare() aligns it before turning it to the caller's order), which a later query of the
// other structure turns to its own order exactly as compare() would.
struct found {
  neighbour n;
  double canonical_rotation = 0;
  bool reusable = false;  // false when the two structures have the same id (no canonical order)
};

inline bool closer_found(const found& a, const found& b) { return closer(a.n, b.n); }

inline void offer(std::vector<found>& best, std::size_t k, const found& f) {
  if (best.size() == k && !closer(f.n, best.back().n)) return;
  best.insert(std::upper_bound(best.begin(), best.end(), f, closer_found), f);
  if (best.size() > k) best.pop_back();
}

inline double kth_distance(const std::vector<found>& best, std::size_t k) {
  return best.size() == k ? best.back().n.distance : std::numeric_limits<double>::infinity();
}

struct counters {
  std::size_t compares = 0;
  std::size_t queries = 0;
  std::vector<entry> heap;         // the search's workspace, one per thread
  std::vector<found> best;         // likewise
  std::vector<found> compared;     // likewise: the comparisons the query made
  std::mutex* serial = nullptr;    // held around compare() when it is not thread-safe
};

// compare(), counted, with a progress check now and then.
inline comparison exact(const prepared& a, const prepared& b, const compare_options& o, counters& c, const progress& p) {
  if (++c.compares % check_every == 0) p.check();
  if (c.serial == nullptr) return compare(a, b, o);
  std::lock_guard<std::mutex> lock(*c.serial);
  return compare(a, b, o);
}

}  // namespace urbandict::similarity::detail
