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

// The fill template's values for layer `layer_name`'s style `s`: one symbol named `symbol`,
// filled with `fill` (#rrggbb) at the layer's alpha, its colour computed by the style's
// fill_expression when `expression` (a class of a categorised or graduated style has none).
json template_values(const std::string& layer_name, const json& s, const std::string& symbol, const std::string& fill_hex, bool expression) {
  const rgb fill = parse_hex(fill_hex, layer_name), outline = parse_hex(s["outline"], layer_name);
  const int alpha = s["alpha"];
  const double width_mm = s["outline_width_mm"];
  const std::string fill_expression = expression ? s.value("fill_expression", "") : "";
  return {{"layer", layer_name},
          {"symbol_name", symbol},
          {"fill_rgba", rgba_text(fill, alpha)},
          {"fill_hex", fill_hex},
          {"fill_opacity", number_text(alpha / 255.0)},
          {"fill_style", s["fill_style"]},
          {"outline_rgba", rgba_text(outline, 255)},
          {"outline_hex", s["outline"]},
          {"outline_width_mm", number_text(width_mm)},
          // SLD widths are pixels; QGIS reads 0.26 mm as 1 px at its 96 dpi.
          {"outline_width_px", number_text(std::max(1.0, std::round(width_mm / 25.4 * 96.0)))},
          {"fill_expression", fill_expression},
          {"fill_expression_active", fill_expression.empty() ? "false" : "true"}};
}

// The <symbol> element of a filled QML document.
std::string symbol_element(const std::string& qml) {
  const std::size_t open = qml.find("<symbol "), close = qml.find("</symbol>");
  if (open == std::string::npos || close == std::string::npos) throw error(status::internal, "style template without a <symbol>");
  return qml.substr(open, close + 9 - open);
}

// `qml` with its renderer-v2 element replaced by `renderer`.
std::string with_renderer(const std::string& qml, const std::string& renderer) {
  const std::size_t open = qml.find("<renderer-v2 "), close = qml.find("</renderer-v2>");
  if (open == std::string::npos || close == std::string::npos) throw error(status::internal, "style template without a <renderer-v2>");
  return qml.substr(0, open) + renderer + qml.substr(close + 14);
}

std::string attribute(const std::string& text) { return markup_escaped(text); }

// A categorised renderer: a class for each of the `top` most used values, in that order, then
// the "other" class: QGIS 3.22 draws a feature whose value has no class with the class of
// value "" (its "all other values").
std::string categorised(const std::string& layer_name, const json& s, const std::string& qml_template, const style_facts& facts) {
  const json& c = s["categories"];
  const std::string field = c["field"];
  const std::size_t top = c["top"];
  std::string categories, symbols;
  std::size_t n = 0;
  for (const auto& [value, count] : facts.counts) {
    if (n == top) break;
    const std::string symbol = std::to_string(n++);
    categories += "   <category render=\"true\" value=\"" + std::to_string(value) + "\" symbol=\"" + symbol + "\" label=\"" +
                  attribute(field == "word_id" ? "word " + std::to_string(value) : std::to_string(value)) + "\"/>\n";
    symbols += "   " + symbol_element(filled(qml_template, template_values(layer_name, s, symbol, id_colour(value), false), layer_name)) + "\n";
  }
  const std::string other = std::to_string(n);
  categories += "   <category render=\"true\" value=\"\" symbol=\"" + other + "\" label=\"" + attribute(c["other"].get<std::string>()) + "\"/>\n";
  symbols += "   " + symbol_element(filled(qml_template, template_values(layer_name, s, other, s["fill"], false), layer_name)) + "\n";
  return "<renderer-v2 type=\"categorizedSymbol\" attr=\"" + attribute(field) +
         "\" symbollevels=\"0\" forceraster=\"0\" enableorderby=\"0\" referencescale=\"-1\">\n  <categories>\n" + categories +
         "  </categories>\n  <symbols>\n" + symbols + "  </symbols>\n  <rotation/>\n  <sizescale/>\n </renderer-v2>";
}

