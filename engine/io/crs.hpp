#pragma once
// How a CRS is described to users: its name, authority code, kind and linear unit.
#include <optional>
#include <string>

class OGRSpatialReference;

namespace urbandict::io {

struct crs_description {
  std::string name;
  std::string authority;         // "EPSG:3857", or "" when it has no identifier
  std::string kind;              // projected | geographic | other
  std::string linear_unit;       // "metre", "US survey foot"...; "" for geographic
  std::optional<double> unit_to_metre;
  bool assumed = false;          // the source declared none and assume_crs was used
  std::string wkt;               // WKT2, what PROJ is given
};

crs_description describe(const OGRSpatialReference& srs);

// Throws urbandict::error(status::bad_request) naming `what` if PROJ does not know `definition`
// (e.g. EPSG:25833, a WKT or a PROJ string).
void check_crs_definition(const std::string& definition, const std::string& what);

}  // namespace urbandict::io
