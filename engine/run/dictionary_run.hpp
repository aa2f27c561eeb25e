#pragma once
// The build algorithm's dictionary: signatures of every structure, the queue of
// dictionary::discover, the reconstructed city (reconstruct::place), and the output layers
// dictionary, instances, instance_buildings, clusters, class_tree and steps, with the related
// tables that tie instances to words and words to their sites.
#include <nlohmann/json.hpp>

#include "core/progress.hpp"
#include "geom/geos.hpp"
#include "geom/metric_frame.hpp"
#include "geom/structures.hpp"
#include "io/layer_writer.hpp"
#include "dictionary/discover.hpp"
#include "dictionary/sites.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/build_progress.hpp"
#include "run/cut_run.hpp"
#include "similarity/align.hpp"
#include "similarity/signature.hpp"
#include "similarity/image_signature.hpp"

namespace urbandict::run {

// What a build's dictionary needs of the layer whatever its eps: each structure's signature
// and spectra (and image patch), its site, the adjacency and the turn of its local frame to the
// layer's axes. Made once, and shared by every eps of a build given several.
// What a partitioned build's layers differ in: the plane of the sites is the whole city's,
// and where words are only laid onto structures (its merge), no sites or adjacency are made.
struct layer_scope {
  const geom::point* sites_centre = nullptr;  // null: the structures' own mean centroid
  bool placement_only = false;
};

struct dictionary_layer {
  dictionary_layer(const algorithms::build_params& parameters, const geom::assembly& built, const geom::geos_context& geos, const geom::metric_frame& frame,
                   const similarity::image_sampler* images, const progress& progress, layer_scope within = {});
  // The structures of `first`, then those of `second`, read where they are: their spectra and
  // image patches stay in the two layers, which must outlive this one. What the dictionary
  // reads of a layer (sigs, all, layer_turn) is joined; sites and adjacency are not. A
  // partitioned build's merge measures each block of candidate words against a partition's
  // structures so, and makes the partition's layer once, not once a block.
  dictionary_layer(const dictionary_layer& first, const dictionary_layer& second);
  dictionary_layer(const dictionary_layer&) = delete;  // `all` points into `spectra` and `patches`
  dictionary_layer& operator=(const dictionary_layer&) = delete;

  std::vector<similarity::signature> sigs;             // rays released: centroids, radii
  similarity::spectrum_pool spectra;                   // the parcel channels, outliving `all`
  std::vector<similarity::prepared> all;
  std::vector<similarity::image_signature> patches;    // empty without an image term
  std::vector<dictionary::site> sites;
  std::vector<dictionary::adjacency_edge> adjacency;
  std::vector<double> layer_turn;
  nlohmann::json timing = nlohmann::json::object();    // the seconds it took, per stage
};

// Runs the dictionary on `built` with the request's parameters (eps the one value of this result), writes
// its layers to `output`, appends {name, features} to `layers`, and returns the report's
// "dictionary" section (the metrics). `layer` is made from the same parameters and `built`.
// With `cut` (the cut algorithm: `parameters` are then the build's), the stored class tree is
// cut at its level in place of the neighbour search and the queue; everything else, and every
// layer, is the same. `progress` covers this result alone, shared among its stages as `plan`
// says.
nlohmann::json build_dictionary(const algorithms::build_params& parameters, const geom::assembly& built, const geom::geos_context& geos,
                                const geom::metric_frame& frame, const dictionary_layer& layer, const tree_cut* cut,
                                io::output_dataset& output, nlohmann::json& layers, const build_progress_plan& plan,
                                const progress& progress);

}  // namespace urbandict::run
