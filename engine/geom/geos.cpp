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

std::vector<unsigned char> convex_hull_wkb(const geos_context& ctx, std::vector<GEOSGeometry*> parts) {
  const auto collection = own(ctx, GEOSGeom_createCollection_r(ctx.handle(), GEOS_GEOMETRYCOLLECTION, parts.data(), static_cast<unsigned>(parts.size())));
  if (!collection) {
    for (GEOSGeometry* g : parts) GEOSGeom_destroy_r(ctx.handle(), g);
    return {};
  }
  const auto hull = own(ctx, GEOSConvexHull_r(ctx.handle(), collection.get()));
  return hull ? to_wkb(ctx, hull.get()) : std::vector<unsigned char>{};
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
