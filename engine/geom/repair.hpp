#pragma once
// Turning a feature's geometry into a valid polygonal one, or a reason why it cannot be used.
#include <string>

#include "geom/geos.hpp"

namespace urbandict::geom {

struct repair_result {
  geometry_ptr geometry;   // a valid, non-empty MultiPolygon; null when rejected
  bool repaired = false;   // the input was invalid and GEOS made it valid
  std::string reason;      // a code of schemas/v1/layers.json (rejected.reason) when rejected
  std::string detail;      // the reason in words
};

// Parses WKB (2D, linear) and returns a valid MultiPolygon: polygonal parts of collections are
// kept, invalid rings are repaired with GEOSMakeValid (structure method, collapsed parts
// dropped), and empty, non-polygonal, non-finite or zero-area input is rejected with a reason.
repair_result repair_polygonal(const geos_context& ctx, const unsigned char* wkb, std::size_t size);

}  // namespace urbandict::geom
