#pragma once
// Aligned dissimilarity of two structures: the minimum over rotations (and, when asked, the
// mirror image) of a weighted combination of the RMS (or maximum) radial difference of the
// parcel and building channels, in metres or relative to the structures' mean radius, plus
// the height difference. All K rotations at once come from one circular cross-correlation by
// FFT (KISS FFT) of the signatures' low frequencies; the best is then refined to a continuous
// angle through the full spectra of the N dense rays, since a 64-step search leaves up to 2.8
// degrees of error that costs real parcels their match.
#include <complex>
#include <cstddef>
#include <optional>
#include <span>
#include <vector>

#include "similarity/signature.hpp"

namespace urbandict::similarity {

struct image_signature;

// max: the largest weighted radial deviation at the rotation that is best for the RMS norm
// (not the minimum over rotations of the largest deviation).
enum class error_norm { rms, max };
enum class error_units { metres, relative };

struct compare_options {
  double parcel_weight = 1.0;
  double building_weight = 1.0;
  double height_weight = 0.0;   // metres of dissimilarity per metre of height difference
  double image_weight = 0.0;    // metres of dissimilarity per unit of image term (1 - correlation)
  bool mirror = false;
  error_norm norm = error_norm::rms;
  error_units units = error_units::metres;
};

// A signature with its spectra, computed once per structure and reused for every comparison.
struct prepared {
  const signature* sig = nullptr;
  const image_signature* image = nullptr;  // the polar image patch (K angles), when there is a raster
  // N/2 + 1 bins (real FFT of the N rays). KISS FFT is single precision here, so the spectra
  // are floats exactly: kept as floats (half the memory), and every use reads them into double.
  // They live in `owned`, or in a spectrum_pool when one was given to prepare().
  std::span<const std::complex<float>> parcel_spectrum;
  std::span<const std::complex<float>> building_spectrum;
  double parcel_energy = 0;    // sum of squares
  double building_energy = 0;
  std::vector<float> owned;    // the floats the spans above point into, when not into a pool

  prepared() = default;
  prepared(prepared&&) noexcept = default;  // a moved vector keeps its buffer: the spans stay good
  prepared& operator=(prepared&&) noexcept = default;
  prepared(const prepared& other);          // the copy's spans point into its own copy
  prepared& operator=(const prepared& other);

  // A structure without buildings keeps no building spectrum (it would be all zeros: half its
  // memory); this reads its bins as the zeros they are.
  std::complex<float> building_bin(std::size_t f) const { return building_spectrum.empty() ? std::complex<float>{} : building_spectrum[f]; }
};

// One block of memory for the parcel channels (the half spectrum, 2 (N/2 + 1) floats) of
// many structures, asked of the kernel in 2 MiB pages where it allows them (madvise: the block
// is used to its end, so large pages cost nothing). Held one vector each, the spectra took a
// quarter more than their size (the allocator's size classes round 2 056 and 1 028 bytes up to
// 2 560 and 1 280): at 100 000 plots the build's peak fell from 960 to 894 MB with the pool,
// and its time did not change beyond the machine's noise.
class spectrum_pool {
public:
  spectrum_pool(std::size_t structures, int samples);
  ~spectrum_pool();
  spectrum_pool(const spectrum_pool&) = delete;
  spectrum_pool& operator=(const spectrum_pool&) = delete;
  std::span<float> slot(std::size_t i) const { return {m_data + i * m_stride, m_stride}; }  // 2 (N/2 + 1) floats

private:
  std::size_t m_stride = 0;
  std::size_t m_bytes = 0;
  float* m_data = nullptr;
};

// The spectra of one structure. With `parcel_storage` (a pool's slot, 2 (N/2 + 1) floats), its
// parcel channel is written there; everything else in the prepared structure's own memory.
prepared prepare(const signature& sig, std::span<float> parcel_storage = {});

struct comparison {
  double distance = 0;          // the combined dissimilarity (metres, or relative)
  double rotation_deg = 0;      // rotate A counter-clockwise by this to align it with B
  bool mirrored = false;        // A is mirrored (y -> -y) before rotating
  double parcel_term = 0;       // per-channel radial error at the chosen alignment
  double building_term = 0;
  double height_term = 0;
  std::optional<double> image_term;  // 1 - normalised correlation at the chosen rotation, when both have a patch
};

comparison compare(const prepared& a, const prepared& b, const compare_options& options);

// A rotation- (and mirror-) invariant lower bound of compare(a, b).distance for the RMS norm:
// by Parseval the distance between magnitude spectra never exceeds the aligned distance (the
// image term, never negative, is left out of the bound).
double spectral_lower_bound(const prepared& a, const prepared& b, const compare_options& options);

}  // namespace urbandict::similarity
