#include "io/file_output.hpp"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>  // renameat2 (glibc 2.28+, _GNU_SOURCE)
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include <cpl_string.h>
#include <gdal_priv.h>

#include "core/error.hpp"
#include "io/gdal_errors.hpp"

namespace urbandict::io {
namespace fs = std::filesystem;
namespace {

fs::path parent_of(const fs::path& path) { return path.has_parent_path() ? path.parent_path() : fs::path("."); }

std::string canonical_of(const std::string& path) {
  std::error_code ec;
  const fs::path absolute = fs::absolute(path, ec);
  if (ec) return path;
  const fs::path canonical = fs::weakly_canonical(absolute, ec);
  return ec ? absolute.lexically_normal().string() : canonical.string();
}

bool is_virtual(const std::string& path) { return path.rfind("/vsi", 0) == 0; }

// The local file a GDAL virtual path reads from: for /vsizip/dir/a.zip/x.gpkg, dir/a.zip (the
// longest leading part that is a regular file); "" for what is not on this machine (/vsicurl/,
// /vsimem/).
std::string archive_of(const std::string& path) {
  const std::size_t slash = path.find('/', 1);
  if (slash == std::string::npos) return "";
  fs::path rest = path.substr(slash + 1);
  std::error_code ec;
  while (!rest.empty() && rest != rest.root_path()) {
    if (fs::is_regular_file(rest, ec)) return rest.string();
    rest = rest.parent_path();
  }
  return "";
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

// ------------------------------------------------------------------------------ input files

void input_files::add_one(const std::string& path, const std::string& source) {
  if (path.empty()) return;
  if (is_virtual(path)) {
    const std::string archive = archive_of(path);
    if (!archive.empty()) add_file(archive, source);
    return;
  }
  entry e;
  e.source = source;
  e.given = path;
  e.canonical = canonical_of(path);
  for (const auto& known : m_entries)
    if (known.canonical == e.canonical) return;
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    e.exists = true;
    e.device = st.st_dev;
    e.inode = st.st_ino;
  }
  m_entries.push_back(std::move(e));
}

void input_files::add_file(const std::string& path, const std::string& given_source) {
  if (path.empty()) return;
  const std::string& source = given_source.empty() ? path : given_source;
  add_one(path, source);
  if (is_virtual(path)) return;
  // SQLite's journals (a GeoPackage, SpatiaLite, a result), GDAL's auxiliary files of any
  // dataset (.aux.xml, external overviews and masks).
  for (const char* suffix : {"-wal", "-shm", "-journal", ".aux.xml", ".ovr", ".msk"}) add_one(path + suffix, source);
  // A Shapefile is the files of one stem; GDAL reads those beside whichever is given.
  const fs::path p(path);
  const std::string ext = lower(p.extension().string());
  if (ext == ".shp" || ext == ".shx" || ext == ".dbf") {
    for (const char* sidecar : {".shp", ".shx", ".dbf", ".prj", ".cpg", ".qix", ".sbn", ".sbx", ".qpj", ".shp.xml"}) {
      fs::path other = p;
      other.replace_extension(sidecar);
      add_one(other.string(), source);
      std::string upper = sidecar;
      for (auto& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      other.replace_extension(upper);
      add_one(other.string(), source);
    }
  }
}

void input_files::add_dataset(const std::string& path) {
  if (path.empty()) return;
  add_file(path, path);
  if (is_virtual(path)) return;
  // Only what can be opened without blocking: GDAL opening a FIFO would wait for a writer.
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !(S_ISREG(st.st_mode) || S_ISDIR(st.st_mode))) return;
  gdal_error_capture quiet;  // an input GDAL cannot open is its reader's error to give
  GDALDatasetH ds = GDALOpenEx(path.c_str(), GDAL_OF_READONLY | GDAL_OF_VECTOR | GDAL_OF_RASTER, nullptr, nullptr, nullptr);
  if (ds == nullptr) return;
  char** files = GDALGetFileList(ds);
  for (char** f = files; f != nullptr && *f != nullptr; ++f) add_file(*f, path);
  CSLDestroy(files);
  GDALClose(ds);
}

const input_files::entry* input_files::find(const std::string& path) const {
  if (path.empty() || m_entries.empty()) return nullptr;
  const std::string canonical = canonical_of(path);
  for (const auto& e : m_entries)
    if (e.canonical == canonical) return &e;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return nullptr;
  for (const auto& e : m_entries)
    if (e.exists && e.device == st.st_dev && e.inode == st.st_ino) return &e;
  return nullptr;
}

std::string input_files::clash(const std::string& path) const {
  const entry* e = find(path);
  return e != nullptr ? e->given : "";
}

std::string input_files::source_of(const std::string& path) const {
  const entry* e = find(path);
  return e != nullptr ? e->source : "";
}

// ------------------------------------------------------------------------------ checks

void check_not_special_file(const std::string& path, const std::string& what) {
  if (path.empty() || is_virtual(path)) return;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || S_ISREG(st.st_mode) || S_ISDIR(st.st_mode)) return;
  const char* kind = S_ISFIFO(st.st_mode)   ? "a FIFO (named pipe)"
                     : S_ISCHR(st.st_mode)  ? "a character device"
                     : S_ISBLK(st.st_mode)  ? "a block device"
                     : S_ISSOCK(st.st_mode) ? "a socket"
                                            : "not a regular file";
  throw error(status::input_open, what + " '" + path + "' is " + kind + ", not a file: give a regular file or a directory");
}

void check_input_exists(const std::string& path, const std::string& what) {
  VSIStatBufL stat{};
  if (VSIStatL(path.c_str(), &stat) != 0 && path.find(':') == std::string::npos) throw error(status::input_open, what + " does not exist");
}

void check_not_input(const std::string& target, const input_files& inputs) {
  const std::string input = inputs.clash(target);
  if (input.empty()) return;
  const std::string source = inputs.source_of(target);
  std::string what;
  if (canonical_of(input) != canonical_of(target)) what = " (the same file as '" + input + "', by a link)";
  if (canonical_of(source) != canonical_of(input)) what += " (a file of the input '" + source + "', or one GDAL would read with it)";
  throw error(status::output, "output '" + target + "' is one of the inputs" + what + "; urbandict never writes over its inputs");
}

void check_file_target(const std::string& target, bool overwrite, const input_files& inputs) {
  const fs::path path(target);
  std::error_code ec;
  const fs::path parent = parent_of(path);
  if (!fs::is_directory(parent, ec)) throw error(status::output, "output '" + target + "': the directory '" + parent.string() + "' does not exist");
  check_not_input(target, inputs);
  if (fs::is_directory(path, ec)) throw error(status::output, "output '" + target + "' is a directory");
  if (fs::exists(path, ec) && !overwrite)
    throw error(status::output, "output '" + target + "' exists; give overwrite (--overwrite) to replace it");
  if (::access(parent.c_str(), W_OK) != 0)
    throw error(status::output, "output '" + target + "': " +
                                    (errno == EROFS ? "the directory '" + parent.string() + "' is on a read-only file system"
                                                    : "no permission to write in '" + parent.string() + "'"));
}

std::string os_error(int errno_value) {
  const std::string text = std::strerror(errno_value);
  switch (errno_value) {
    case ENOSPC: return "disk full (" + text + ")";
    case EDQUOT: return "disk quota exceeded (" + text + ")";
    case EFBIG: return "file too large for this file system or limit (" + text + ")";
    default: return text;
  }
}

void sync_file(const std::string& path, const std::string& target) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw error(status::output, "cannot write output '" + target + "': cannot reopen '" + path + "': " + os_error(errno));
  const bool synced = ::fsync(fd) == 0;
  const int why = errno;
  ::close(fd);
  if (!synced) throw error(status::output, "cannot write output '" + target + "': " + os_error(why));
}

