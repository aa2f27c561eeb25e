#include "geom/geos.hpp"


namespace urbandict::geom {

geos_context::geos_context() : m_handle(GEOS_init_r()) {
  GEOSContext_setErrorMessageHandler_r(m_handle, &geos_context::on_error, this);
}

geos_context::~geos_context() { GEOS_finish_r(m_handle); }

void geos_context::on_error(const char* message, void* self) {
  static_cast<geos_context*>(self)->m_last_error = message != nullptr ? message : "unknown GEOS error";
}

geometry_ptr from_wkb(const geos_context& ctx, const unsigned char* wkb, std::size_t size) {
  GEOSWKBReader* reader = GEOSWKBReader_create_r(ctx.handle());
  GEOSGeometry* g = GEOSWKBReader_read_r(ctx.handle(), reader, wkb, size);
  GEOSWKBReader_destroy_r(ctx.handle(), reader);
  return own(ctx, g);
}

std::vector<unsigned char> to_wkb(const geos_context& ctx, const GEOSGeometry* g) {
  GEOSWKBWriter* writer = GEOSWKBWriter_create_r(ctx.handle());
  GEOSWKBWriter_setOutputDimension_r(ctx.handle(), writer, 2);
  std::size_t size = 0;
  unsigned char* bytes = GEOSWKBWriter_write_r(ctx.handle(), writer, g, &size);
  GEOSWKBWriter_destroy_r(ctx.handle(), writer);
  std::vector<unsigned char> out;
  if (bytes != nullptr) {
    out.assign(bytes, bytes + size);
    GEOSFree_r(ctx.handle(), bytes);
  }
  return out;
}

}  // namespace urbandict::geom
