#pragma once
// What the whole-build tests of the dictionary share: a city of turned (and, for a diverse
// city, stretched and sheared) copies of the Bubenec plots, and the check that confirms every
// instance's error on its shapes as an independent checker casts its rays.
#include <cstddef>
#include <string>

namespace urbandict::test {

// Copies of the whole Bubenec plot block in UTM 33N, `copies` of them, each turned by a random
// angle into its own cell; with `distort` D > 0 each is first stretched by factors in
// [1 - D, 1 + D] along x and y and sheared by up to D / 2. Writes dir/tiled.gpkg (layer plots).
std::string tiled_bubenec(const std::string& dir, int copies, double distort = 0.0);

// Every instance of `output` (built from `city`'s plots at `eps`) checked on 512 rays against
// its original parcel, matched by parcel_fid: the RMS within the instance's error (+1 cm), the
// error within eps. Returns the instances checked; `worst_excess` the largest RMS above the error.
std::size_t expect_errors_confirmed_on_rays(const std::string& city, const std::string& output, double eps, double& worst_excess);

}  // namespace urbandict::test