// ------------------------------------------------------------------------------ publishing

namespace {

[[noreturn]] void exists_now(const std::string& target) {
  throw error(status::output, "output '" + target + "' exists; give overwrite (--overwrite) to replace it (it appeared while this run "
                                                    "was working: another run published it first)");
}

// The directory entry is on disk too, not only the file's bytes.
void sync_directory(const std::string& target) {
  const int fd = ::open(parent_of(fs::path(target)).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

void publish_file(const std::string& temporary, const std::string& target, bool overwrite) {
  auto cannot = [&](int why) {
    throw error(status::output, "cannot move the finished output to '" + target + "': " + os_error(why));
  };
  if (overwrite) {
    if (::rename(temporary.c_str(), target.c_str()) != 0) cannot(errno);
    sync_directory(target);
    return;
  }
  if (::renameat2(AT_FDCWD, temporary.c_str(), AT_FDCWD, target.c_str(), RENAME_NOREPLACE) == 0) {
    sync_directory(target);
    return;
  }
  if (errno == EEXIST) exists_now(target);
  if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP) cannot(errno);
  // A file system without RENAME_NOREPLACE: link() refuses an existing name atomically too.
  if (::link(temporary.c_str(), target.c_str()) != 0) {
    if (errno == EEXIST) exists_now(target);
    cannot(errno);
  }
  ::unlink(temporary.c_str());
  sync_directory(target);
}

publication::~publication() {
  if (m_published) return;
  std::error_code ec;
  for (const auto& i : m_items) fs::remove_all(i.temporary, ec);
}

void publication::add(const std::string& temporary, const std::string& target) { m_items.push_back({temporary, target}); }

std::string publication::temporary_of(const std::string& target) const {
  for (const auto& i : m_items)
    if (i.target == target) return i.temporary;
  return "";
}

void publication::add_bytes(const std::string& target, std::string_view bytes) {
  remove_abandoned_partials(target);
  const std::string temporary = partial_path(target);
  ::unlink(temporary.c_str());
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw error(status::output, "cannot create output '" + target + "' (temporary file '" + temporary + "'): " + os_error(errno));
  int why = 0;
  std::size_t written = 0;
  while (written < bytes.size() && why == 0) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) why = n < 0 ? errno : ENOSPC;  // write() returning 0 for a regular file: no room
    else written += static_cast<std::size_t>(n);
  }
  if (why == 0 && ::fsync(fd) != 0) why = errno;
  if (::close(fd) != 0 && why == 0) why = errno;
  if (why != 0) {
    ::unlink(temporary.c_str());
    throw error(status::output, "cannot write output '" + target + "': " + os_error(why) + " (" + std::to_string(written) + " of " +
                                    std::to_string(bytes.size()) + " bytes written)");
  }
  add(temporary, target);
}

