#pragma once
// Seconds spent in each stage of a run, for the report's timings (never written to an output:
// they vary from run to run).
#include <chrono>

namespace urbandict {

class stage_clock {
public:
  // Seconds since the clock was made or since the last lap.
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(now - m_last).count();
    m_last = now;
    return seconds;
  }

private:
  std::chrono::steady_clock::time_point m_last = std::chrono::steady_clock::now();
};

}  // namespace urbandict
