#include "export/staged_output.hpp"

#include <algorithm>
#include <filesystem>

#include "core/error.hpp"
#include "io/file_output.hpp"
#include "io/layer_writer.hpp"

namespace urbandict::exporting {
namespace fs = std::filesystem;

staged_output::staged_output(const std::string& target, bool as_directory, bool overwrite, const std::vector<std::string>& input_files)
    : m_target(target), m_directory(as_directory) {
  const fs::path path(target);
  std::error_code ec;
  if (path.filename().empty()) throw error(status::output, "output '" + target + "': names no file");
  if (!as_directory) {
    io::check_file_target(target, overwrite, input_files);
  } else {
    // A directory target: the file rules, but an existing directory is what is replaced.
    if (fs::exists(path, ec) && !fs::is_directory(path, ec))
      throw error(status::output, "output '" + target + "' is a file; this export writes a directory of one file per layer");
    if (!fs::exists(path, ec)) io::check_file_target(target, overwrite, input_files);
    else if (!overwrite) throw error(status::output, "output '" + target + "' exists; give overwrite (--overwrite) to replace it");
  }
  io::remove_abandoned_partials(target);
  m_staging = io::partial_path(target);
  fs::remove_all(m_staging, ec);
  if (!fs::create_directory(m_staging, ec)) throw error(status::output, "output '" + target + "': cannot create '" + m_staging + "': " + ec.message());
}

staged_output::~staged_output() {
  std::error_code ec;
  if (!m_committed) fs::remove_all(m_staging, ec);
}

std::string staged_output::staged(const std::string& filename) const { return (fs::path(m_staging) / filename).string(); }

std::string staged_output::staged_target() const { return m_directory ? m_staging : staged(fs::path(m_target).filename().string()); }

void staged_output::commit() {
  std::error_code ec;
  std::vector<fs::path> files;
  for (const auto& entry : fs::recursive_directory_iterator(m_staging, ec))
    if (entry.is_regular_file()) files.push_back(entry.path());
  for (const auto& f : files) io::sync_file(f.string());
  const fs::path target(m_target);
  if (m_directory) {
    // A directory cannot be renamed over a full one: the old one steps aside first, and is
    // removed only once the new one is in place.
    const std::string old = m_staging + ".old";
    const bool replacing = fs::exists(target, ec);
    if (replacing) {
      fs::remove_all(old, ec);
      fs::rename(target, old, ec);
      if (ec) throw error(status::output, "output '" + m_target + "': cannot move the old directory aside: " + ec.message());
    }
    fs::rename(m_staging, target, ec);
    if (ec) {
      if (replacing) fs::rename(old, target, ec);
      throw error(status::output, "output '" + m_target + "': cannot rename '" + m_staging + "' to it: " + ec.message());
    }
    if (replacing) fs::remove_all(old, ec);
    m_committed = true;
    return;
  }
  // The target's own file last: it is the one readers open, so a set is there once it is.
  const fs::path main_file = fs::path(staged_target());
  std::sort(files.begin(), files.end());
  std::stable_partition(files.begin(), files.end(), [&](const fs::path& f) { return f != main_file; });
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  for (const auto& f : files) {
    fs::rename(f, parent / f.filename(), ec);
    if (ec) throw error(status::output, "output '" + m_target + "': cannot rename '" + f.string() + "' beside it: " + ec.message());
  }
  fs::remove_all(m_staging, ec);
  m_committed = true;
}

}  // namespace urbandict::exporting
