#pragma once
// GDAL-style progress: a callback taking the completed fraction and a message, returning 0
// to cancel. Sub-steps get a scaled view (a step that is 30-60 % of the whole reports 0-1
// of its own), as GDALCreateScaledProgress does.
#include <atomic>
#include <string>

namespace urbandict {

using progress_fn = int (*)(double complete, const char* message, void* user_data);

class progress {
public:
  progress() = default;
  progress(progress_fn fn, void* user_data, const std::atomic<bool>* cancel_flag)
      : m_fn(fn), m_user_data(user_data), m_cancel_flag(cancel_flag) {}

  // Reports `fraction` (0..1 of this step) and throws urbandict::interrupted if the callback
  // returned 0 or a cancel was requested.
  void report(double fraction, const std::string& message) const;

  // Throws urbandict::interrupted if a cancel was requested; cheap enough for inner loops.
  void check() const;

  // The view of this progress for a sub-step covering [from, to] of this step.
  progress sub(double from, double to) const;

  // This progress, whose check() and report() also throw urbandict::interrupted once `stop` is
  // set (work beside it on another thread failed).
  progress stopping_on(const std::atomic<bool>* stop) const;
  // stopping_on() for work on another thread: no callback (the C ABI calls it on the run's
  // thread alone), the run's cancel still heard.
  progress on_worker(const std::atomic<bool>* stop) const;

private:
  progress_fn m_fn = nullptr;
  void* m_user_data = nullptr;
  const std::atomic<bool>* m_cancel_flag = nullptr;
  const std::atomic<bool>* m_stop_flag = nullptr;
  double m_from = 0.0;
  double m_to = 1.0;
};

}  // namespace urbandict
