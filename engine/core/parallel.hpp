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

namespace detail {

// Runs work(caller) on `count` threads, this one included (caller is true on it alone), each
// under this thread's cap. A thread that cannot start leaves its share to those that did.
template <class Work>
void on_threads(std::size_t count, Work&& work) {
  const int cap = t_thread_cap;
  auto under_cap = [&](bool caller) {
    const scoped_thread_cap same_cap(cap);
    work(caller);
  };
  std::vector<std::thread> workers;
  try {
    for (std::size_t t = 1; t < count; ++t) workers.emplace_back(under_cap, false);
  } catch (...) {
    // Could not start a thread: the ones that did, and this one, do the work.
  }
  under_cap(true);
  for (auto& w : workers) w.join();
}

// The first exception of several threads, kept to be rethrown on the calling thread.
class first_failure {
public:
  void keep(std::exception_ptr e) {
    stop = true;
    std::lock_guard<std::mutex> lock(m_guard);
    if (!m_failure) m_failure = std::move(e);
  }
  void rethrow() const {
    if (m_failure) std::rethrow_exception(m_failure);
  }
  std::atomic<bool> stop{false};

private:
  std::mutex m_guard;
  std::exception_ptr m_failure;
};

}  // namespace detail

// threads 0: one per hardware thread; the run's cap (t_thread_cap) bounds either. p.check()
// runs between chunks (cancel is honoured).
// make() runs once on each thread that takes part, before its first index, and its result is
// that thread's own state for fn(state, i): a GEOS or PROJ context, which threads may not share.
// With a `message`, the calling thread also reports the share of indices handed out so far,
// from 0 when it starts (the callback is called on that thread alone, as the C ABI promises).
template <class Make, class Fn>
void parallel_for_with(std::size_t n, int threads, const progress& p, Make&& make, Fn&& fn, std::size_t chunk = 32,
                       const char* message = nullptr) {
  const std::size_t count = std::min(worker_count(threads), n / (2 * chunk) + 1);
  std::atomic<std::size_t> next{0};
  detail::first_failure failure;
  auto work = [&](bool caller) {
    try {
      auto state = make();
      while (!failure.stop.load(std::memory_order_relaxed)) {
        const std::size_t begin = next.fetch_add(chunk);
        if (begin >= n) break;
        if (caller && message != nullptr) p.report(static_cast<double>(begin) / static_cast<double>(n), message);
        else p.check();
        for (std::size_t i = begin; i < std::min(n, begin + chunk); ++i) fn(state, i);
      }
    } catch (...) {
      failure.keep(std::current_exception());
    }
  };
  // The first report comes before any thread starts: where the caller's first chunk falls
  // depends on the threads' race, and a run's reports should not.
  if (message != nullptr) p.report(0.0, message);
  detail::on_threads(count, work);
  failure.rethrow();
}

// parallel_for_with for many items of uneven cost (a nearest-neighbour query each): chunks of
// n / (64 x threads), 1 to 64 indices, so the threads finish together; p.check() before every
// index. done(state) runs on each thread after its last index, one thread at a time (to add up
// what the thread counted). With a `message`, the calling thread reports the share of indices
// finished after each of its chunks. `hardware` stands for the hardware threads when `threads`
// is 0 (1: one thread unless more are asked for).
template <class Make, class Fn, class Done>
void parallel_for_balanced(std::size_t n, int threads, const progress& p, Make&& make, Fn&& fn, Done&& done,
                           const char* message = nullptr, unsigned hardware = std::thread::hardware_concurrency()) {
  std::size_t count = worker_count(threads, hardware);
  const std::size_t chunk = std::clamp<std::size_t>(n / (64 * count), 1, 64);
  count = std::max<std::size_t>(1, std::min(count, (n + chunk - 1) / chunk));
  std::atomic<std::size_t> next{0}, finished{0};
  std::mutex done_guard;
  detail::first_failure failure;
  detail::on_threads(count, [&](bool caller) {
    try {
      auto state = make();
      while (!failure.stop.load(std::memory_order_relaxed)) {
        const std::size_t begin = next.fetch_add(chunk);
        if (begin >= n) break;
        const std::size_t end = std::min(n, begin + chunk);
        for (std::size_t i = begin; i < end; ++i) {
          p.check();
          fn(state, i);
        }
        const std::size_t so_far = finished.fetch_add(end - begin) + (end - begin);
        if (caller && message != nullptr) p.report(static_cast<double>(so_far) / static_cast<double>(n), message);
      }
      std::lock_guard<std::mutex> lock(done_guard);
      done(state);
    } catch (...) {
      failure.keep(std::current_exception());
    }
  });
  failure.rethrow();
}

template <class Fn>
void parallel_for(std::size_t n, int threads, const progress& p, Fn&& fn, std::size_t chunk = 32, const char* message = nullptr) {
  parallel_for_with(n, threads, p, [] { return 0; }, [&](int, std::size_t i) { fn(i); }, chunk, message);
}

}  // namespace urbandict
