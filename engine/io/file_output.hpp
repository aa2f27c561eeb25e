#pragma once
// The rules every output of a run follows, in one place: an output never lands on a file an
// input is made of; it is written complete under a hidden temporary name beside its target,
// every write, flush and close checked; and it is published by one rename, which without
// overwrite is atomic and refuses an existing target (two runs to one new path: one wins, the
// other gets "exists"). A run's outputs are published together, or none is. The GeoPackage
// writer (layer_writer.hpp), the exports (staged_output.hpp) and the plain files (an HTML
// report, a 3D model) all publish through publication below.
#include <sys/types.h>

#include <string>
#include <string_view>
#include <vector>

namespace urbandict::io {

// Every file a run's inputs are made of, as GDAL lists them (GDALGetFileList: a Shapefile's
// .shx/.dbf/.prj/.cpg, a raster's .ovr/.aux.xml and world file), with the sidecars GDAL or
// SQLite would read with them even where they do not exist yet (a GeoPackage's -wal/-shm/
// -journal, .aux.xml, .ovr, a Shapefile's .dbf/.prj/.cpg...): an output written at one of
// these would change what the input says. Held as canonical paths (symbolic links and ".."
// resolved) and, for files that exist, as device and inode numbers, so a hard link is seen.
class input_files {
public:
  input_files() = default;
  // Opens `path` with GDAL, read-only, and adds every file it lists; a path GDAL cannot open
  // is added alone (its reader will give the error). A GDAL virtual path (/vsizip/...) adds
  // the real archive it reads from.
  void add_dataset(const std::string& path);
  // Adds one file, with the sidecars that would be read with it, as a file of the input
  // dataset `source` (the file itself when "").
  void add_file(const std::string& path, const std::string& source = "");
  // The input file that writing `path` would replace, or "" when none.
  std::string clash(const std::string& path) const;
  // The input dataset that file belongs to ("" when none).
  std::string source_of(const std::string& path) const;

private:
  void add_one(const std::string& path, const std::string& source);
  struct entry {
    std::string source;
    std::string given;
    std::string canonical;
    bool exists = false;
    dev_t device = 0;
    ino_t inode = 0;
  };
  const entry* find(const std::string& path) const;
  std::vector<entry> m_entries;
};

// Refuses an input that is not a regular file or a directory: a FIFO, a character or block
// device or a socket. GDAL opening one would wait forever for a writer (a FIFO) or read
// without end (/dev/zero). Only plain paths are checked; a GDAL virtual path (/vsi...) and a
// path that does not exist are left to the reader, which names them. `what` names the
// parameter ("parcels", "raster", "result"). Throws urbandict::error(status::input_open).
void check_not_special_file(const std::string& path, const std::string& what);

// Throws urbandict::error(status::input_open), "<what> does not exist", unless GDAL can stat
// `path` or it names a connection rather than a file (a ':' in it: "PG:...", "WFS:...").
// `what` names the input with its path ("raster 'city.tif'").
void check_input_exists(const std::string& path, const std::string& what);

// Throws urbandict::error(status::output) when `target` is one of the `inputs`, naming it.
void check_not_input(const std::string& target, const input_files& inputs);

// The directory exists and may be written, the target is not a directory, not one of the
// `inputs`, and exists only if `overwrite`. Run before the work starts, so a bad target fails
// at once; publish() checks the same again at the end. Throws urbandict::error(status::output).
void check_file_target(const std::string& target, bool overwrite, const input_files& inputs);

// Flushes a file to disk (fsync), so a rename publishes bytes that are really there. Throws
// urbandict::error(status::output) naming the OS error ("disk full" for ENOSPC): on some file
// systems a full disk is seen only here.
void sync_file(const std::string& path, const std::string& target);

// The OS error `errno_value` in words, with "disk full" or "disk quota exceeded" said plainly.
std::string os_error(int errno_value);

// Moves the complete file (or directory) `temporary` to `target` in one rename. Without
// `overwrite` the rename refuses an existing target atomically (renameat2 RENAME_NOREPLACE;
// link() and unlink() of a file where the file system has no RENAME_NOREPLACE): of two runs
// publishing to one new path, exactly one succeeds, and the other gets "exists". Throws
// urbandict::error(status::output); `temporary` is then still there, for its owner to remove.
void publish_file(const std::string& temporary, const std::string& target, bool overwrite);

// The outputs of one run: each written complete to a temporary, then published together.
class publication {
public:
  publication(const input_files& inputs, bool overwrite) : m_inputs(inputs), m_overwrite(overwrite) {}
  ~publication();  // removes every temporary not published
  publication(const publication&) = delete;
  publication& operator=(const publication&) = delete;

  // Takes over the complete file `temporary`, to be published at `target`.
  void add(const std::string& temporary, const std::string& target);
  // Writes `bytes` to a temporary beside `target` (every write, the flush and the close
  // checked) and adds it. Throws urbandict::error(status::output) naming the OS error.
  void add_bytes(const std::string& target, std::string_view bytes);
  // The temporary that will be published at `target`, or "".
  std::string temporary_of(const std::string& target) const;
  // Checks every target against the inputs (none is written on one), then publishes each in
  // the order added. When one cannot be published, those published before it without
  // overwrite are removed again (they are this run's), so the run leaves none of them; with
  // overwrite a replaced file cannot come back, but every check that can fail is made before
  // the first rename. Throws urbandict::error(status::output).
  void publish();

private:
  struct item {
    std::string temporary, target;
  };
  input_files m_inputs;
  bool m_overwrite;
  std::vector<item> m_items;
  bool m_published = false;
};

// Writes `bytes` to `target` through a temporary beside it and publishes it (a publication
// of one file). Throws urbandict::error(status::output); no temporary file is left on failure.
void write_file(const std::string& target, std::string_view bytes, bool overwrite, const input_files& inputs);

// The hidden name every output is written under before it is renamed into place:
// ".<name>.partial-<pid>" beside the target, plus `suffix` (GDAL picks some formats by the
// extension, so the GeoPackage writer gives it).
std::string partial_path(const std::string& target, const std::string& suffix = "");

// Removes what runs killed while writing `target` left beside it: the partial_path() files (and
// their SQLite journals, or a staged directory) of processes that no longer exist on this
// machine. A process killed by SIGKILL cannot remove its own; the next run to the same target
// does. The partials of live processes, this one included, are left alone. (The check is of
// this machine's processes: a directory shared with another host's runs is not for this.)
void remove_abandoned_partials(const std::string& target);

}  // namespace urbandict::io
