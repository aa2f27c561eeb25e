#include "io/file_output.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>

#include "core/error.hpp"

namespace urbandict::io {
namespace fs = std::filesystem;

void check_file_target(const std::string& target, bool overwrite, const std::vector<std::string>& input_files) {
  const fs::path path(target);
  std::error_code ec;
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (!fs::is_directory(parent, ec)) throw error(status::output, "output '" + target + "': the directory '" + parent.string() + "' does not exist");
  for (const auto& input : input_files) {
    if (fs::weakly_canonical(path, ec) == fs::weakly_canonical(input, ec) || (fs::exists(path, ec) && fs::equivalent(path, input, ec)))
      throw error(status::output, "output '" + target + "' is one of the inputs; urbandict never writes over its inputs");
  }
  if (fs::is_directory(path, ec)) throw error(status::output, "output '" + target + "' is a directory");
  if (fs::exists(path, ec) && !overwrite)
    throw error(status::output, "output '" + target + "' exists; give overwrite (--overwrite) to replace it");
  if (::access(parent.c_str(), W_OK) != 0)
    throw error(status::output, "output '" + target + "': " +
                                    (errno == EROFS ? "the directory '" + parent.string() + "' is on a read-only file system"
                                                    : "no permission to write in '" + parent.string() + "'"));
}

std::string partial_path(const std::string& target, const std::string& suffix) {
  const fs::path path(target);
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  return (parent / ("." + path.filename().string() + ".partial-" + std::to_string(::getpid()) + suffix)).string();
}

void remove_abandoned_partials(const std::string& target) {
  const fs::path path(target);
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  const std::string prefix = "." + path.filename().string() + ".partial-";
  std::error_code ec;
  std::vector<fs::path> abandoned;
  for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    std::size_t digits = prefix.size();
    while (digits < name.size() && name[digits] >= '0' && name[digits] <= '9') ++digits;
    if (digits == prefix.size() || digits - prefix.size() > 9) continue;
    // After the pid: nothing, an extension or a journal's "-wal": anything else is not ours.
    if (digits < name.size() && name[digits] != '.' && name[digits] != '-') continue;
    const auto pid = static_cast<pid_t>(std::stol(name.substr(prefix.size(), digits - prefix.size())));
    // kill(pid, 0) sends nothing; ESRCH says no such process (EPERM: one that is not ours, alive).
    if (pid == ::getpid() || pid <= 0 || ::kill(pid, 0) == 0 || errno != ESRCH) continue;
    abandoned.push_back(it->path());
  }
  for (const auto& p : abandoned) fs::remove_all(p, ec);
}

void write_file(const std::string& target, std::string_view bytes) {
  remove_abandoned_partials(target);
  const std::string temporary = partial_path(target);
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw error(status::output, "cannot create output '" + target + "' (temporary file '" + temporary + "')");
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n <= 0) break;
    written += static_cast<std::size_t>(n);
  }
  const bool complete = written == bytes.size() && ::fsync(fd) == 0;
  ::close(fd);
  std::error_code ec;
  if (!complete) {
    fs::remove(temporary, ec);
    throw error(status::output, "cannot write output '" + target + "': the disk may be full");
  }
  fs::rename(temporary, target, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw error(status::output, "cannot move the finished output to '" + target + "': " + ec.message());
  }
}

}  // namespace urbandict::io
