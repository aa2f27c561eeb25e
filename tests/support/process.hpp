#pragma once
// Running a program without a shell (its arguments reach it byte for byte, quotes, non-UTF-8
// and all), with a time bound, telling an exit from a signal: what the robustness tests need
// to prove "no crash, no hang".
#include <chrono>
#include <string>
#include <vector>

#include <sys/types.h>

namespace urbandict::test {

struct process_result {
  bool exited = false;     // exited by itself (exit_code is then its status)
  int exit_code = -1;
  int signal = 0;          // the signal that ended it, if one did
  bool timed_out = false;  // still running at the bound: killed with SIGKILL
  double seconds = 0;
  std::string out;
  std::string err;
};

// Starts argv[0] (a path) with argv; stdout and stderr go to files read back at the end.
class child_process {
public:
  explicit child_process(const std::vector<std::string>& argv, const std::vector<std::string>& prefix = {});
  ~child_process();
  child_process(const child_process&) = delete;
  child_process& operator=(const child_process&) = delete;

  pid_t pid() const noexcept { return m_pid; }
  // Waits up to `bound`; past it the process is killed (SIGKILL) and timed_out is set.
  process_result wait(std::chrono::duration<double> bound);

private:
  pid_t m_pid = -1;
  std::string m_dir;
  std::chrono::steady_clock::time_point m_start;
};

process_result run_bounded(const std::vector<std::string>& argv, std::chrono::duration<double> bound);

}  // namespace urbandict::test
