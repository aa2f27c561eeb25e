#include "io/crs.hpp"

#include <ogr_spatialref.h>

namespace urbandict::io {

crs_description describe(const OGRSpatialReference& srs) {
  crs_description d;
  d.name = srs.GetName() != nullptr ? srs.GetName() : "unnamed";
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

}  // namespace urbandict::io
