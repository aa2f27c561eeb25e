#pragma once
// An export's files appear complete or not at all, and it publishes only the files it wrote.
// Everything is written into a staging directory first; commit() then publishes (one
// io::publication, file_output.hpp):
//  - a file target: each staged file beside the target (a Shapefile's sidecars first, the
//    file readers open last);
//  - a new directory target: the staging directory itself, renamed into place in one atomic
//    no-replace step;
//  - an existing directory target, empty or holding an earlier export (with overwrite): the
//    staging directory is made inside it, and each staged file is published into it. A
//    directory export writes a manifest (export_manifest_name) listing its files; a later
//    export replaces only files listed there, and a non-empty directory without one is the
//    user's and is refused. Nothing is ever removed: the result, or anything else of the
//    user's in the directory, stays.
// No staged file is published onto an input (the result) or its sidecars. Until commit() the
// destructor removes what was written.
#include <set>
#include <string>
#include <vector>

#include "io/file_output.hpp"

namespace urbandict::exporting {

// The manifest a directory export writes beside its files.
inline constexpr const char* export_manifest_name = "urbandict-export.json";

class staged_output {
public:
  // target: the file (or, when as_directory, the directory) to publish. Refuses an existing
  // file target unless `overwrite`; an existing non-empty directory unless it holds an earlier
  // export's manifest and `overwrite`; and any target that is one of the `inputs`. Throws
  // urbandict::error(status::output).
  staged_output(const std::string& target, bool as_directory, bool overwrite, const io::input_files& inputs);
  ~staged_output();
  staged_output(const staged_output&) = delete;
  staged_output& operator=(const staged_output&) = delete;

  // Where a file named `filename` is written before commit(): in the staging directory.
  std::string staged(const std::string& filename) const;
  // The staged path of the target itself (a file target), or the staging directory.
  std::string staged_target() const;
  // Before any work, for each file the export will write: it is not an input; beside a file
  // target it exists only with overwrite; in an existing directory it exists only as a file of
  // an earlier export. Throws urbandict::error(status::output) naming the file.
  void check_writable(const std::string& filename) const;
  // Where a file named `filename` of the staging directory is published.
  std::string published(const std::string& filename) const;

  void commit();

  const std::string& target() const noexcept { return m_target; }

private:
  std::string m_target;
  std::string m_staging;
  bool m_directory;
  bool m_into_existing = false;  // a directory target that exists: its files are published one by one
  std::set<std::string> m_earlier_files;  // of an existing directory target: its manifest's files
  bool m_overwrite;
  io::input_files m_inputs;
  bool m_committed = false;
};

}  // namespace urbandict::exporting
