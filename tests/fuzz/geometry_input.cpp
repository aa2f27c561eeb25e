// Fuzz target: the geometry path. The bytes are WKB, as OGR hands it to the engine: a parcel and
// optionally a building on it. They go through repair, the assembly of structures (real metric
// frame of the Tenerife sample, EPSG:32628), the boundary signature, its spectra, and the
// comparison with a real Tenerife structure.
#include <cmath>
#include <optional>

#include "core/progress.hpp"
#include "fuzz_targets.hpp"
#include "geom/repair.hpp"
#include "geom/structures.hpp"
#include "similarity/align.hpp"
#include "similarity/signature.hpp"
#include "support/engine_support.hpp"

namespace urbandict::fuzz {
namespace {

constexpr int angles = 32;
constexpr int oversample = 4;

// The real sample, read once: its frame serves the fuzzed features, its first structure with
// buildings is what every fuzzed structure is compared with.
struct tenerife_reference {
  test::built_structures sample;
  std::optional<similarity::signature> signature;
  similarity::prepared prepared;

  tenerife_reference() {
    const std::string path = std::string(URBANDICT_SAMPLE_DATA) + "/tenerife.gpkg";
    test::build_structures(sample, {path, "parcels"}, {path, "buildings", "floors"});
    for (const auto& s : sample.result.structures)
      if (!s.building_fids.empty()) {
        signature = similarity::boundary_signature(s, angles, oversample);
        break;
      }
    require(signature.has_value(), "the Tenerife sample has no structure with buildings");
    prepared = similarity::prepare(*signature);
  }
};

const tenerife_reference& reference() {
  static const tenerife_reference instance;
  return instance;
}

void check_repair(const geom::geos_context& geos, const std::vector<unsigned char>& wkb) {
  const geom::repair_result r = geom::repair_polygonal(geos, wkb.data(), wkb.size());
  if (!r.geometry) {
    require(!r.reason.empty() && !r.detail.empty(), "a rejection without a reason");
    return;
  }
  const auto h = geos.handle();
  require(GEOSGeomTypeId_r(h, r.geometry.get()) == GEOS_MULTIPOLYGON, "repair did not give a MultiPolygon");
  require(GEOSisEmpty_r(h, r.geometry.get()) == 0, "repair gave an empty geometry");
  require(GEOSisValid_r(h, r.geometry.get()) == 1, "repair gave an invalid geometry");
}

void check_signature(const similarity::signature& sig) {
  require(sig.parcel_radius.size() == static_cast<std::size_t>(angles * oversample), "wrong number of rays");
  for (std::size_t j = 0; j < sig.parcel_radius.size(); ++j) {
    require(std::isfinite(sig.parcel_radius[j]) && sig.parcel_radius[j] >= 0, "a parcel radius is negative or not finite");
    require(std::isfinite(sig.building_radius[j]) && sig.building_radius[j] >= 0, "a building radius is negative or not finite");
  }
  require(std::isfinite(sig.mean_radius), "the mean radius is not finite");
}

}  // namespace

void geometry_input(const std::uint8_t* data, std::size_t size) {
  const tenerife_reference& ref = reference();
  std::size_t parcel_size = size;
  std::size_t offset = 0;
  if (size >= 2) {
    parcel_size = std::min<std::size_t>(size - 2, data[0] | (static_cast<std::size_t>(data[1]) << 8));
    offset = 2;
  }
  io::vector_layer parcels, buildings;
  parcels.role = "parcels";
  buildings.role = "buildings";
  parcels.features.push_back({1, std::vector<unsigned char>(data + offset, data + offset + parcel_size), std::nullopt, {}});
  if (offset + parcel_size < size)
    buildings.features.push_back({1, std::vector<unsigned char>(data + offset + parcel_size, data + size), 4.0, {}});

  geom::geos_context geos;
  check_repair(geos, parcels.features[0].wkb);
  if (!buildings.features.empty()) check_repair(geos, buildings.features[0].wkb);

  const geom::assembly built = geom::assemble(geos, *ref.sample.frame, &parcels, buildings.features.empty() ? nullptr : &buildings,
                                              geom::assembly_options{}, progress());
  require(built.structures.size() + built.rejected.size() >= 1, "the parcel was neither a structure nor rejected");
  for (const auto& s : built.structures) {
    require(std::isfinite(s.area_m2) && s.area_m2 > 0, "a structure without a positive finite area");
    const similarity::signature sig = similarity::boundary_signature(s, angles, oversample);
    check_signature(sig);
    const similarity::prepared prepared = similarity::prepare(sig);
    for (const bool mirror : {false, true}) {
      similarity::compare_options options;
      options.mirror = mirror;
      const similarity::comparison c = similarity::compare(prepared, ref.prepared, options);
      require(std::isfinite(c.distance) && c.distance >= 0, "a distance that is negative or not finite");
      require(std::isfinite(c.rotation_deg), "a rotation that is not finite");
      // The bound's spectra are single precision: allow their rounding.
      const double bound = similarity::spectral_lower_bound(prepared, ref.prepared, options);
      require(bound <= c.distance * (1 + 1e-3) + 1e-3, "the spectral lower bound " + std::to_string(bound) +
                                                           " exceeds the distance " + std::to_string(c.distance));
    }
  }
}

}  // namespace urbandict::fuzz
