#include "support/engine_support.hpp"

namespace urbandict::test {

void build_structures(built_structures& out, const layer_ref& parcels, const layer_ref& buildings, geom::assembly_options options) {
  if (!parcels.path.empty())
    out.parcels = io::read_vector_layer("parcels", {parcels.path, parcels.layer}, io::read_options{}, progress());
  if (!buildings.path.empty()) {
    io::read_options read;
    read.numeric_field = buildings.numeric_field;
    read.target = out.parcels ? &out.parcels->crs : nullptr;
    out.buildings = io::read_vector_layer("buildings", {buildings.path, buildings.layer}, read, progress());
  }
  const auto& crs = out.parcels ? out.parcels->crs : out.buildings->crs;
  out.frame.emplace(out.proj, crs.wkt, "test layer");
  out.result = geom::assemble(out.geos, *out.frame, out.parcels ? &*out.parcels : nullptr, out.buildings ? &*out.buildings : nullptr,
                              options, progress());
}

}  // namespace urbandict::test
