#include "io/gdal_errors.hpp"

#include <cpl_error.h>

#include "core/log.hpp"

namespace urbandict::io {

gdal_error_capture::gdal_error_capture() {
  CPLPushErrorHandlerEx([](CPLErr cls, CPLErrorNum no, const char* msg) { handler(static_cast<int>(cls), no, msg); }, this);
}

gdal_error_capture::~gdal_error_capture() { CPLPopErrorHandler(); }

void gdal_error_capture::handler(int error_class, int, const char* message) {
  auto* self = static_cast<gdal_error_capture*>(CPLGetErrorHandlerUserData());
  if (self == nullptr) return;
  const std::string text = message != nullptr ? message : "";
  if (error_class >= CE_Failure) {
    self->m_last_error = text;
    if (self->m_first_error.empty()) self->m_first_error = text;
  } else if (error_class == CE_Warning && self->m_warnings.size() < 100) {
    // The report lists them at the end; the host's log hears them now, failed runs included.
    log::emit(log::level::warning, "GDAL: " + text);
    self->m_warnings.push_back(text);
  } else if (error_class == CE_Debug) {
    log::emit(log::level::notice, "GDAL: " + text);
  }
}

std::string gdal_says(const gdal_error_capture& errors) {
  if (errors.last_error().empty()) return std::string();
  if (errors.first_error().empty() || errors.first_error() == errors.last_error()) return " (GDAL: " + errors.last_error() + ")";
  return " (GDAL: " + errors.first_error() + "; then: " + errors.last_error() + ")";
}

}  // namespace urbandict::io
