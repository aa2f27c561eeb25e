#pragma once
// RAII over GEOS's reentrant C API (geos_c.h, *_r functions): one context per run, so two runs
// in two threads never share GEOS state.
#include <memory>
#include <string>
#include <vector>

#include <geos_c.h>

namespace urbandict::geom {

class geos_context {
public:
  geos_context();
  ~geos_context();
  geos_context(const geos_context&) = delete;
  geos_context& operator=(const geos_context&) = delete;

  GEOSContextHandle_t handle() const noexcept { return m_handle; }
  // The last error GEOS reported on this context (empty if none).
  const std::string& last_error() const noexcept { return m_last_error; }
  void clear_error() noexcept { m_last_error.clear(); }

private:
  static void on_error(const char* message, void* self);
  GEOSContextHandle_t m_handle;
  std::string m_last_error;
};

struct geometry_deleter {
  GEOSContextHandle_t handle;
  void operator()(GEOSGeometry* g) const noexcept { if (g != nullptr) GEOSGeom_destroy_r(handle, g); }
};
using geometry_ptr = std::unique_ptr<GEOSGeometry, geometry_deleter>;

inline geometry_ptr own(const geos_context& ctx, GEOSGeometry* g) { return geometry_ptr(g, geometry_deleter{ctx.handle()}); }

// Reads ISO/OGC WKB; returns null on a parse failure (ctx.last_error() says why).
geometry_ptr from_wkb(const geos_context& ctx, const unsigned char* wkb, std::size_t size);
// 2D ISO WKB of g.
std::vector<unsigned char> to_wkb(const geos_context& ctx, const GEOSGeometry* g);
// 2D ISO WKB of the convex hull of `parts`, which it takes and frees; empty when GEOS cannot
// make one.
std::vector<unsigned char> convex_hull_wkb(const geos_context& ctx, std::vector<GEOSGeometry*> parts);

// Calls fn(const GEOSCoordSequence*) for every ring (shells and holes) of a polygonal g.
template <class Fn>
void for_each_ring(const geos_context& ctx, const GEOSGeometry* g, Fn&& fn) {
  const int parts = GEOSGetNumGeometries_r(ctx.handle(), g);
  for (int p = 0; p < parts; ++p) {
    const GEOSGeometry* polygon = GEOSGetGeometryN_r(ctx.handle(), g, p);
    if (GEOSGeomTypeId_r(ctx.handle(), polygon) != GEOS_POLYGON) continue;
    fn(GEOSGeom_getCoordSeq_r(ctx.handle(), GEOSGetExteriorRing_r(ctx.handle(), polygon)), true);
    const int holes = GEOSGetNumInteriorRings_r(ctx.handle(), polygon);
    for (int h = 0; h < holes; ++h)
      fn(GEOSGeom_getCoordSeq_r(ctx.handle(), GEOSGetInteriorRingN_r(ctx.handle(), polygon, h)), false);
  }
}

}  // namespace urbandict::geom
