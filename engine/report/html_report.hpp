#pragma once
// The planners' report of a dictionary as one self-contained HTML file: inline CSS and SVG, no
// script, nothing fetched. Made from plain values (the caller reads the result and lays the
// shapes out in metres), so the same values always give the same bytes.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "geom/metric_frame.hpp"

namespace urbandict::report {

// One row of the metrics table: a run-table key, its label and its value as stored.
struct metric {
  std::string key;    // e.g. metric.error.max
  std::string label;  // e.g. Largest aligned error
  std::string value;  // the run table's text
};

// One operation of the queue (the steps layer).
struct step {
  std::int64_t step = 0;
  std::string kind;  // merge | join | retire
  double cost = 0;
  std::int64_t words = 0, word_sites = 0;
  double mean_site_radius_m = 0, instancing_benefit = 0, clustering_benefit = 0;
};

// A word site on the map (its hull) or a word's parcel on the map, in the map's metres.
struct placed_shape {
  std::int64_t id = 0;  // cluster_id or word_id: picks its colour
  geom::local_shape shape;
};

// A word drawn on its own, centred in its own metres.
struct word_sketch {
  std::int64_t word_id = 0, members = 0;
  double max_error = 0, mean_error = 0, area_m2 = 0;
  geom::local_shape parcel;
  std::vector<geom::local_shape> buildings;
};

// An instance's window three times: the original, rebuilt from its word's patch, and their
// difference; each a PNG as a data: URI, at its pixels' own size (the page enlarges them).
struct image_picture {
  std::string caption;
  std::string original, rebuilt, difference;
  int width = 0, height = 0;
};

// The imagery rebuilt from the words (export/atlas.hpp): its figures and a few pictures.
struct image_section {
  std::vector<std::pair<std::string, std::string>> figures;  // label, text
  std::vector<image_picture> pictures;
  std::string difference_scale;  // what full white means in the difference pictures
};

struct content {
  std::string title;                                     // e.g. the result's file name
  std::vector<std::pair<std::string, std::string>> facts;  // what was run on what: label, text
  std::vector<metric> metrics;
  std::string error_unit;  // "m", or "" for errors relative to the mean radius
  double eps = 0;
  std::int64_t structures = 0, words = 0;
  std::vector<step> steps;
  // The class tree cut at each of its levels: (level, words), the level ascending; what `cut`
  // gives at that eps.
  std::vector<geom::point> words_at_level;
  std::vector<placed_shape> sites;        // the map: clusters holding words (hulls)...
  std::vector<placed_shape> word_places;  // ...and the words' parcels, in the same metres
  std::vector<word_sketch> thumbnails;    // the words shown, most used first
  std::optional<image_section> image;     // with a raster: the orthophoto rebuilt from the words
};

// The whole HTML document.
std::string html(const content& c);

}  // namespace urbandict::report
