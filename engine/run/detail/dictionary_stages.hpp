#pragma once
// The stages of build_dictionary (run/dictionary_run.hpp), each a function of what the stage
// before it made: the dictionary's options and the checks on the shapes it runs with, the
// instances' fits and geometry in the layer's CRS, one set of rows per output layer, and the
// report's metrics. Internal to the build's run: nothing outside engine/run/ includes this.
#include <cstddef>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/progress.hpp"
#include "dictionary/discover.hpp"
#include "geom/geos.hpp"
#include "geom/metric_frame.hpp"
#include "geom/structures.hpp"
#include "io/layer_writer.hpp"
#include "reconstruct/placement.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/cut_run.hpp"
#include "run/dictionary_run.hpp"

namespace urbandict::run::detail {

// dictionary::options from the build's parameters, eps this result's (the cut's with `cut`);
// without the checks on the shapes (shape_checks::attach).
dictionary::options dictionary_options(const algorithms::build_params& parameters, const tree_cut* cut);

// What the dictionary's queue and cover ask of the shapes, for one result: the minimum IoU
// (options::admissible) and the alignment an instance is held to (options::held_alignment).
// Owned by the run that builds the result and outliving its discovery, so no state of one run
// reaches another. The threads that call it share nothing but its lock.
class shape_checks {
public:
  shape_checks(const geom::assembly& built, const geom::geos_context& geos, const dictionary_layer& layer, int threads);
  shape_checks(const shape_checks&) = delete;
  shape_checks& operator=(const shape_checks&) = delete;

  // Sets o.admissible (when min_iou > 0) and o.held_alignment to call this object, which must
  // outlive every use of `o`. Reads o.compare and o.eps as they are now.
  void attach(dictionary::options& o, double min_iou);

private:
  // The rays of the member one thread measured last: the words' cover measures one member
  // against several words in a row. A slot is used by one thread at a time; which slot a call
  // gets changes only how often the rays are cast again, never the result.
  struct kept_rays {
    std::thread::id owner;
    bool busy = false;
    std::size_t member = 0;
    std::optional<reconstruct::member_rays> rays;
  };
  bool admissible(std::size_t word, std::size_t member, const similarity::comparison& c, double min_iou);
  similarity::comparison held(std::size_t word, std::size_t member, const similarity::comparison& found, bool turns,
                              const similarity::compare_options& o, double eps);
  kept_rays* claim();
  void release(kept_rays* slot);

  const geom::assembly& m_built;
  const geom::geos_context& m_geos;
  const dictionary_layer& m_layer;
  std::mutex m_iou_lock;   // GEOS contexts are not shared between threads: the IoU runs under it
  std::mutex m_slot_lock;  // guards each slot's owner and busy flag
  std::vector<kept_rays> m_slots;  // one per thread the run may use
};

// Each instance's fit and geometry in the layer's CRS (and its word's buildings'), measured on
// every core; `bytes_before` is its structure's geometry's WKB size.
struct instance_shapes {
  std::optional<reconstruct::fit> fit;
  std::vector<unsigned char> wkb;
  std::vector<std::vector<unsigned char>> building_wkb;  // empty where PROJ could not take one back
  std::size_t bytes_before = 0;
  geom::point centroid{NAN, NAN};  // the structure's planar centroid in the layer's coordinates
};
// Of the structures [first, last) (a partitioned build's merge puts its words first; a build
// takes its structures a block at a time, so a city's instances are never all held): shapes[i]
// is structure first + i's.
std::vector<instance_shapes> reconstruct_instances(const geom::assembly& built, const geom::metric_frame& frame, const dictionary_layer& layer,
                                                   const dictionary::discovery& d, const progress& progress, std::size_t first, std::size_t last);

// What the instance rows measured, in structure order, for the metrics.
struct instance_measures {
  std::vector<double> errors, ious, hausdorff;  // NaN where there is no fit
  std::size_t bytes_before = 0, failed_fits = 0;
  // The next block's measures after these.
  void append(const instance_measures& block);
};

// One output layer's rows each. The instances' rows take the geometry out of `shapes`; the
// progress runs from `from` to `to` over them.
struct instance_rows {
  std::vector<io::output_row> instances, buildings;
  instance_measures measures;
};
// Rows and measures of the structures [first, first + shapes.size()), whose shapes
// reconstruct_instances made (the measures indexed from `first`).
instance_rows make_instance_rows(const geom::assembly& built, const geom::geos_context& geos, const dictionary::discovery& d,
                                 std::vector<instance_shapes>& shapes, const progress& progress, double from, double to, std::size_t first);
// The structures layer's rows, of the structures from `first` on.
std::vector<io::output_row> structure_rows(const geom::geos_context& geos, const std::vector<geom::structure>& structures, std::size_t first = 0);
std::vector<io::output_row> word_rows(const geom::assembly& built, const geom::geos_context& geos, const dictionary::discovery& d);
std::vector<io::output_row> cluster_rows(const geom::assembly& built, const geom::geos_context& geos, const dictionary::discovery& d);
std::vector<io::output_row> acquisition_rows(const dictionary::discovery& d, std::size_t structures, const std::vector<io::output_row>& clusters);
// The class tree's and the steps' rows written in blocks (a city's are millions of rows, never
// held whole); each returns the rows written.
std::int64_t write_class_tree(const geom::assembly& built, const dictionary::discovery& d, io::output_dataset& output);
// One step's row (`builder` of the steps layer), `structures` in the layer.
// One class_tree row: its node, its parent (0: none, the root), its representative's id and
// FID, its members, the error it formed at and its step; the whole build and a merge of
// partitions number them differently and write the same fields.
struct tree_row_values {
  std::int64_t node = 0, parent = 0, representative = 0, representative_fid = 0, members = 0;
  double formed_at_error_m = 0;
  std::int64_t step = 0;
};
io::output_row tree_row(io::row_builder& builder, const tree_row_values& v);
io::output_row step_row(io::row_builder& builder, const dictionary::step_record& step, std::size_t structures);
std::int64_t write_steps(const dictionary::discovery& d, std::size_t structures, io::output_dataset& output);
// The related tables hosts follow: an instance to its word, a word to its site.
void add_relations(const dictionary::discovery& d, io::output_dataset& output);

// The report's dictionary metrics as sums over the instances, one at a time (a build in
// partitions adds each partition's as it writes them).
struct metric_sums {
  std::size_t structures = 0, fitted = 0, hausdorff_measured = 0, failed_fits = 0, bytes_before = 0;
  double error_sum = 0, error_max = 0, area_sum = 0, iou_area_sum = 0, iou_min = 1, hausdorff_sum = 0, hausdorff_max = 0;
  void add(const geom::structure& s, double error, double iou, double hausdorff);
  // The section's members a build's metrics have (words, error, IoU, Hausdorff, bytes), for
  // `words` words whose geometry and transforms take `bytes_after` bytes.
  nlohmann::json section(const dictionary::options& o, std::size_t words, std::size_t bytes_after) const;
};

// The report's "dictionary" section. `bytes_after` is the words' geometry's WKB size.
nlohmann::json dictionary_metrics(const geom::assembly& built, const dictionary_layer& layer, const dictionary::options& o,
                                  const dictionary::discovery& d, const instance_measures& m, std::size_t bytes_after, nlohmann::json timing);

}  // namespace urbandict::run::detail
