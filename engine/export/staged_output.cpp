#include "export/staged_output.hpp"

#include <algorithm>
#include <filesystem>

#include "core/error.hpp"

namespace urbandict::exporting {
namespace fs = std::filesystem;

staged_output::staged_output(const std::string& target, bool as_directory, bool overwrite, const io::input_files& inputs)
    : m_target(target), m_directory(as_directory), m_overwrite(overwrite), m_inputs(inputs) {
  const fs::path path(target);
  std::error_code ec;
  if (path.filename().empty()) throw error(status::output, "output '" + target + "': names no file");
  // The staging directory's own name, beside a file or new directory, inside an existing one.
  std::string staging_for = target;
  if (!as_directory) {
    io::check_file_target(target, overwrite, inputs);
  } else if (!fs::exists(path, ec)) {
    io::check_file_target(target, overwrite, inputs);
  } else {
    if (!fs::is_directory(path, ec))
      throw error(status::output, "output '" + target + "' is a file; this export writes a directory of one file per layer");
    if (!overwrite && !fs::is_empty(path, ec))
      throw error(status::output, "output '" + target + "' exists and is not empty; give overwrite (--overwrite) to write into it "
                                  "(only the files this export writes are replaced)");
    // The checks of a file in it: writable, on a writable file system.
    io::check_file_target((path / "export").string(), true, inputs);
    m_into_existing = true;
    staging_for = (path / "export").string();
  }
  io::remove_abandoned_partials(staging_for);
  m_staging = io::partial_path(staging_for);
  fs::remove_all(m_staging, ec);
  if (!fs::create_directory(m_staging, ec)) throw error(status::output, "output '" + target + "': cannot create '" + m_staging + "': " + ec.message());
}

staged_output::~staged_output() {
  std::error_code ec;
  if (!m_committed) fs::remove_all(m_staging, ec);
}

std::string staged_output::staged(const std::string& filename) const { return (fs::path(m_staging) / filename).string(); }

std::string staged_output::staged_target() const { return m_directory ? m_staging : staged(fs::path(m_target).filename().string()); }

std::string staged_output::published(const std::string& filename) const {
  const fs::path target(m_target);
  if (m_directory) return (target / filename).string();
  return ((target.has_parent_path() ? target.parent_path() : fs::path(".")) / filename).string();
}

void staged_output::commit() {
  std::error_code ec;
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(m_staging, ec)) {
    if (!entry.is_regular_file()) throw error(status::output, "output '" + m_target + "': the export made '" + entry.path().string() + "', not a file");
    files.push_back(entry.path());
  }
  if (ec) throw error(status::output, "output '" + m_target + "': cannot list '" + m_staging + "': " + ec.message());
  for (const auto& f : files) io::sync_file(f.string(), published(f.filename().string()));
  io::publication out(m_inputs, m_overwrite);
  if (m_directory && !m_into_existing) {
    // Every file is checked against the inputs, then the whole directory is renamed into place.
    for (const auto& f : files) io::check_not_input(published(f.filename().string()), m_inputs);
    out.add(m_staging, m_target);
    out.publish();
    m_committed = true;
    return;
  }
  // The target's own file last: it is the one readers open, so a set is there once it is.
  const fs::path main_file = fs::path(staged_target());
  std::sort(files.begin(), files.end());
  std::stable_partition(files.begin(), files.end(), [&](const fs::path& f) { return f != main_file; });
  for (const auto& f : files) out.add(f.string(), published(f.filename().string()));
  out.publish();
  fs::remove_all(m_staging, ec);
  m_committed = true;
}

}  // namespace urbandict::exporting
