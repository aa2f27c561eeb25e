#include "geom/repair.hpp"

#include <cmath>
#include <vector>

namespace urbandict::geom {
namespace {

repair_result rejected(std::string reason, std::string detail) {
  repair_result r;
  r.reason = std::move(reason);
  r.detail = std::move(detail);
  return r;
}

bool all_coordinates_finite(const geos_context& ctx, const GEOSGeometry* g) {
  bool finite = true;
  for_each_ring(ctx, g, [&](const GEOSCoordSequence* seq, bool) {
    unsigned int n = 0;
    GEOSCoordSeq_getSize_r(ctx.handle(), seq, &n);
    for (unsigned int i = 0; i < n && finite; ++i) {
      double x = 0, y = 0;
      GEOSCoordSeq_getXY_r(ctx.handle(), seq, i, &x, &y);
      finite = std::isfinite(x) && std::isfinite(y);
    }
  });
  return finite;
}

// The polygonal parts of g (which may be a collection) as one MultiPolygon, or null if none.
geometry_ptr polygonal_part(const geos_context& ctx, const GEOSGeometry* g) {
  const auto h = ctx.handle();
  std::vector<GEOSGeometry*> polygons;
  const int parts = GEOSGetNumGeometries_r(h, g);
  for (int i = 0; i < parts; ++i) {
    const GEOSGeometry* part = GEOSGetGeometryN_r(h, g, i);
    const int type = GEOSGeomTypeId_r(h, part);
    if (type == GEOS_POLYGON && !GEOSisEmpty_r(h, part)) {
      polygons.push_back(GEOSGeom_clone_r(h, part));
    } else if (type == GEOS_MULTIPOLYGON || type == GEOS_GEOMETRYCOLLECTION) {
      geometry_ptr nested = polygonal_part(ctx, part);
      if (!nested) continue;
      const int n = GEOSGetNumGeometries_r(h, nested.get());
      for (int j = 0; j < n; ++j) polygons.push_back(GEOSGeom_clone_r(h, GEOSGetGeometryN_r(h, nested.get(), j)));
    }
  }
  if (polygons.empty()) return nullptr;
  return own(ctx, GEOSGeom_createCollection_r(h, GEOS_MULTIPOLYGON, polygons.data(), static_cast<unsigned>(polygons.size())));
}

const char* type_name(int type) {
  switch (type) {
    case GEOS_POINT: return "Point";
    case GEOS_LINESTRING: return "LineString";
    case GEOS_LINEARRING: return "LinearRing";
    case GEOS_MULTIPOINT: return "MultiPoint";
    case GEOS_MULTILINESTRING: return "MultiLineString";
    case GEOS_GEOMETRYCOLLECTION: return "GeometryCollection";
    default: return "Polygon";
  }
}

}  // namespace

repair_result repair_polygonal(const geos_context& ctx, const unsigned char* wkb, std::size_t size) {
  const auto h = ctx.handle();
  if (wkb == nullptr || size == 0) return rejected("null_geometry", "the feature has no geometry");
  geometry_ptr input = from_wkb(ctx, wkb, size);
  if (!input) return rejected("unrepairable", "the geometry cannot be read: " + ctx.last_error());
  if (GEOSisEmpty_r(h, input.get())) return rejected("empty_geometry", "the geometry is empty");

  const int type = GEOSGeomTypeId_r(h, input.get());
  geometry_ptr polygonal = polygonal_part(ctx, input.get());
  if (!polygonal) return rejected("not_polygonal", std::string("a ") + type_name(type) + " is not a polygon");
  if (!all_coordinates_finite(ctx, polygonal.get()))
    return rejected("non_finite_coordinate", "a coordinate is NaN or infinite");

  repair_result result;
  if (GEOSisValid_r(h, polygonal.get()) != 1) {
    char* why = GEOSisValidReason_r(h, polygonal.get());
    const std::string invalid_because = why != nullptr ? why : "invalid";
    if (why != nullptr) GEOSFree_r(h, why);
    GEOSMakeValidParams* params = GEOSMakeValidParams_create_r(h);
    GEOSMakeValidParams_setMethod_r(h, params, GEOS_MAKE_VALID_STRUCTURE);
    GEOSMakeValidParams_setKeepCollapsed_r(h, params, 0);
    geometry_ptr valid = own(ctx, GEOSMakeValidWithParams_r(h, polygonal.get(), params));
    GEOSMakeValidParams_destroy_r(h, params);
    if (!valid) return rejected("unrepairable", "GEOS could not repair it (" + invalid_because + "): " + ctx.last_error());
    polygonal = polygonal_part(ctx, valid.get());
    if (!polygonal) return rejected("zero_area", "nothing polygonal is left after repair (" + invalid_because + ")");
    // GEOS's repair is not always valid itself: far-flung coordinates (1e184 beside 3e6, found
    // by fuzzing) defeat its precision.
    if (GEOSisValid_r(h, polygonal.get()) != 1)
      return rejected("unrepairable", "GEOS could not repair it (" + invalid_because + "): its repair is still invalid");
    result.repaired = true;
    result.detail = "repaired: " + invalid_because;
  }
  double area = 0;
  GEOSArea_r(h, polygonal.get(), &area);
  if (!(area > 0)) return rejected("zero_area", "the polygon encloses no area");
  result.geometry = std::move(polygonal);
  return result;
}

}  // namespace urbandict::geom
