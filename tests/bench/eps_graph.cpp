// Prints the eps-graph of a real layer as the dictionary measures it: every pair of structures
// whose sampled error (similarity/sampled_error.hpp) at their aligned rotation is within eps,
// both directions. scripts/bench_quality.py solves the exact minimum set cover on it, to say
// how far the dictionary's words are from the fewest possible at the same guaranteed error.
//   urbandict_eps_graph SOURCE LAYER parcels|buildings EPS
// Output: a line "n N", then "i j" per pair (0-based, in structure order), then "fid i FID".
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "similarity/align.hpp"
#include "similarity/sampled_error.hpp"
#include "similarity/signature.hpp"
#include "support/engine_support.hpp"

int main(int argc, char** argv) {
  using namespace urbandict;
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s SOURCE LAYER parcels|buildings EPS\n", argv[0]);
    return 2;
  }
  const std::string role = argv[3];
  const double eps = std::atof(argv[4]);
  test::built_structures built;
  if (role == "parcels") test::build_structures(built, {argv[1], argv[2]}, {});
  else test::build_structures(built, {}, {argv[1], argv[2]});
  const auto& structures = built.result.structures;
  std::vector<similarity::signature> sigs;
  for (const auto& s : structures) sigs.push_back(similarity::boundary_signature(s, 64));
  std::vector<similarity::prepared> all;
  for (const auto& sig : sigs) all.push_back(similarity::prepare(sig));
  const similarity::compare_options o;
  std::printf("n %zu\n", all.size());
  for (std::size_t i = 0; i < all.size(); ++i)
    for (std::size_t j = i + 1; j < all.size(); ++j) {
      if (similarity::spectral_lower_bound(all[i], all[j], o) * (1 - 1e-6) > eps) continue;
      // As the dictionary does: each side as the word of the other.
      const auto ij = similarity::compare(all[i], all[j], o);
      const auto ji = similarity::compare(all[j], all[i], o);
      if (ij.distance <= eps && similarity::sampled_error(all[i], all[j], ij, o) <= eps) std::printf("%zu %zu\n", i, j);
      if (ji.distance <= eps && similarity::sampled_error(all[j], all[i], ji, o) <= eps) std::printf("%zu %zu\n", j, i);
    }
  for (std::size_t i = 0; i < structures.size(); ++i) std::printf("fid %zu %lld\n", i, static_cast<long long>(structures[i].source_fid));
  return 0;
}
