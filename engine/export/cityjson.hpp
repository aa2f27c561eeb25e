#pragma once
// CityJSON 2.0 of the reconstructed city: one geometry template per word (its buildings
// extruded from 0 to the word's height, an LoD1 MultiSolid, in metres around the word's
// parcel centroid) and one city object per structure holding one GeometryInstance (a
// GenericCityObject: CityJSON 2.0 allows instances on a few types only, and not on Building):
// its reference point the template origin's place in the export CRS, its transformation
// matrix the rotation, uniform scale and (when mirrored) reflection of the placement.
#include <string>

#include <nlohmann/json.hpp>

#include "export/city_model.hpp"

namespace urbandict::exporting {

nlohmann::json city_json(const city_model& model, const std::string& title);

}  // namespace urbandict::exporting
