#pragma once
// The default QGIS style of each output layer (schemas/v1/styles): styles.json names, by layer,
// a template and the values that fill it. The writer stores the result in the output's
// layer_styles table, the table QGIS itself reads, as the layer's default.
#include <cstdint>
#include <optional>
#include <string>

namespace urbandict::io {

struct layer_style {
  std::string qml;  // QGIS's own style document
  std::string sld;  // the same for SLD readers (no per-feature colour: SLD has no expression for it)
};

// The style of layer `layer_name`, or nullopt when styles.json has none for it.
std::optional<layer_style> default_style(const std::string& layer_name);

// The golden-angle colour of an id, as the styles' fill_expression computes it in QGIS
// (color_hsva(floor(id * 137.508) % 360, 59, 82)): "#rrggbb". For pictures drawn outside QGIS
// (the HTML report), so a word has the same colour there.
std::string id_colour(std::int64_t id);

}  // namespace urbandict::io
