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
#include "run/cut_run.hpp"
#include "similarity/image_signature.hpp"

namespace urbandict::run {

// Runs the dictionary on `built` with the request's (validated, defaulted) parameters, writes
// its layers to `output`, appends {name, features} to `layers`, and returns the report's
// "dictionary" section (the metrics). `images` may be null (no image term). With `cut` (the
// cut algorithm: `parameters` are then the build's), the stored class tree is cut at its level
// in place of the neighbour search and the queue; everything else, and every layer, is the same.
nlohmann::json build_dictionary(const nlohmann::json& parameters, const geom::assembly& built, const geom::geos_context& geos,
                                const geom::metric_frame& frame, const similarity::image_sampler* images, const tree_cut* cut,
                                io::output_dataset& output, nlohmann::json& layers, const progress& progress);

}  // namespace urbandict::run
