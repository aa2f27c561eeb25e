#pragma once
// Keeps GDAL's messages off the host's stderr for the length of a run and collects them, so
// an error can quote what GDAL said and warnings reach the report. CPL error handlers are
// per thread, so two runs in two threads keep their messages apart.
#include <string>
#include <vector>

namespace urbandict::io {

class gdal_error_capture {
public:
  gdal_error_capture();
  ~gdal_error_capture();
  gdal_error_capture(const gdal_error_capture&) = delete;
  gdal_error_capture& operator=(const gdal_error_capture&) = delete;

  // The last error (CE_Failure or worse) GDAL raised since construction or clear(), or "".
  const std::string& last_error() const noexcept { return m_last_error; }
  // The first: the cause, where later ones follow from it (a failed insert, then the rollback
  // of a transaction SQLite already rolled back: "cannot rollback - no transaction is active").
  const std::string& first_error() const noexcept { return m_first_error; }
  const std::vector<std::string>& warnings() const noexcept { return m_warnings; }
  void clear() {
    m_last_error.clear();
    m_first_error.clear();
  }

private:
  static void handler(int error_class, int number, const char* message);
  std::string m_last_error;
  std::string m_first_error;
  std::vector<std::string> m_warnings;
};

// " (GDAL: <first error>)" when GDAL said something, with "; then: <last error>" when a later
// one differs; else "".
std::string gdal_says(const gdal_error_capture& errors);

}  // namespace urbandict::io
