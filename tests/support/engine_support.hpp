#pragma once
// Building structures from real files through the engine's stages, as the pipeline does.
#include <optional>
#include <string>

#include "geom/structures.hpp"
#include "io/vector_source.hpp"

namespace urbandict::test {

struct built_structures {
  geom::proj_context proj;
  geom::geos_context geos;
  std::optional<io::vector_layer> parcels;
  std::optional<io::vector_layer> buildings;
  std::optional<geom::metric_frame> frame;
  geom::assembly result;
};

struct layer_ref {
  std::string path;
  std::string layer;
  std::string numeric_field = {};
};

// Either may have an empty path. The buildings are transformed into the parcels' CRS.
void build_structures(built_structures& out, const layer_ref& parcels, const layer_ref& buildings,
                      geom::assembly_options options = {});

}  // namespace urbandict::test