void publication::publish() {
  std::error_code ec;
  for (std::size_t a = 0; a < m_items.size(); ++a)
    for (std::size_t b = 0; b < a; ++b)
      if (canonical_of(m_items[a].target) == canonical_of(m_items[b].target))
        throw error(status::output, "output '" + m_items[a].target + "' is given for two outputs of this run");
  for (const auto& i : m_items) {
    check_not_input(i.target, m_inputs);
    if (fs::is_directory(i.target, ec)) throw error(status::output, "output '" + i.target + "' is a directory");
    if (!m_overwrite && fs::exists(fs::symlink_status(i.target, ec))) exists_now(i.target);
  }
  std::size_t done = 0;
  try {
    for (; done < m_items.size(); ++done) publish_file(m_items[done].temporary, m_items[done].target, m_overwrite);
  } catch (...) {
    // Take back what this run published: without overwrite each was a new file of its own.
    if (!m_overwrite)
      for (std::size_t j = 0; j < done; ++j) ::unlink(m_items[j].target.c_str());
    throw;
  }
  m_published = true;
}

void write_file(const std::string& target, std::string_view bytes, bool overwrite, const input_files& inputs) {
  publication out(inputs, overwrite);
  out.add_bytes(target, bytes);
  out.publish();
}

std::string partial_path(const std::string& target, const std::string& suffix) {
  const fs::path path(target);
  return (parent_of(path) / ("." + path.filename().string() + ".partial-" + std::to_string(::getpid()) + suffix)).string();
}

void remove_abandoned_partials(const std::string& target) {
  const fs::path path(target);
  const fs::path parent = parent_of(path);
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

}  // namespace urbandict::io
