// Aligned comparisons per second at K = 64 on the real Bubenec plots: compare() one pair at a
// time (FFT search + refinement), the plain one-pair loop of the search alone, and the batched
// SIMD search (one structure against blocks of candidates), on one and on two threads. Run:
//   build/tests/urbandict_bench --benchmark_filter=Compare
#include <benchmark/benchmark.h>

#include <thread>

#include <gdal.h>
#include <kissfft/kiss_fftr.h>

#include "io/raster_source.hpp"
#include "similarity/batch.hpp"
#include "similarity/image_signature.hpp"
#include "similarity/sampled_error.hpp"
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

// The error the dictionary holds a member to (sampled_error: one inverse real FFT per channel
// of the residual spectrum, then the RMS over all rays and each K-ray grid), after compare().
void BM_SampledError(benchmark::State& state) {
  const auto& s = signatures();
  similarity::compare_options o;
  // The alignments of 16 structures against all, made once: only sampled_error is timed.
  constexpr std::size_t queries = 16;
  static const std::vector<similarity::comparison> aligned = [&] {
    std::vector<similarity::comparison> out;
    for (std::size_t q = 0; q < queries; ++q)
      for (std::size_t c = 0; c < s.all.size(); ++c) out.push_back(similarity::compare(s.all[q], s.all[c], o));
    return out;
  }();
  for (auto _ : state)
    for (std::size_t q = 0; q < queries; ++q)
      for (std::size_t c = 0; c < s.all.size(); ++c)
        benchmark::DoNotOptimize(similarity::sampled_error(s.all[q], s.all[c], aligned[q * s.all.size() + c], o));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(queries * s.all.size()));
}
BENCHMARK(BM_SampledError)->Unit(benchmark::kMicrosecond);

// The plain loop, for reference: one pair at a time, the two channels' product spectra summed,
// one inverse real K-point FFT (KISS FFT), the peak and its parabolic refinement.
void BM_ComparePlainSearch(benchmark::State& state) {
  const auto& s = signatures();
  const int k = 64;
  const std::size_t bins = k / 2 + 1;
  kiss_fftr_cfg inverse = kiss_fftr_alloc(k, 1, nullptr, nullptr);
  std::vector<kiss_fft_cpx> product(bins);
  std::vector<float> correlation(k);
  std::size_t q = 0;
  for (auto _ : state) {
    const auto& a = s.all[q];
    for (std::size_t c = 0; c < s.all.size(); ++c) {
      const auto& b = s.all[c];
      for (std::size_t f = 0; f < bins; ++f) {
        const std::complex<double> ap(a.parcel_spectrum[f]), ab(a.building_bin(f)), bp(b.parcel_spectrum[f]), bb(b.building_bin(f));
        const auto p = std::conj(ap) * bp + std::conj(ab) * bb;
        product[f] = {static_cast<float>(p.real()), static_cast<float>(p.imag())};
      }
      kiss_fftri(inverse, product.data(), correlation.data());
      const auto peak = static_cast<std::size_t>(std::max_element(correlation.begin(), correlation.end()) - correlation.begin());
      const float l = correlation[(peak + k - 1) % k], m = correlation[peak], r = correlation[(peak + 1) % k];
      benchmark::DoNotOptimize(static_cast<float>(peak) + 0.5f * (l - r) / (l - 2 * m + r));
    }
    q = (q + 1) % s.all.size();
  }
  kiss_fftr_free(inverse);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.all.size()));
}
BENCHMARK(BM_ComparePlainSearch)->Unit(benchmark::kMicrosecond);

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
        for (std::size_t r = 0; r < 32; ++r)
          similarity::coarse_compare(s.all[(q + t * 32 + r) % s.all.size()], s.batch, 0, s.all.size(), o, out[t].data());
      });
    for (auto& th : pool) th.join();
    q = (q + threads * 32) % s.all.size();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(threads * 32 * s.all.size()));
}
BENCHMARK(BM_CompareBatchedSearch)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

// compare() with the image term at R = 16 on the Atlanta footprints and image: the image term
// joins the search at each of the K rotations.
struct atlanta_signatures {
  test::built_structures built;
  std::unique_ptr<io::raster_source> raster;
  std::vector<similarity::signature> sigs;
  std::vector<similarity::image_signature> patches;
  std::vector<similarity::prepared> all;
};

const atlanta_signatures& atlanta() {
  static const atlanta_signatures* s = [] {
    GDALAllRegister();
    auto* out = new atlanta_signatures();
    test::build_structures(out->built, {}, {test::sample_data("atlanta.gpkg"), "buildings"});
    out->raster = std::make_unique<io::raster_source>(test::sample_data("atlanta.tif"));
    const similarity::image_sampler sampler(out->built.proj, *out->built.frame, out->built.buildings->crs.wkt, *out->raster, 0);
    for (const auto& st : out->built.result.structures) out->sigs.push_back(similarity::boundary_signature(st, 64));
    for (std::size_t i = 0; i < out->sigs.size(); ++i) out->patches.push_back(sampler.sample(out->built.result.structures[i], out->sigs[i], 64, 16));
    for (std::size_t i = 0; i < out->sigs.size(); ++i) {
      out->all.push_back(similarity::prepare(out->sigs[i]));
      out->all.back().image = &out->patches[i];
    }
    return out;
  }();
  return *s;
}

void BM_CompareWithImage(benchmark::State& state) {
  const auto& s = atlanta();
  similarity::compare_options o;
  o.image_weight = 1.0;
  std::size_t q = 0;
  for (auto _ : state) {
    for (std::size_t c = 0; c < s.all.size(); ++c) benchmark::DoNotOptimize(similarity::compare(s.all[q], s.all[c], o));
    q = (q + 1) % s.all.size();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.all.size()));
}
BENCHMARK(BM_CompareWithImage)->Unit(benchmark::kMicrosecond);

void BM_ImageSignaturePerStructure(benchmark::State& state) {
  const auto& s = atlanta();
  const similarity::image_sampler sampler(s.built.proj, *s.built.frame, s.built.buildings->crs.wkt, *s.raster, 0);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(sampler.sample(s.built.result.structures[i], s.sigs[i], 64, 16));
    i = (i + 1) % s.sigs.size();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ImageSignaturePerStructure)->Unit(benchmark::kMicrosecond);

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
