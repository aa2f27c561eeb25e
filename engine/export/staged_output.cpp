#include "export/staged_output.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/version.hpp"

namespace urbandict::exporting {
namespace fs = std::filesystem;

namespace {

// The files an earlier export listed in the directory's manifest; false when the directory
// has no manifest, or one this export cannot read (then it is not taken as an export's).
bool read_manifest(const fs::path& directory, std::set<std::string>& files) {
  std::ifstream in(directory / export_manifest_name, std::ios::binary);
  if (!in) return false;
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const nlohmann::json manifest = nlohmann::json::parse(text, nullptr, false);
  if (!manifest.is_object() || !manifest.contains("files") || !manifest["files"].is_array()) return false;
  for (const auto& f : manifest["files"]) {
    // Only plain names of files in the directory itself: a manifest naming "../x" or "/etc/x"
    // is not one this tool wrote.
    if (!f.is_string()) return false;
    const std::string name = f.get<std::string>();
    if (name.empty() || fs::path(name).filename().string() != name || name == "." || name == "..") return false;
    files.insert(name);
  }
  return true;
}

}  // namespace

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
    if (!fs::is_empty(path, ec)) {
      // A directory of the user's is never written into: only a new or empty one, or one an
      // earlier export wrote (its manifest says which files are the tool's to replace).
      if (!read_manifest(path, m_earlier_files))
        throw error(status::output, "output '" + target + "' is a directory that holds other files and no earlier urbandict export (no " +
                                    std::string(export_manifest_name) + " in it); export into a new or empty directory");
      if (!overwrite)
        throw error(status::output, "output '" + target + "' holds an earlier export; give overwrite (--overwrite) to replace its files "
                                    "(only the files that export wrote are replaced)");
    }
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

void staged_output::check_writable(const std::string& filename) const {
  const std::string file = published(filename);
  io::check_not_input(file, m_inputs);
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(file, ec))) return;
  if (!m_directory && !m_overwrite)
    throw error(status::output, "output '" + m_target + "': '" + file + "', a file it writes, exists; give overwrite (--overwrite) to replace it");
  if (m_into_existing && !m_earlier_files.count(filename))
    throw error(status::output, "output '" + m_target + "': '" + file + "' exists and is not a file an earlier export wrote (" +
                                std::string(export_manifest_name) + " does not list it); it is left alone, so this export cannot write there");
}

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
  if (m_directory) {
    // The manifest lists every file of this export and those of earlier exports still there,
    // so a later export may replace them and nothing else.
    std::set<std::string> listed;
    for (const auto& f : files) listed.insert(f.filename().string());
    for (const auto& name : m_earlier_files)
      if (fs::exists(fs::symlink_status(published(name), ec))) listed.insert(name);
    listed.erase(export_manifest_name);
    const nlohmann::json manifest = {{"written_by", std::string("urbandict ") + version_string()},
                                     {"about", "the files urbandict export wrote into this directory; a later export with --overwrite replaces only these"},
                                     {"files", listed}};
    const fs::path manifest_file = fs::path(m_staging) / export_manifest_name;
    io::write_file(manifest_file.string(), manifest.dump(2) + "\n", true, m_inputs);
    // Published first: should a later rename fail, the manifest still names every file of the
    // tool's that may then be there.
    files.insert(files.begin(), manifest_file);
  }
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
  std::sort(files.begin() + (m_directory ? 1 : 0), files.end());
  std::stable_partition(files.begin(), files.end(), [&](const fs::path& f) { return f != main_file; });
  for (const auto& f : files) out.add(f.string(), published(f.filename().string()));
  out.publish();
  fs::remove_all(m_staging, ec);
  m_committed = true;
}

}  // namespace urbandict::exporting
