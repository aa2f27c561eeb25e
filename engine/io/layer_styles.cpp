#include "io/layer_styles.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/markup.hpp"
#include "request/schemas.hpp"

namespace urbandict::io {
namespace {

using nlohmann::json;

// The shortest text that reads back as `v` (0.3, not 0.299999...).
std::string number_text(double v) {
  char buffer[32];
  const auto end = std::to_chars(buffer, buffer + sizeof buffer, v).ptr;
  return std::string(buffer, end);
}

struct rgb {
  unsigned r = 0, g = 0, b = 0;
};

rgb parse_hex(const std::string& hex, const std::string& layer) {
  rgb c;
  if (hex.size() != 7 || hex[0] != '#' || std::sscanf(hex.c_str() + 1, "%2x%2x%2x", &c.r, &c.g, &c.b) != 3)
    throw error(status::internal, "schemas/v1/styles/styles.json: layer '" + layer + "': colour '" + hex + "' is not #rrggbb");
  return c;
}

std::string rgba_text(const rgb& c, int alpha) {
  return std::to_string(c.r) + "," + std::to_string(c.g) + "," + std::to_string(c.b) + "," + std::to_string(alpha);
}

// Replaces every {{key}} of `text` by its value; a placeholder without a value is a bug in
// the style files, caught by the tests of every styled layer.
std::string filled(std::string text, const json& values, const std::string& layer) {
  std::string out;
  std::size_t at = 0;
  while (true) {
    const std::size_t open = text.find("{{", at);
    if (open == std::string::npos) break;
    const std::size_t close = text.find("}}", open);
    if (close == std::string::npos) break;
    const std::string key = text.substr(open + 2, close - open - 2);
    if (!values.contains(key)) throw error(status::internal, "style of layer '" + layer + "': no value for {{" + key + "}}");
    out += text.substr(at, open - at) + markup_escaped(values[key].get<std::string>());
    at = close + 2;
  }
  return out + text.substr(at);
}

const json& styles() {
  static const json all = json::parse(request::embedded_schema("styles.json"))["styles"];
  return all;
}

}  // namespace

std::optional<layer_style> default_style(const std::string& layer_name) {
  if (!styles().contains(layer_name)) return std::nullopt;
  const json& s = styles()[layer_name];
  const std::string template_name = s["template"];
  const std::string qml = std::string(request::embedded_schema(template_name + ".qml"));
  const std::string sld = std::string(request::embedded_schema(template_name + ".sld"));
  if (qml.empty() || sld.empty()) throw error(status::internal, "style of layer '" + layer_name + "': no template '" + template_name + "' in schemas/v1/styles");
  const rgb fill = parse_hex(s["fill"], layer_name), outline = parse_hex(s["outline"], layer_name);
  const int alpha = s["alpha"];
  const double width_mm = s["outline_width_mm"];
  const std::string expression = s.value("fill_expression", "");
  const json values = {{"layer", layer_name},
                       {"fill_rgba", rgba_text(fill, alpha)},
                       {"fill_hex", s["fill"]},
                       {"fill_opacity", number_text(alpha / 255.0)},
                       {"fill_style", s["fill_style"]},
                       {"outline_rgba", rgba_text(outline, 255)},
                       {"outline_hex", s["outline"]},
                       {"outline_width_mm", number_text(width_mm)},
                       // SLD widths are pixels; QGIS reads 0.26 mm as 1 px at its 96 dpi.
                       {"outline_width_px", number_text(std::max(1.0, std::round(width_mm / 25.4 * 96.0)))},
                       {"fill_expression", expression},
                       {"fill_expression_active", expression.empty() ? "false" : "true"}};
  return layer_style{filled(qml, values, layer_name), filled(sld, values, layer_name)};
}

std::string id_colour(std::int64_t id) {
  // HSV to RGB as Qt does it for QColor::fromHsvF(h / 360, 0.59, 0.82).
  const double hue = static_cast<double>(static_cast<std::int64_t>(std::floor(static_cast<double>(id) * 137.508)) % 360);
  const double s = 0.59, v = 0.82;
  const double h = hue / 60.0;
  const int sector = static_cast<int>(std::floor(h)) % 6;
  const double f = h - std::floor(h);
  const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double r = v, g = t, b = p;
  switch (sector) {
    case 0: r = v, g = t, b = p; break;
    case 1: r = q, g = v, b = p; break;
    case 2: r = p, g = v, b = t; break;
    case 3: r = p, g = q, b = v; break;
    case 4: r = t, g = p, b = v; break;
    default: r = v, g = p, b = q; break;
  }
  char text[8];
  std::snprintf(text, sizeof text, "#%02x%02x%02x", static_cast<int>(std::lround(r * 255)), static_cast<int>(std::lround(g * 255)),
                static_cast<int>(std::lround(b * 255)));
  return text;
}

}  // namespace urbandict::io
