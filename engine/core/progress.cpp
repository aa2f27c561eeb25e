#include "core/progress.hpp"

#include <algorithm>

#include "core/error.hpp"

namespace urbandict {

void progress::check() const {
  if (m_cancel_flag != nullptr && m_cancel_flag->load(std::memory_order_relaxed)) throw interrupted();
  if (m_stop_flag != nullptr && m_stop_flag->load(std::memory_order_relaxed)) throw interrupted();
}

void progress::report(double fraction, const std::string& message) const {
  check();
  if (m_fn == nullptr) return;
  const double clamped = std::clamp(fraction, 0.0, 1.0);
  const double overall = m_from + (m_to - m_from) * clamped;
  if (m_fn(overall, message.c_str(), m_user_data) == 0) throw interrupted();
}

progress progress::sub(double from, double to) const {
  progress scaled = *this;
  scaled.m_from = m_from + (m_to - m_from) * from;
  scaled.m_to = m_from + (m_to - m_from) * to;
  return scaled;
}

progress progress::stopping_on(const std::atomic<bool>* stop) const {
  progress stopping = *this;
  stopping.m_stop_flag = stop;
  return stopping;
}

progress progress::on_worker(const std::atomic<bool>* stop) const {
  progress worker = stopping_on(stop);
  worker.m_fn = nullptr;
  worker.m_user_data = nullptr;
  return worker;
}

}  // namespace urbandict
