#pragma once
// Where a build's progress stands at each stage: every stage gets the share of the bar that it
// takes of the time. The shares are measured (scripts/progress_shares.py, its numbers in
// docs/benchmarks.md) on the sample cities, a few hundred structures each, and on cities of
// 10 000 structures made by tiling real shapes (copies, and distorted copies), as the stage
// seconds of the report's dictionary.timing. The search's share grows with the city (it is most of a large build, a
// quarter of a small one), so a run's shares are those of its size, interpolated in
// log(structures) between the two measurements.
#include <array>
#include <cstddef>
#include <utility>

#include "core/progress.hpp"

namespace urbandict::run {

enum class build_stage : std::size_t {
  read,        // reading the parcels and buildings (read_s)
  assembly,    // repair, joins, buildings to parcels (assembly_s)
  layer,       // signatures, adjacency, frame turns, made once for every eps (signatures_s, ...)
  // Then, for each result (each eps), one after the other:
  structures,  // the report's inputs and the structures layer (summary_and_structures_s)
  dictionary,  // the search for the words (dictionary_s)
  instances,   // fitting every structure to its word, and the rows (instances_s, instance_rows_s)
  write,       // writing the layers of one result (write_s)
};
inline constexpr std::size_t build_stage_count = 7;
using stage_shares = std::array<double, build_stage_count>;

// The measured shares, in the order of build_stage; each table sums to 1.
inline constexpr stage_shares sample_city_shares = {0.09, 0.14, 0.09, 0.22, 0.31, 0.09, 0.06};
inline constexpr std::size_t sample_city_structures = 300;
inline constexpr stage_shares large_city_shares = {0.01, 0.07, 0.06, 0.075, 0.645, 0.11, 0.03};
inline constexpr std::size_t large_city_structures = 10000;

// The shares of a build of `structures` structures (clamped to the two measured sizes).
stage_shares shares_for(std::size_t structures);

// The spans of the whole run's progress for each stage. The read comes first, with the large
// cities' share, as the size is known only once it is read (on a small city the whole run is
// a second); the other stages share the rest in the proportions of shares_for(structures).
// The stages from `structures` on are those of one result: with several eps, each result has
// its own span, one after the other.
class build_progress_plan {
public:
  build_progress_plan();
  void set_structures(std::size_t structures);  // after the read: the features read
  std::pair<double, double> span(build_stage stage) const;
  // The view of `whole` (the run's progress) for that stage's span.
  progress of(const progress& whole, build_stage stage) const;
  // The span of result k of `results`, after the shared stages.
  std::pair<double, double> result_span(std::size_t k, std::size_t results) const;
  // Where, as fractions of a result's own span, its structures layer, search and instances end.
  double structures_end_within_result() const;
  double search_end_within_result() const;
  double instances_end_within_result() const;

private:
  double within_result(build_stage last) const;
  stage_shares m_shares;
  double m_read_end;
};

}  // namespace urbandict::run