// A graduated renderer over the integer values the layer holds, in at most `classes` classes of
// equal width; a class of values a..b spans a-0.5..b+0.5 so no whole value falls on a bound.
std::string graduated(const std::string& layer_name, const json& s, const std::string& qml_template, const style_facts& facts) {
  const json& g = s["graduated"];
  const std::string field = g["field"];
  const std::vector<std::string> colours = g["colours"];
  const auto [low, high] = facts.range.value_or(std::pair<std::int64_t, std::int64_t>{1, 1});
  const std::int64_t values = high - low + 1;
  const std::int64_t classes = std::min<std::int64_t>(std::min<std::int64_t>(g["classes"].get<std::int64_t>(), static_cast<std::int64_t>(colours.size())), values);
  std::string ranges, symbols;
  for (std::int64_t k = 0; k < classes; ++k) {
    const std::int64_t a = low + values * k / classes, b = low + values * (k + 1) / classes - 1;
    // Spread the colours over the classes, the first and the last always used.
    const std::size_t colour = classes == 1 ? 0 : static_cast<std::size_t>(k * static_cast<std::int64_t>(colours.size() - 1) / (classes - 1));
    const std::string symbol = std::to_string(k);
    const std::string label = a == b ? field + " " + std::to_string(a) : field + " " + std::to_string(a) + "\u2013" + std::to_string(b);
    ranges += "   <range render=\"true\" lower=\"" + number_text(static_cast<double>(a) - 0.5) + "\" upper=\"" + number_text(static_cast<double>(b) + 0.5) + "\" symbol=\"" + symbol +
              "\" label=\"" + attribute(label) + "\"/>\n";
    symbols += "   " + symbol_element(filled(qml_template, template_values(layer_name, s, symbol, colours[colour], false), layer_name)) + "\n";
  }
  return "<renderer-v2 type=\"graduatedSymbol\" attr=\"" + attribute(field) +
         "\" graduatedMethod=\"GraduatedColor\" symbollevels=\"0\" forceraster=\"0\" enableorderby=\"0\" referencescale=\"-1\">\n  <ranges>\n" +
         ranges + "  </ranges>\n  <symbols>\n" + symbols +
         "  </symbols>\n  <classificationMethod id=\"EqualInterval\">\n   <symmetricMode enabled=\"0\" symmetrypoint=\"0\" astride=\"0\"/>\n"
         "   <labelFormat format=\"%1 - %2\" precision=\"0\" trimtrailingzeroes=\"1\"/>\n  </classificationMethod>\n  <rotation/>\n  <sizescale/>\n"
         " </renderer-v2>";
}

// Labels of each feature by `field`, centred, dark on a white halo; QGIS drops those that collide.
std::string labelling(const std::string& field) {
  return "<labeling type=\"simple\">\n  <settings calloutType=\"simple\">\n   <text-style fieldName=\"" + attribute(field) +
         "\" isExpression=\"0\" fontFamily=\"Sans Serif\" fontSize=\"8\" fontSizeUnit=\"Point\" fontWeight=\"75\" "
         "textColor=\"0,0,0,255\" textOpacity=\"1\">\n    <text-buffer bufferDraw=\"1\" bufferSize=\"0.7\" bufferSizeUnits=\"MM\" "
         "bufferColor=\"255,255,255,255\" bufferOpacity=\"1\"/>\n   </text-style>\n   <placement placement=\"1\" centroidInside=\"1\"/>\n"
         "   <rendering obstacle=\"1\" scaleVisibility=\"0\"/>\n  </settings>\n </labeling>\n ";
}

}  // namespace

facts_wanted wanted_facts(const std::string& layer_name) {
  if (!styles().contains(layer_name)) return {};
  const json& s = styles()[layer_name];
  if (s.contains("categories")) return {s["categories"]["field"], s["categories"]["counted_in"], false};
  if (s.contains("graduated")) return {s["graduated"]["field"], layer_name, true};
  return {};
}

std::optional<layer_style> default_style(const std::string& layer_name, const style_facts& facts) {
  if (!styles().contains(layer_name)) return std::nullopt;
  const json& s = styles()[layer_name];
  const std::string template_name = s["template"];
  const std::string qml_template = std::string(request::embedded_schema(template_name + ".qml"));
  const std::string sld = std::string(request::embedded_schema(template_name + ".sld"));
  if (qml_template.empty() || sld.empty())
    throw error(status::internal, "style of layer '" + layer_name + "': no template '" + template_name + "' in schemas/v1/styles");
  const json values = template_values(layer_name, s, "0", s["fill"], true);
  std::string qml = filled(qml_template, values, layer_name);
  if (s.contains("categories")) qml = with_renderer(qml, categorised(layer_name, s, qml_template, facts));
  if (s.contains("graduated")) qml = with_renderer(qml, graduated(layer_name, s, qml_template, facts));
  if (s.contains("categories") && s["categories"].contains("label_field")) {
    const std::size_t blend = qml.find("<blendMode>");
    qml.insert(blend, labelling(s["categories"]["label_field"]));
    const std::string categories = "styleCategories=\"Symbology\"";
    qml.replace(qml.find(categories), categories.size(), "labelsEnabled=\"1\" styleCategories=\"Symbology|Labeling\"");
  }
  return layer_style{qml, filled(sld, values, layer_name)};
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
