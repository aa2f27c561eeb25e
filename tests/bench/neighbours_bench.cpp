// k nearest structures on layers made of real shapes: the 186 Tenerife parcels copied as a
// block, each copy rotated by a random angle and moved to its own cell of a grid far apart
// (UTM 28N), 10 000 and 100 000 structures; the layers are written once and kept in /tmp.
// Reports the time of an exact kNN (k = 32) and the exact compare() calls per query, and the
// brute-force rate of compare() on one core for reference. Run:
//   build/tests/urbandict_neighbours_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <gdal.h>
#include <sys/resource.h>
#include <ogrsf_frmts.h>

#include "similarity/align.hpp"
#include "similarity/neighbours.hpp"
#include "similarity/signature.hpp"
#include "support/engine_support.hpp"
#include "support/test_support.hpp"
#include "support/tiled_city.hpp"

namespace {

using namespace urbandict;

// The first `count` parcels of a sample layer tiled (whole copies of the block, each turned by a
// random angle, the last one cut), written once as the layer "parcels" of a GeoPackage.
std::string tiled_layer(std::size_t count, const std::string& sample, const char* layer_name) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("urbandict-bench-" + sample + "-" + std::to_string(count) + ".gpkg")).string();
  if (std::filesystem::exists(path)) return path;
  test::tiling t;
  t.sample = sample + ".gpkg";
  t.layer = layer_name;
  t.output_layer = "parcels";
  t.max_features = count;
  t.seed = 20240611u;
  // The block's size, for the number of copies.
  GDALAllRegister();
  GDALDataset* src = GDALDataset::Open(test::sample_data(t.sample).c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  if (src == nullptr) throw std::runtime_error("cannot open the " + sample + " sample");
  const auto block = static_cast<std::size_t>(src->GetLayerByName(layer_name)->GetFeatureCount());
  GDALClose(src);
  t.copies = (count + block - 1) / block;
  test::write_tiled_city(path, t);
  return path;
}

struct signed_layer {
  std::vector<similarity::signature> sigs;
  std::vector<similarity::prepared> prepared;
};

// The tiled samples: the Tenerife parcels (186 shapes) and the Bubenec plots (406), the source
// of scripts/bench_e2e.sh's cities.
enum source : std::int64_t { tenerife = 0, bubenec = 1 };

// Structures, signatures (K 64 x 8) and spectra, made once per size and source; the structures
// themselves are dropped once signed.
const signed_layer& layer_of(std::size_t count, std::int64_t from = tenerife) {
  static std::map<std::pair<std::size_t, std::int64_t>, std::unique_ptr<signed_layer>> cache;
  auto& slot = cache[{count, from}];
  if (!slot) {
    slot = std::make_unique<signed_layer>();
    test::built_structures built;
    const std::string path = from == bubenec ? tiled_layer(count, "bubenec", "plots") : tiled_layer(count, "tenerife", "parcels");
    test::build_structures(built, {path, "parcels"}, {});
    slot->sigs.reserve(built.result.structures.size());
    for (const auto& s : built.result.structures) slot->sigs.push_back(similarity::boundary_signature(s, 64));
    slot->prepared.reserve(slot->sigs.size());
    for (const auto& sig : slot->sigs) slot->prepared.push_back(similarity::prepare(sig));
  }
  return *slot;
}

double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// Args: structures, threads (0: the default, one per core once compare() is thread-safe),
// source (0 Tenerife, 1 Bubenec).
void BM_ExactKnn(benchmark::State& state) {
  const signed_layer& layer = layer_of(static_cast<std::size_t>(state.range(0)), state.range(2));
  similarity::knn_options options;
  options.k = 32;
  options.threads = static_cast<int>(state.range(1));
  similarity::knn_statistics stats;
  // CPU seconds of the whole process (all threads) over the search: the machine is shared, so
  // wall-clock time moves with the load, while this moves much less.
  const double cpu_before = process_cpu_seconds();
  for (auto _ : state) benchmark::DoNotOptimize(similarity::nearest_neighbours(layer.prepared, options, progress(), &stats));
  const double cpu = process_cpu_seconds() - cpu_before;
  const auto n = static_cast<double>(layer.prepared.size());
  state.counters["cpu_s_all_threads"] = cpu / static_cast<double>(state.iterations());
  state.counters["structures"] = n;
  state.counters["compares_per_query"] = static_cast<double>(stats.compares) / n;
  state.counters["pruned_percent"] = 100.0 * (1.0 - static_cast<double>(stats.compares) / (n * (n - 1)));
  state.counters["queries_per_s"] = benchmark::Counter(n * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ExactKnn)
    ->Args({10000, 1, tenerife})
    ->Args({10000, 0, tenerife})
    ->Args({100000, 0, tenerife})
    ->Args({100000, 0, bubenec})
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

// The approximate size window (64 on each side), for comparison.
void BM_SizeWindowKnn(benchmark::State& state) {
  const signed_layer& layer = layer_of(static_cast<std::size_t>(state.range(0)));
  similarity::knn_options options;
  options.k = 32;
  options.how = similarity::knn_options::method::size_window;
  similarity::knn_statistics stats;
  for (auto _ : state) benchmark::DoNotOptimize(similarity::nearest_neighbours(layer.prepared, options, progress(), &stats));
  const auto n = static_cast<double>(layer.prepared.size());
  state.counters["compares_per_query"] = static_cast<double>(stats.compares) / n;
}
BENCHMARK(BM_SizeWindowKnn)->Arg(10000)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

// Brute force for reference: compare() of every pair of the real Tenerife parcels, one core.
void BM_CompareBruteForce(benchmark::State& state) {
  const signed_layer& layer = layer_of(186);
  similarity::compare_options options;
  options.mirror = state.range(0) != 0;
  const auto& all = layer.prepared;
  std::int64_t compares = 0;
  for (auto _ : state) {
    for (std::size_t i = 0; i < all.size(); ++i)
      for (std::size_t j = 0; j < all.size(); ++j)
        if (i != j) benchmark::DoNotOptimize(similarity::compare(all[i], all[j], options));
    compares += static_cast<std::int64_t>(all.size() * (all.size() - 1));
  }
  state.SetItemsProcessed(compares);
  state.SetLabel(options.mirror ? "mirror" : "no mirror");
}
BENCHMARK(BM_CompareBruteForce)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The spectral lower bound as align.cpp computes it (magnitudes recomputed on every call).
void BM_SpectralLowerBound(benchmark::State& state) {
  const signed_layer& layer = layer_of(186);
  similarity::compare_options options;
  const auto& all = layer.prepared;
  std::int64_t bounds = 0;
  for (auto _ : state) {
    for (std::size_t i = 0; i < all.size(); ++i)
      for (std::size_t j = 0; j < all.size(); ++j)
        if (i != j) benchmark::DoNotOptimize(similarity::spectral_lower_bound(all[i], all[j], options));
    bounds += static_cast<std::int64_t>(all.size() * (all.size() - 1));
  }
  state.SetItemsProcessed(bounds);
}
BENCHMARK(BM_SpectralLowerBound)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
