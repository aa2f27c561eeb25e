#pragma once
// The default QGIS style of each output layer (schemas/v1/styles): styles.json names, by layer,
// a template and the values that fill it. The writer stores the result in the output's
// layer_styles table, the table QGIS itself reads, as the layer's default.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace urbandict::io {

struct layer_style {
  std::string qml;  // QGIS's own style document
  std::string sld;  // the same for SLD readers (no per-feature colour: SLD has no expression for it)
};

// What a categorised or graduated style needs to know of the result it styles (styles.json's
// `categories` and `graduated`), gathered by the writer from the layers it wrote.
struct style_facts {
  // (value, count) of the categorised field in the layer named by `counted_in`, the most used
  // first; the style takes the first `top`. Empty: only the "other" class.
  std::vector<std::pair<std::int64_t, std::int64_t>> counts;
  // The smallest and largest value of the graduated field; nullopt: the layer is empty.
  std::optional<std::pair<std::int64_t, std::int64_t>> range;
};

// What styles.json asks to be counted for layer `layer_name`: the categorised field and the
// layer to count it in, or the graduated field (counted_in is then the layer itself). Empty
// field: the style needs no facts.
struct facts_wanted {
  std::string field, counted_in;
  bool range = false;
};
facts_wanted wanted_facts(const std::string& layer_name);

// The style of layer `layer_name`, or nullopt when styles.json has none for it.
std::optional<layer_style> default_style(const std::string& layer_name, const style_facts& facts = {});

// The golden-angle colour of an id, as the styles' fill_expression computes it in QGIS
// (color_hsva(floor(id * 137.508) % 360, 59, 82)): "#rrggbb". For pictures drawn outside QGIS
// (the HTML report), so a word has the same colour there.
std::string id_colour(std::int64_t id);

}  // namespace urbandict::io
