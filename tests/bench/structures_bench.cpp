// Kernels of the structure stage on the real Bubenec plots: repair, measure in ground metres
// (PROJ + GeographicLib), and the whole assembly with buildings. Run:
//   build/tests/urbandict_bench --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <gdal.h>

#include "geom/repair.hpp"
#include "support/engine_support.hpp"
#include "support/test_support.hpp"

namespace {

using namespace urbandict;

const io::vector_layer& bubenec_plots() {
  static const io::vector_layer layer = [] {
    GDALAllRegister();
    return io::read_vector_layer("parcels", {test::sample_data("bubenec.gpkg"), "plots"}, {}, progress());
  }();
  return layer;
}

void BM_RepairPolygonal(benchmark::State& state) {
  const auto& plots = bubenec_plots();
  geom::geos_context geos;
  for (auto _ : state)
    for (const auto& f : plots.features) benchmark::DoNotOptimize(geom::repair_polygonal(geos, f.wkb.data(), f.wkb.size()));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(plots.features.size()));
}
BENCHMARK(BM_RepairPolygonal)->Unit(benchmark::kMillisecond);

void BM_GroundMeasure(benchmark::State& state) {
  const auto& plots = bubenec_plots();
  geom::geos_context geos;
  geom::proj_context proj;
  const geom::metric_frame frame(proj, plots.crs.wkt, "plots");
  std::vector<geom::geometry_ptr> geometries;
  for (const auto& f : plots.features) {
    auto r = geom::repair_polygonal(geos, f.wkb.data(), f.wkb.size());
    if (r.geometry) geometries.push_back(std::move(r.geometry));
  }
  std::vector<geom::lonlat_ring> rings;
  for (auto _ : state)
    for (const auto& g : geometries) {
      frame.rings_lonlat(geos, g.get(), rings);
      benchmark::DoNotOptimize(geom::measure(frame, rings));
      benchmark::DoNotOptimize(geom::to_local(frame, rings, rings[0].lon[0], rings[0].lat[0]));
    }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(geometries.size()));
}
BENCHMARK(BM_GroundMeasure)->Unit(benchmark::kMillisecond);

void BM_AssembleWithBuildings(benchmark::State& state) {
  GDALAllRegister();
  const auto& plots = bubenec_plots();
  const auto buildings = io::read_vector_layer("buildings", {test::sample_data("bubenec.gpkg"), "buildings"}, {}, progress());
  geom::geos_context geos;
  geom::proj_context proj;
  const geom::metric_frame frame(proj, plots.crs.wkt, "plots");
  for (auto _ : state) benchmark::DoNotOptimize(geom::assemble(geos, frame, &plots, &buildings, {}, progress()));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(plots.features.size()));
}
BENCHMARK(BM_AssembleWithBuildings)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
