#pragma once
// Independent work on several threads: fn(i) for i in [0, n), in chunks taken in turn. Each
// call may only write its own slot, so the result never depends on the threads or their timing.
// The first exception thrown stops the others and is rethrown on the calling thread.
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "core/progress.hpp"

namespace urbandict {

// The most threads a run may use, 0 for no cap (ud_set_threads). It belongs to the thread that
// runs and is handed to every worker that a parallel_for starts, so work nested in a worker
// keeps the run's cap, and two runs in two threads keep theirs apart.
inline thread_local int t_thread_cap = 0;

class scoped_thread_cap {
public:
  explicit scoped_thread_cap(int cap) noexcept : m_previous(t_thread_cap) { t_thread_cap = cap; }
  ~scoped_thread_cap() { t_thread_cap = m_previous; }
  scoped_thread_cap(const scoped_thread_cap&) = delete;
  scoped_thread_cap& operator=(const scoped_thread_cap&) = delete;

private:
  int m_previous;
};

// The threads a parallel stage asking for `threads` (0: one per hardware thread) may use,
// under the run's cap; never less than 1.
inline std::size_t worker_count(int threads, unsigned hardware = std::thread::hardware_concurrency()) {
  std::size_t count = threads > 0 ? static_cast<std::size_t>(threads) : std::max(1u, hardware);
  if (t_thread_cap > 0) count = std::min(count, static_cast<std::size_t>(t_thread_cap));
  return std::max<std::size_t>(1, count);
}

// threads 0: one per hardware thread; the run's cap (t_thread_cap) bounds either. p.check()
// runs between chunks (cancel is honoured).
// make() runs once on each thread that takes part, before its first index, and its result is
// that thread's own state for fn(state, i): a GEOS or PROJ context, which threads may not share.
// With a `message`, the calling thread also reports the share of indices handed out so far,
// from 0 when it starts (the callback is called on that thread alone, as the C ABI promises).
template <class Make, class Fn>
void parallel_for_with(std::size_t n, int threads, const progress& p, Make&& make, Fn&& fn, std::size_t chunk = 32,
                       const char* message = nullptr) {
  std::size_t count = std::min(worker_count(threads), n / (2 * chunk) + 1);
  std::atomic<std::size_t> next{0};
  std::atomic<bool> stop{false};
  std::mutex guard;
  std::exception_ptr failure;
  const int cap = t_thread_cap;
  auto work = [&](bool caller) {
    const scoped_thread_cap same_cap(cap);
    try {
      auto state = make();
      while (!stop.load(std::memory_order_relaxed)) {
        const std::size_t begin = next.fetch_add(chunk);
        if (begin >= n) break;
        if (caller && message != nullptr) p.report(static_cast<double>(begin) / static_cast<double>(n), message);
        else p.check();
        for (std::size_t i = begin; i < std::min(n, begin + chunk); ++i) fn(state, i);
      }
    } catch (...) {
      stop = true;
      std::lock_guard<std::mutex> lock(guard);
      if (!failure) failure = std::current_exception();
    }
  };
  // The first report comes before any thread starts: where the caller's first chunk falls
  // depends on the threads' race, and a run's reports should not.
  if (message != nullptr) p.report(0.0, message);
  std::vector<std::thread> workers;
  try {
    for (std::size_t t = 1; t < count; ++t) workers.emplace_back(work, false);
  } catch (...) {
    // Could not start a thread: the ones that did, and this one, do the work.
  }
  work(true);
  for (auto& w : workers) w.join();
  if (failure) std::rethrow_exception(failure);
}

template <class Fn>
void parallel_for(std::size_t n, int threads, const progress& p, Fn&& fn, std::size_t chunk = 32, const char* message = nullptr) {
  parallel_for_with(n, threads, p, [] { return 0; }, [&](int, std::size_t i) { fn(i); }, chunk, message);
}

}  // namespace urbandict
