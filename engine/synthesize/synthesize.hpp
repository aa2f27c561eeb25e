#pragma once
// Synthesis "in the style of" a dictionary: on each parcel of a new layer, the word that fits
// it best whose buildings, laid onto it, stay on it. The words are tried in order of aligned
// error (the error build holds an instance to: similarity::sampled_error of similarity::compare,
// ties by word id); the first within eps whose every building lies inside the parcel and at
// least setback_m from its boundary (and, when asked, whose parcel overlaps the new one by
// min_iou) is chosen. A parcel no word fits is reported with the reason, never forced.
// Everything is measured in the parcel's local metric frame, in ground metres.
#include <cstdint>
#include <optional>
#include <vector>

#include "core/progress.hpp"
#include "geom/geos.hpp"
#include "geom/structures.hpp"
#include "similarity/align.hpp"

namespace urbandict::synthesize {

struct word {
  std::int64_t word_id = 0;
  geom::structure structure;                  // as built (its signature is the dictionary's), id = its structure_id
  std::vector<geom::local_shape> footprints;  // the buildings it lays down, in its structure's frame
  std::vector<std::int64_t> building_fids;    // one per footprint
  std::optional<double> height_m;
};

struct options {
  similarity::compare_options compare;
  int angles = 64;
  int oversample = 8;
  double eps = 1.0;
  double setback_m = 0.0;
  double min_iou = 0.0;   // 0: no condition
  int threads = 0;        // 0: one per hardware thread; the result never depends on it
  // Per parcel, geom::layer_axis_turn at it: each error is then held to the shapes too
  // (reconstruct::held_alignment), as the build holds its instances. Empty: the spectra alone.
  std::vector<double> layer_turn;
};

enum class outcome { fitted, no_word_within_eps, no_room };

struct choice {
  outcome result = outcome::no_word_within_eps;
  // fitted: the word placed; otherwise the best tried (the least error), when there is a word.
  std::optional<std::size_t> word;
  similarity::comparison alignment;             // compare(word, parcel), distance = the aligned error
  std::optional<double> iou;                    // fitted: the placed word's parcel against the new one
  std::vector<geom::local_shape> buildings;     // fitted: the word's footprints on the parcel, parcel frame
  std::size_t words_within_eps = 0;
  std::size_t words_tried = 0;                  // fitted: the rank of the chosen word among those within eps
  std::size_t left_parcel = 0;                  // words within eps whose buildings would leave the parcel or its setback
  std::size_t below_min_iou = 0;                // words within eps whose parcel overlaps too little
};

// The rule every placed building is held to: inside the parcel (up to containment_tolerance_m,
// the rounding of coordinates on their way through PROJ) and, when setback_m > 0, at least
// setback_m from its boundary. Measured exactly (GEOS covers and distance), not by a buffer's
// polygonal arcs. False when GEOS cannot build or measure the shapes.
inline constexpr double containment_tolerance_m = 1e-3;
bool buildings_fit(const geom::geos_context& geos, const geom::local_shape& parcel, const std::vector<geom::local_shape>& buildings,
                   double setback_m);

// One choice per parcel, in the order of `parcels`. The parcels' signatures carry their
// buildings when they have any; compare options are used as given (the caller leaves out the
// channels the new parcels cannot have).
std::vector<choice> synthesize(const std::vector<word>& words, const std::vector<geom::structure>& parcels, const options& o,
                               const progress& p);

}  // namespace urbandict::synthesize
