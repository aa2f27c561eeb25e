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
//
// Without instancing (gltf_instancing::none, for viewers that lack the extension), each
// structure is its own node and mesh, its word's mesh with the placement applied to the
// vertices, and the file declares no extension.
#include <cstdint>
#include <string>
#include <vector>

#include "export/city_model.hpp"
#include "export/roof_texture.hpp"
#include "geom/geos.hpp"

namespace urbandict::exporting {

// How the instances of a word are drawn: one mesh with EXT_mesh_gpu_instancing (gpu), or
// one mesh per instance, baked (none).
enum class gltf_instancing { gpu, none };

// The whole .glb file. With a texture, each word it maps has two primitives: its roofs, with
// TEXCOORD_0 into the one image (embedded PNG) and the material "roof", and its floors and
// walls with the plain material; without, the file is as it was before textures.
std::vector<std::uint8_t> glb(const geom::geos_context& geos, const city_model& model, const std::string& title,
                              gltf_instancing instancing, const roof_texture* texture = nullptr);

}  // namespace urbandict::exporting
