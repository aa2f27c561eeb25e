#pragma once
// An export's files appear complete or not at all. Everything is written into a staging
// directory beside the target; commit() renames it over a directory target, or moves a file
// target's files out of it (a Shapefile's sidecars first, the file readers open last), so no
// reader ever sees a part of a set. Until commit() the destructor removes what was written.
#include <string>
#include <vector>

namespace urbandict::exporting {

class staged_output {
public:
  // target: the file (or, when as_directory, the directory) to publish. Refuses an existing
  // target unless `overwrite`, and any target that is one of `input_files`. Throws
  // urbandict::error(status::output).
  staged_output(const std::string& target, bool as_directory, bool overwrite, const std::vector<std::string>& input_files);
  ~staged_output();
  staged_output(const staged_output&) = delete;
  staged_output& operator=(const staged_output&) = delete;

  // Where a file named `filename` is written before commit(): in the staging directory.
  std::string staged(const std::string& filename) const;
  // The staged path of the target itself (a file target), or the staging directory.
  std::string staged_target() const;

  void commit();

  const std::string& target() const noexcept { return m_target; }

private:
  std::string m_target;
  std::string m_staging;
  bool m_directory;
  bool m_committed = false;
};

}  // namespace urbandict::exporting
