// Aligned comparisons per second at K = 64 on the real Bubenec plots: compare() one pair at a
// time (FFT search + refinement), the plain one-pair loop of the search alone, and the batched
// SIMD search (one structure against blocks of candidates), on one and on two threads. Run:
//   build/tests/urbandict_bench --benchmark_filter=Compare
#include <benchmark/benchmark.h>

#include <thread>

#include <gdal.h>

#include "similarity/batch.hpp"
#include "support/engine_support.hpp"
#include "support/test_support.hpp"

namespace {

using namespace urbandict;

struct bubenec_signatures {
  test::built_structures built;
  std::vector<similarity::signature> sigs;
  std::vector<similarity::prepared> all;
  similarity::spectrum_batch batch;
};

const bubenec_signatures& signatures() {
  static const bubenec_signatures* s = [] {
    GDALAllRegister();
    auto* out = new bubenec_signatures();
    test::build_structures(out->built, {test::sample_data("bubenec.gpkg"), "plots"}, {test::sample_data("bubenec.gpkg"), "buildings"});
    for (const auto& st : out->built.result.structures) out->sigs.push_back(similarity::boundary_signature(st, 64));
    for (const auto& sig : out->sigs) out->all.push_back(similarity::prepare(sig));
    out->batch = similarity::make_batch(out->all, {});
    return out;
  }();
  return *s;
}

void BM_CompareRefined(benchmark::State& state) {
  const auto& s = signatures();
  similarity::compare_options o;
  std::size_t q = 0;
  for (auto _ : state) {
    for (std::size_t c = 0; c < s.all.size(); ++c) benchmark::DoNotOptimize(similarity::compare(s.all[q], s.all[c], o));
    q = (q + 1) % s.all.size();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.all.size()));
}
BENCHMARK(BM_CompareRefined)->Unit(benchmark::kMicrosecond);

void BM_CompareBatchedSearch(benchmark::State& state) {
  const auto& s = signatures();
  similarity::compare_options o;
  const auto threads = static_cast<std::size_t>(state.range(0));
  std::vector<std::vector<similarity::coarse_result>> out(threads, std::vector<similarity::coarse_result>(s.all.size()));
  std::size_t q = 0;
  for (auto _ : state) {
    // Each thread takes its own queries against every candidate.
    std::vector<std::thread> pool;
    for (std::size_t t = 0; t < threads; ++t)
      pool.emplace_back([&, t] {
        for (std::size_t r = 0; r < 8; ++r)
          similarity::coarse_compare(s.all[(q + t * 8 + r) % s.all.size()], s.batch, 0, s.all.size(), o, out[t].data());
      });
    for (auto& th : pool) th.join();
    q = (q + threads * 8) % s.all.size();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(threads * 8 * s.all.size()));
}
BENCHMARK(BM_CompareBatchedSearch)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_SignaturePerStructure(benchmark::State& state) {
  const auto& s = signatures();
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(similarity::prepare(similarity::boundary_signature(s.built.result.structures[i], 64)));
    i = (i + 1) % s.built.result.structures.size();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SignaturePerStructure)->Unit(benchmark::kMicrosecond);

}  // namespace
