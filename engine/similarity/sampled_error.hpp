#pragma once
// The error an instance is guaranteed by: compare() measures the RMS radial difference over
// all N = K x oversample rays, and a check that casts only K rays (every oversample-th one,
// as an analyst's script would) can see more on a jagged shape. So the dictionary holds each
// structure to the largest of the RMS over the N rays and over each of the `oversample`
// interleaved K-ray grids, at the alignment compare() found. The word's rays at the rotated
// angles come from its spectrum (trigonometric interpolation, one inverse FFT per channel).
#include "similarity/align.hpp"

namespace urbandict::similarity {

// compare(a, b).distance with its geometric (RMS) part replaced by the largest RMS over the
// N rays and each K-ray grid; for the max norm, c.distance as it is. `c` must be compare(a, b).
double sampled_error(const prepared& a, const prepared& b, const comparison& c, const compare_options& o);

}  // namespace urbandict::similarity
