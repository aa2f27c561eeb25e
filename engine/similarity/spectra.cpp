#include "similarity/align.hpp"

// The prepared side of align.hpp: each structure's spectra (prepare), the
// pool that holds the parcel channels, and the KISS FFT plans (fft_plan.hpp). compare() and
// the lower bound, which read them, are in align.cpp.
#include <algorithm>
#include <cmath>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>

#include <sys/mman.h>

#include <kissfft/kiss_fftr.h>

#include "similarity/fft_plan.hpp"

namespace urbandict::similarity {
namespace {

using cpx = std::complex<double>;

// Sum of squares of the samples, by Parseval from the half spectrum, so that distances and
// the lower bound rest on the same (single-precision) spectra and the bound holds exactly.
double parseval_energy(std::span<const std::complex<float>> spectrum, int n) {
  double e = 0;
  for (std::size_t f = 0; f < spectrum.size(); ++f) {
    const bool edge = f == 0 || (n % 2 == 0 && static_cast<int>(f) == n / 2);
    e += (edge ? 1.0 : 2.0) * std::norm(cpx(spectrum[f]));
  }
  return e / n;
}

}  // namespace

kiss_fftr_cfg fft_plan(int n, bool inverse) {
  // Safe per thread: a plan is a pure function of (n, inverse) and its scratch is rewritten by every transform.
  thread_local std::vector<std::pair<std::pair<int, bool>, std::unique_ptr<void, void (*)(void*)>>> plans;
  for (const auto& [key, cfg] : plans)
    if (key.first == n && key.second == inverse) return static_cast<kiss_fftr_cfg>(cfg.get());
  kiss_fftr_cfg cfg = kiss_fftr_alloc(n, inverse ? 1 : 0, nullptr, nullptr);
  if (cfg == nullptr) throw std::invalid_argument("KISS FFT cannot transform " + std::to_string(n) + " points (K must be even)");
  plans.emplace_back(std::make_pair(n, inverse), std::unique_ptr<void, void (*)(void*)>(cfg, &kiss_fftr_free));
  return cfg;
}

namespace {

// A span of `count` values of type T at `offset` floats into `base`.
template <class T>
std::span<const T> floats_as(const float* base, std::size_t offset, std::size_t count) {
  return {reinterpret_cast<const T*>(base + offset), count};
}

// A span moved from one buffer to the same place in another, when it points into the first.
template <class T>
std::span<const T> rebound(std::span<const T> s, const std::vector<float>& from, const std::vector<float>& to) {
  const auto* p = reinterpret_cast<const float*>(s.data());
  if (s.empty() || from.empty() || p < from.data() || p >= from.data() + from.size()) return s;
  return floats_as<T>(to.data(), static_cast<std::size_t>(p - from.data()), s.size());
}

// The half spectrum of the rays into out[0 .. 2 half): interleaved real and imaginary floats,
// the layout of std::complex<float>. Their magnitudes are not kept: the bounds take them from
// the bins (batch.hpp's magnitude kernels), for a third of the memory.
void half_spectrum(const std::vector<float>& rays, float* out) {
  const int n = static_cast<int>(rays.size());
  const std::size_t half = static_cast<std::size_t>(n / 2 + 1);
  // Safe per thread: resized and refilled by kiss_fftr on every call, no state across calls.
  thread_local std::vector<kiss_fft_cpx> bins;
  bins.resize(half);
  kiss_fftr(fft_plan(n, false), rays.data(), bins.data());
  for (std::size_t f = 0; f < half; ++f) {
    out[2 * f] = bins[f].r;
    out[2 * f + 1] = bins[f].i;
  }
}

}  // namespace

prepared::prepared(const prepared& other)
    : sig(other.sig), image(other.image), parcel_spectrum(other.parcel_spectrum), building_spectrum(other.building_spectrum),
      parcel_energy(other.parcel_energy), building_energy(other.building_energy), owned(other.owned) {
  parcel_spectrum = rebound(parcel_spectrum, other.owned, owned);
  building_spectrum = rebound(building_spectrum, other.owned, owned);
}

prepared& prepared::operator=(const prepared& other) {
  if (this != &other) *this = prepared(other);
  return *this;
}

spectrum_pool::spectrum_pool(std::size_t structures, int samples) : m_stride(2 * static_cast<std::size_t>(samples / 2 + 1)) {
  m_bytes = structures * m_stride * sizeof(float);
  if (m_bytes == 0) return;
  void* p = mmap(nullptr, m_bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) throw std::bad_alloc();
  // Advice only: without transparent huge pages the pool is ordinary memory.
  madvise(p, m_bytes, MADV_HUGEPAGE);
  m_data = static_cast<float*>(p);
}

spectrum_pool::~spectrum_pool() {
  if (m_data != nullptr) munmap(m_data, m_bytes);
}

prepared prepare(const signature& sig, std::span<float> parcel_storage) {
  prepared p;
  p.sig = &sig;
  const bool pooled = !parcel_storage.empty();
  const std::size_t half = sig.parcel_radius.size() / 2 + 1;
  if (pooled && parcel_storage.size() != 2 * half)
    throw std::invalid_argument("a spectrum pool's slot holds " + std::to_string(parcel_storage.size()) + " floats, not the " +
                                std::to_string(2 * half) + " of " + std::to_string(sig.parcel_radius.size()) + " rays");
  // The building channel first, in this thread's scratch: it is kept only if it is not all
  // zeros, and the structure's own memory is then allocated once, at its size.
  // Safe per thread: resized and refilled on every call before it is read, no state across calls.
  thread_local std::vector<float> building;
  const std::size_t building_half = sig.building_radius.size() / 2 + 1;
  double building_energy = 0;
  if (!sig.building_radius.empty()) {
    building.resize(2 * building_half);
    half_spectrum(sig.building_radius, building.data());
    building_energy = parseval_energy(floats_as<std::complex<float>>(building.data(), 0, building_half), static_cast<int>(sig.building_radius.size()));
  }
  const bool buildings = building_energy != 0;
  p.owned.resize((pooled ? 0 : 2 * half) + (buildings ? 2 * building_half : 0));
  // Single precision: the bound allows for the rounding (spectral_lower_bound).
  float* parcel = pooled ? parcel_storage.data() : p.owned.data();
  half_spectrum(sig.parcel_radius, parcel);
  p.parcel_spectrum = floats_as<std::complex<float>>(parcel, 0, half);
  p.parcel_energy = parseval_energy(p.parcel_spectrum, static_cast<int>(sig.parcel_radius.size()));
  if (buildings) {
    float* kept = p.owned.data() + (pooled ? 0 : 2 * half);
    std::copy(building.begin(), building.end(), kept);
    p.building_spectrum = floats_as<std::complex<float>>(kept, 0, building_half);
    p.building_energy = building_energy;
  }
  return p;
}

}  // namespace urbandict::similarity
