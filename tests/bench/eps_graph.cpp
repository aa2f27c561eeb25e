// Prints the eps-graph of a real layer at the error the dictionary holds its instances to:
// every pair of structures, both directions, whose error on the shapes at their alignment
// (reconstruct::held_alignment: compare()'s angle, the vertices', or turned) is within eps.
// Every pair whose compare() distance is within 1.25 eps is measured so, wider than the
// dictionary's own search measures (eps + 0.1 eps), so the graph is not held to its reach.
// scripts/bench_quality.py solves the exact minimum set cover on it, to say how far the
// dictionary's words are from the fewest possible at the same guaranteed error.
//   urbandict_eps_graph SOURCE LAYER parcels|buildings EPS
// Output: a line "n N", then "i j" per pair (0-based, in structure order), then "fid i FID".
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/progress.hpp"
#include "geom/structures.hpp"
#include "reconstruct/placement.hpp"
#include "similarity/align.hpp"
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
  const double reach = 1.25 * eps;
  const std::vector<double> layer_turn = geom::layer_axis_turns(*built.frame, structures, progress());
  auto within = [&](std::size_t word, std::size_t member) {
    const auto found = similarity::compare(all[word], all[member], o);
    if (!(found.distance <= reach)) return false;
    const auto held = reconstruct::held_alignment(structures[word], all[word], structures[member], all[member], found, o, layer_turn[member], eps);
    return held.distance <= eps;
  };
  std::printf("n %zu\n", all.size());
  for (std::size_t i = 0; i < all.size(); ++i)
    for (std::size_t j = i + 1; j < all.size(); ++j) {
      if (similarity::spectral_lower_bound(all[i], all[j], o) * (1 - 1e-6) > reach) continue;
      // As the dictionary does: each side as the word of the other.
      if (within(i, j)) std::printf("%zu %zu\n", i, j);
      if (within(j, i)) std::printf("%zu %zu\n", j, i);
    }
  for (std::size_t i = 0; i < structures.size(); ++i) std::printf("fid %zu %lld\n", i, static_cast<long long>(structures[i].source_fid));
  return 0;
}
