#include "io/checked_vsi.hpp"

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <map>
#include <mutex>

#include <cpl_string.h>
#include <cpl_vsi.h>

#include "core/error.hpp"
#include "io/file_output.hpp"

namespace urbandict::io {
namespace {

constexpr const char* prefix = "/vsiud_checked/";

struct failure {
  std::string file;
  int errno_value = 0;
};

// Directory watched -> the first failure under it (errno 0: none yet).
std::mutex watched_lock;
std::map<std::string, failure>& watched() {
  static std::map<std::string, failure> directories;
  return directories;
}

void record(const std::string& file, int errno_value) {
  if (errno_value == 0) errno_value = EIO;
  std::lock_guard<std::mutex> lock(watched_lock);
  for (auto& [directory, first] : watched())
    if (file.compare(0, directory.size(), directory) == 0 && first.errno_value == 0) first = {file, errno_value};
}

struct handle {
  std::FILE* file;
  std::string path;
};

void* open_file(void*, const char* filename, const char* access) {
  std::FILE* f = std::fopen(filename, access);
  if (f == nullptr) return nullptr;
  return new handle{f, filename};
}

vsi_l_offset tell_file(void* h) { return static_cast<vsi_l_offset>(::ftello(static_cast<handle*>(h)->file)); }

int seek_file(void* h, vsi_l_offset offset, int whence) { return ::fseeko(static_cast<handle*>(h)->file, static_cast<off_t>(offset), whence); }

size_t read_file(void* h, void* buffer, size_t size, size_t count) { return std::fread(buffer, size, count, static_cast<handle*>(h)->file); }

int eof_file(void* h) { return std::feof(static_cast<handle*>(h)->file); }

size_t write_file(void* h, const void* buffer, size_t size, size_t count) {
  auto* f = static_cast<handle*>(h);
  errno = 0;
  const size_t written = std::fwrite(buffer, size, count, f->file);
  if (written < count) record(f->path, errno);
  return written;
}

int flush_file(void* h) {
  auto* f = static_cast<handle*>(h);
  errno = 0;
  const int r = std::fflush(f->file);
  if (r != 0) record(f->path, errno);
  return r;
}

int truncate_file(void* h, vsi_l_offset size) {
  auto* f = static_cast<handle*>(h);
  errno = 0;
  if (std::fflush(f->file) != 0 || ::ftruncate(::fileno(f->file), static_cast<off_t>(size)) != 0) {
    record(f->path, errno);
    return -1;
  }
  return 0;
}

int close_file(void* h) {
  auto* f = static_cast<handle*>(h);
  errno = 0;
  const int r = std::fclose(f->file);
  if (r != 0) record(f->path, errno);
  delete f;
  return r;
}

int stat_file(void*, const char* filename, VSIStatBufL* buffer, int) { return ::stat64(filename, buffer); }
int unlink_file(void*, const char* filename) { return ::unlink(filename); }
int rename_file(void*, const char* from, const char* to) { return std::rename(from, to); }
int mkdir_file(void*, const char* dirname, long mode) { return ::mkdir(dirname, static_cast<mode_t>(mode)); }
int rmdir_file(void*, const char* dirname) { return ::rmdir(dirname); }

char** read_directory(void*, const char* dirname, int max_files) {
  DIR* d = ::opendir(dirname);
  if (d == nullptr) return nullptr;
  CPLStringList names;
  while (const dirent* e = ::readdir(d)) {
    names.AddString(e->d_name);
    if (max_files > 0 && names.Count() >= max_files) break;
  }
  ::closedir(d);
  return names.StealList();
}

void install_once() {
  static std::once_flag installed;
  std::call_once(installed, [] {
    VSIFilesystemPluginCallbacksStruct* cb = VSIAllocFilesystemPluginCallbacksStruct();
    cb->open = open_file;
    cb->tell = tell_file;
    cb->seek = seek_file;
    cb->read = read_file;
    cb->eof = eof_file;
    cb->write = write_file;
    cb->flush = flush_file;
    cb->truncate = truncate_file;
    cb->close = close_file;
    cb->stat = stat_file;
    cb->unlink = unlink_file;
    cb->rename = rename_file;
    cb->mkdir = mkdir_file;
    cb->rmdir = rmdir_file;
    cb->read_dir = read_directory;
    VSIInstallPluginHandler(prefix, cb);
    VSIFreeFilesystemPluginCallbacksStruct(cb);
  });
}

}  // namespace

std::string checked_path(const std::string& path) {
  install_once();
  return prefix + path;
}

checked_writes::checked_writes(std::string directory) : m_directory(std::move(directory)) {
  install_once();
  if (m_directory.empty() || m_directory.back() != '/') m_directory += '/';
  std::lock_guard<std::mutex> lock(watched_lock);
  watched()[m_directory] = {};
}

checked_writes::~checked_writes() {
  std::lock_guard<std::mutex> lock(watched_lock);
  watched().erase(m_directory);
}

void checked_writes::check(const std::string& target) const {
  failure first;
  {
    std::lock_guard<std::mutex> lock(watched_lock);
    first = watched()[m_directory];
  }
  if (first.errno_value != 0)
    throw error(status::output, "cannot write output '" + target + "': writing '" + first.file + "' failed: " + os_error(first.errno_value));
}

}  // namespace urbandict::io
