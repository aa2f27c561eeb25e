#pragma once
#include <algorithm>
#include <cstddef>
#include <vector>

namespace urbandict::dictionary::detail {

// The queue's heap: four children a node, not two. At city scale it holds millions of entries
// (2.6 M at 100 000 structures, most of them stale by the time they come up), and a binary
// heap's pop walks some 21 levels of it, nearly each a cache miss; four children to a node
// halve the levels, and the four sit in two cache lines. Pops come out in the same order as
// from std::priority_queue with the same `Later`: the order is total on every live entry.
template <class T, class Later>
class four_ary_heap {
public:
  bool empty() const { return m_items.empty(); }
  const T& top() const { return m_items.front(); }
  void push(const T& x) {
    m_items.push_back(x);
    sift_up(m_items.size() - 1);
  }
  void pop() {
    const T last = m_items.back();
    m_items.pop_back();
    if (!m_items.empty()) sift_down(0, last);
  }
  std::size_t size() const { return m_items.size(); }
  // Adds many at once, then restores the heap bottom-up (linear, where pushing each is n log n).
  void push_all(const std::vector<T>& xs) {
    m_items.insert(m_items.end(), xs.begin(), xs.end());
    heapify();
  }
  // Gives its memory back: a drained heap keeps the capacity of its fullest moment (at city
  // scale the build's pairs within eps, 40 bytes each) for nothing.
  void release() { std::vector<T>().swap(m_items); }
  // Drops every entry `gone` says is (linear); the others keep their order.
  template <class Gone>
  void remove_if(Gone&& gone) {
    m_items.erase(std::remove_if(m_items.begin(), m_items.end(), gone), m_items.end());
    heapify();
  }

private:
  void heapify() {
    if (m_items.size() < 2) return;
    for (std::size_t i = (m_items.size() - 2) / 4 + 1; i-- > 0;) sift_down(i, m_items[i]);
  }
  void sift_up(std::size_t i) {
    const T x = m_items[i];
    while (i > 0) {
      const std::size_t parent = (i - 1) / 4;
      if (!Later()(m_items[parent], x)) break;
      m_items[i] = m_items[parent];
      i = parent;
    }
    m_items[i] = x;
  }
  void sift_down(std::size_t i, const T x) {
    const std::size_t n = m_items.size();
    for (;;) {
      const std::size_t first = 4 * i + 1;
      if (first >= n) break;
      std::size_t best = first;
      for (std::size_t c = first + 1; c < std::min(first + 4, n); ++c)
        if (Later()(m_items[best], m_items[c])) best = c;
      if (!Later()(x, m_items[best])) break;
      m_items[i] = m_items[best];
      i = best;
    }
    m_items[i] = x;
  }

  std::vector<T> m_items;
};

}  // namespace urbandict::dictionary::detail
