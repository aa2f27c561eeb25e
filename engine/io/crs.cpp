#include "io/crs.hpp"

#include <ogr_spatialref.h>

#include "core/error.hpp"
#include "core/utf8.hpp"
#include "io/gdal_errors.hpp"

namespace urbandict::io {

crs_description describe(const OGRSpatialReference& srs) {
  crs_description d;
  // A description only (a .prj may name its CRS in Latin-1): made UTF-8, as the report holds nothing else.
  d.name = as_utf8(srs.GetName() != nullptr ? srs.GetName() : "unnamed");
  const char* authority = srs.GetAuthorityName(nullptr);
  const char* code = srs.GetAuthorityCode(nullptr);
  if (authority != nullptr && code != nullptr) d.authority = std::string(authority) + ":" + code;
  if (srs.IsProjected()) {
    d.kind = "projected";
    const char* unit = nullptr;
    d.unit_to_metre = srs.GetLinearUnits(&unit);
    d.linear_unit = unit != nullptr ? unit : "";
  } else if (srs.IsGeographic()) {
    d.kind = "geographic";
  } else {
    d.kind = "other";
  }
  const char* options[] = {"FORMAT=WKT2_2019", nullptr};
  char* wkt = nullptr;
  if (srs.exportToWkt(&wkt, options) == OGRERR_NONE && wkt != nullptr) d.wkt = wkt;
  CPLFree(wkt);
  return d;
}

void check_crs_definition(const std::string& definition, const std::string& what) {
  gdal_error_capture gdal_errors;
  OGRSpatialReference srs;
  if (srs.SetFromUserInput(definition.c_str()) != OGRERR_NONE)
    throw error(status::bad_request, what + ": '" + definition + "' is not a CRS PROJ knows" + gdal_says(gdal_errors));
}

}  // namespace urbandict::io
