#pragma once
// glTF 2.0 binary (.glb) of the reconstructed city: one mesh per word (its buildings extruded
// from 0 to the word's height, flat-shaded, triangulated by GEOS), drawn once per structure
// with EXT_mesh_gpu_instancing (per-instance TRANSLATION, ROTATION, SCALE accessors).
//
// Axes: glTF is Y-up, so x = easting, y = height, z = -northing, in metres of the export CRS
// relative to an origin stated in the asset's extras (float32 keeps millimetres near it).
// A mirrored placement is a reflection: glTF fixes a primitive's winding by the sign of its
// node's global transform, so the mirrored instances of a word hang under a node scaled
// (1, 1, -1), their own transforms rotations and positive scales only.
#include <cstdint>
#include <string>
#include <vector>

#include "export/city_model.hpp"
#include "geom/geos.hpp"

namespace urbandict::exporting {

// The whole .glb file.
std::vector<std::uint8_t> glb(const geom::geos_context& geos, const city_model& model, const std::string& title);

}  // namespace urbandict::exporting
