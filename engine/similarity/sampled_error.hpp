#pragma once
// The error an instance is held to: the RMS radial difference over all N = K x oversample rays
// (512 by default), as an independent check that casts N rays measures it. compare() measures
// it on the spectra at its refined rotation (the word's rays turned by trigonometric
// interpolation), and that is the search's estimate, sampled_error(); error_of_residuals()
// measures it from residuals taken on the shapes themselves (reconstruct::shape_error), which
// is the error written and held to eps.
// (Held to the largest of that and each interleaved K-ray grid's RMS instead, so that a check
// casting 64 rays would never see more, a diverse city needs about a quarter more words, each
// count the exact minimum of its graph; the measurement is in NEWS.md.)
#include <span>
#include <vector>

#include "similarity/align.hpp"

namespace urbandict::similarity {

// The search's estimate of the error of b under a at c's alignment: the RMS over the N rays of
// the spectra (or, for the max norm, the largest deviation), which is c.distance. `c` must be
// compare(a, b).
// b's rays minus a's placed on them (rotated by alpha radians counter-clockwise, mirrored
// first when asked), at b's N angles, per channel, in metres.
void residual_rays(const prepared& a, const prepared& b, double alpha, bool mirrored, std::vector<float>& parcel, std::vector<float>& building);

double sampled_error(const prepared& a, const prepared& b, const comparison& c, const compare_options& o);

// The error from residuals given (b's rays minus a's placed on them, N per channel;
// `building` empty when neither has buildings), e.g. measured on the shapes themselves
// (reconstruct::shape_error): the RMS over the N rays combined as compare() combines its
// terms, plus c's other terms (image, height) as they are; not floored at c.distance, since a
// rotation fitted to the shapes may do better than compare()'s. `c` as for sampled_error, at
// the alignment the residuals were taken. For the max norm, each channel's largest deviation.
// Throws std::invalid_argument if the residuals are not N long.
double error_of_residuals(const prepared& a, const prepared& b, const comparison& c, const compare_options& o, std::span<const float> parcel,
                          std::span<const float> building);

}  // namespace urbandict::similarity
