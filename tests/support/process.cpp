#include "support/process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "support/test_support.hpp"

namespace urbandict::test {
namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

child_process::child_process(const std::vector<std::string>& argv, const std::vector<std::string>& prefix)
    : m_dir(scratch_dir("proc")), m_start(std::chrono::steady_clock::now()) {
  std::vector<std::string> all = prefix;
  all.insert(all.end(), argv.begin(), argv.end());
  std::vector<char*> args;
  for (auto& a : all) args.push_back(a.data());
  args.push_back(nullptr);
  const std::string out = m_dir + "/out", err = m_dir + "/err";
  m_pid = ::fork();
  if (m_pid < 0) throw std::runtime_error("fork failed");
  if (m_pid == 0) {
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(o, 1);
    ::dup2(e, 2);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
}

child_process::~child_process() {
  if (m_pid > 0) {
    ::kill(m_pid, SIGKILL);
    ::waitpid(m_pid, nullptr, 0);
  }
  std::error_code ec;
  std::filesystem::remove_all(m_dir, ec);
}

process_result child_process::wait(std::chrono::duration<double> bound) {
  process_result r;
  int status = 0;
  const auto deadline = m_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(bound);
  for (;;) {
    const pid_t done = ::waitpid(m_pid, &status, WNOHANG);
    if (done == m_pid) break;
    if (std::chrono::steady_clock::now() > deadline) {
      r.timed_out = true;
      ::kill(m_pid, SIGKILL);
      ::waitpid(m_pid, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  m_pid = -1;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - m_start).count();
  r.exited = WIFEXITED(status);
  r.exit_code = r.exited ? WEXITSTATUS(status) : -1;
  r.signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  r.out = slurp(m_dir + "/out");
  r.err = slurp(m_dir + "/err");
  return r;
}

process_result run_bounded(const std::vector<std::string>& argv, std::chrono::duration<double> bound) {
  child_process child(argv);
  return child.wait(bound);
}

}  // namespace urbandict::test
