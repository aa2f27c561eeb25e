#pragma once
// The error an instance is guaranteed by: compare() measures the RMS radial difference over
// all N = K x oversample rays, and a check that casts only K rays (every oversample-th one,
// as an analyst's script would) can see more on a jagged shape. So the dictionary holds each
// structure to the largest of the RMS over the N rays and over each of the `oversample`
// interleaved K-ray grids, at the alignment compare() found. The differences come from the
// spectra alone (trigonometric interpolation, one inverse FFT per channel), so a prepared
// structure needs no rays.
#include <span>
#include <vector>

#include "similarity/align.hpp"

namespace urbandict::similarity {

// compare(a, b).distance with its geometric (RMS) part replaced by the largest RMS over the
// N rays and each K-ray grid; for the max norm, c.distance as it is. `c` must be compare(a, b).
// b's rays minus a's placed on them (rotated by alpha radians counter-clockwise, mirrored
// first when asked), at b's N angles, per channel, in metres.
void residual_rays(const prepared& a, const prepared& b, double alpha, bool mirrored, std::vector<float>& parcel, std::vector<float>& building);

double sampled_error(const prepared& a, const prepared& b, const comparison& c, const compare_options& o);

// The same error from residuals given (b's rays minus a's placed on them, N per channel;
// `building` empty when neither has buildings), e.g. measured on the shapes themselves
// (reconstruct::shape_error); `c` as for sampled_error (its distance compare()'s). For the max norm, each channel's largest deviation, combined as
// compare() combines its terms. Throws std::invalid_argument if the residuals are not N long.
double error_of_residuals(const prepared& a, const prepared& b, const comparison& c, const compare_options& o, std::span<const float> parcel,
                          std::span<const float> building);

}  // namespace urbandict::similarity
