#pragma once
// True metres for any CRS. Every coordinate goes through PROJ to longitude/latitude on the
// CRS's own ellipsoid; areas and perimeters are then geodesic (GeographicLib PolygonArea), and
// shapes are laid out in a local azimuthal-equidistant frame centred on each structure
// (GeographicLib), where a metre is a ground metre in every direction. This one path serves
// projected CRSs in any linear unit (US feet included), Web Mercator (whose "metres" are
// 1/cos(latitude) ground metres) and geographic CRSs alike.
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <GeographicLib/AzimuthalEquidistant.hpp>
#include <GeographicLib/Geodesic.hpp>
#include <proj.h>

#include "geom/geos.hpp"

namespace urbandict::geom {

// A PROJ context owned by one run (PROJ objects are not shared between threads).
class proj_context {
public:
  proj_context();
  ~proj_context();
  proj_context(const proj_context&) = delete;
  proj_context& operator=(const proj_context&) = delete;
  PJ_CONTEXT* get() const noexcept { return m_ctx; }

private:
  PJ_CONTEXT* m_ctx;
};

struct pj_deleter {
  void operator()(PJ* p) const noexcept { if (p != nullptr) proj_destroy(p); }
};
using pj_ptr = std::unique_ptr<PJ, pj_deleter>;

struct point {
  double x = 0;
  double y = 0;
};

// One ring in degrees (longitude, latitude), closed.
struct lonlat_ring {
  bool shell = true;
  std::vector<double> lon;
  std::vector<double> lat;
};

struct ground_measure {
  double area_m2 = 0;
  double perimeter_m = 0;
};

// A polygon in metres of a local frame: rings closed, shells counter-clockwise not required.
struct local_polygon {
  std::vector<point> shell;
  std::vector<std::vector<point>> holes;
};
using local_shape = std::vector<local_polygon>;

class metric_frame {
public:
  // crs_wkt is the layer's CRS. Throws urbandict::error(status::input_invalid) naming `what`
  // when the CRS has no geodetic datum (an engineering CRS) and so no place on the Earth.
  metric_frame(const proj_context& ctx, const std::string& crs_wkt, const std::string& what);
  // The same frame for another thread: `same`'s PROJ objects cloned into that thread's context.
  metric_frame(const proj_context& ctx, const metric_frame& same);

  bool geographic() const noexcept { return m_geographic; }
  const GeographicLib::Geodesic& geodesic() const noexcept { return m_geodesic; }

  // Longitude/latitude (degrees) of a point in the layer's CRS; NaN on failure.
  point to_lonlat(double x, double y) const;
  // The rings of a polygonal geometry (layer CRS) in longitude/latitude; false if PROJ failed.
  bool rings_lonlat(const geos_context& geos, const GEOSGeometry* g, std::vector<lonlat_ring>& out) const;
  // Metres per unit of a projected CRS's axes (0.3048006 for US survey feet); 1 if geographic.
  double unit_to_metre() const noexcept { return m_unit_to_metre; }
  // Transforms points in place from this frame's longitude/latitude into another CRS (for
  // sampling a raster in its own CRS). False, with nothing changed, if PROJ cannot relate them.
  bool lonlat_to(const std::string& target_wkt, std::vector<double>& x, std::vector<double>& y) const;
  // The inverse of to_lonlat, in place: longitude/latitude (degrees) into the layer's CRS, for
  // writing shapes made in metres back into the layer's own coordinates. False if any failed.
  bool from_lonlat(std::vector<double>& x, std::vector<double>& y) const;

private:
  PJ_CONTEXT* m_ctx;
  pj_ptr m_crs;
  pj_ptr m_to_lonlat;
  bool m_has_inverse = false;
  double m_unit_to_metre = 1.0;
  bool m_geographic = false;
  GeographicLib::Geodesic m_geodesic;
};

// The mean of longitudes (degrees) taken as directions, so that a place across the
// antimeridian (179.99 and -179.99) is centred on it, at 180, not at 0 as the arithmetic mean
// would put it, half the world away.
class longitude_mean {
public:
  void add(double lon_deg) noexcept {
    m_east += std::cos(lon_deg * M_PI / 180.0);
    m_north += std::sin(lon_deg * M_PI / 180.0);
  }
  double degrees() const noexcept { return std::atan2(m_north, m_east) * 180.0 / M_PI; }

private:
  double m_east = 0, m_north = 0;
};

// Geodesic area (holes subtracted) and perimeter (all rings) on the frame's ellipsoid.
ground_measure measure(const metric_frame& frame, const std::vector<lonlat_ring>& rings);

// The rings in metres of an azimuthal-equidistant frame centred at (lon0, lat0).
local_shape to_local(const metric_frame& frame, const std::vector<lonlat_ring>& rings, double lon0, double lat0);

// The direction of the layer CRS's x axis at (lon0, lat0), in radians counter-clockwise from
// the x axis (east) of the azimuthal-equidistant frame centred there: the grid convergence of a
// transverse Mercator zone away from its central meridian, 0 for lon/lat and Web Mercator. A
// ray cast at angle t in the layer's coordinates is the ray at t + this in the local frame.
// NaN if PROJ cannot take the point there and back.
double layer_axis_turn(const metric_frame& frame, double lon0, double lat0);

// The inverse of to_local: a shape in metres of the frame centred at (lon0, lat0), as rings in
// longitude/latitude (shells first, each followed by its holes).
std::vector<lonlat_ring> from_local(const metric_frame& frame, const local_shape& shape, double lon0, double lat0);

}  // namespace urbandict::geom
