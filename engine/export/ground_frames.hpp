#pragma once
// The coordinates an image of the dictionary moves between, for the word atlas and the rebuilt
// orthophoto (atlas.hpp): the layer's CRS, longitude/latitude on its ellipsoid, a local
// azimuthal-equidistant frame in metres around any point (x east, y north), and the raster's
// CRS and pixels. One PROJ transform each way, made once.
#include <memory>
#include <string>
#include <vector>

#include <GeographicLib/AzimuthalEquidistant.hpp>

#include "geom/metric_frame.hpp"

class OGRGeometry;

namespace urbandict::exporting {

class ground_frames {
public:
  // `layer_wkt`: the result's CRS; `raster_wkt`, `geotransform`: the raster's. Throws
  // urbandict::error(status::input_invalid) when PROJ cannot relate them.
  ground_frames(const std::string& layer_wkt, const std::string& raster_wkt, const double geotransform[6], const std::string& what);
  ~ground_frames();
  ground_frames(const ground_frames&) = delete;
  ground_frames& operator=(const ground_frames&) = delete;

  // Longitude/latitude of a point of the layer's CRS (NaN on failure).
  geom::point lonlat_of_layer(geom::point p) const { return m_frame.to_lonlat(p.x, p.y); }
  // Metres of the frame centred at `origin` (lon/lat) of the point `lonlat`, and back.
  geom::point local(geom::point origin, geom::point lonlat) const;
  geom::point lonlat_of_local(geom::point origin, geom::point xy) const;
  // Raster pixel coordinates (column, row; pixel edges at integers) of lon/lat points, and back;
  // in place. False if PROJ failed on one.
  bool lonlat_to_pixels(std::vector<geom::point>& points) const;
  bool pixels_to_lonlat(std::vector<geom::point>& points) const;

  // The layer geometry's rings in the frame centred at `origin`, each polygon's exterior first.
  std::vector<std::vector<std::vector<geom::point>>> local_polygons(const OGRGeometry& g, geom::point origin) const;
  // Its rings in raster pixel coordinates.
  std::vector<std::vector<std::vector<geom::point>>> pixel_polygons(const OGRGeometry& g) const;
  // The layer geometry's centroid in lon/lat: the origin of its local frame.
  geom::point origin_of(const OGRGeometry& g) const;

private:
  geom::proj_context m_ctx;
  geom::metric_frame m_frame;
  GeographicLib::AzimuthalEquidistant m_aeqd;
  geom::pj_ptr m_to_raster;  // lon/lat of the layer's datum -> raster CRS
  double m_geotransform[6];
  double m_inverse[6];
};

// An affine map fitted exactly at three corners of a rectangle (0,0), (w,0), (0,h) of a
// smooth map, with its distance from the map at the fourth corner (w,h): over a building the
// frames' curvature is far below a pixel, so one affine map per patch or footprint stands for
// thousands of PROJ calls.
struct affine_map {
  double x0 = 0, y0 = 0, xu = 0, yu = 0, xv = 0, yv = 0;
  geom::point apply(double u, double v) const { return {x0 + xu * u + xv * v, y0 + yu * u + yv * v}; }
};
// `corners`: the map at (0,0), (w,0), (0,h), (w,h). `residual`: at (w,h), in the target's units.
affine_map affine_through(const geom::point corners[4], double w, double h, double& residual);

// A geometry of the result (WKB in the layers' CRS), or urbandict::error(status::input_invalid)
// naming `where` when it is missing, unreadable or empty.
std::unique_ptr<OGRGeometry> parsed_geometry(const std::vector<unsigned char>& wkb, const std::string& where);

// Even-odd point in polygons: inside when a ray crosses the rings an odd number of times.
bool inside(const std::vector<std::vector<std::vector<geom::point>>>& polygons, geom::point p);

}  // namespace urbandict::exporting
