#include "report/html_report.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

#include "core/markup.hpp"
#include "io/layer_styles.hpp"

namespace urbandict::report {
namespace {

using geom::point;

// Numbers as text without the locale (a host such as QGIS may set a decimal comma, which
// would break SVG coordinates), so the same value always gives the same bytes.
std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "-";
  if (v == 0) v = 0;  // no "-0"
  char buffer[64];
  const auto end = std::to_chars(buffer, buffer + sizeof buffer, v, std::chars_format::fixed, decimals).ptr;
  std::string text(buffer, end);
  if (text.find('.') != std::string::npos) {
    while (text.back() == '0') text.pop_back();
    if (text.back() == '.') text.pop_back();
  }
  return text == "-0" ? "0" : text;
}

// A figure for reading: four significant digits, whole numbers from 1000 up.
std::string figure(double v) {
  if (!std::isfinite(v)) return "-";
  const double magnitude = std::abs(v);
  if (magnitude >= 1000 || magnitude == 0) return fixed(v, 0);
  const int decimals = std::clamp(3 - static_cast<int>(std::floor(std::log10(magnitude))), 0, 9);
  return fixed(v, decimals);
}

// 1, 2 or 5 times a power of ten, at most `limit`: the lengths of scale bars and tick steps.
double nice_below(double limit) {
  if (!(limit > 0)) return 1;
  const double power = std::pow(10.0, std::floor(std::log10(limit)));
  for (const double m : {5.0, 2.0, 1.0})
    if (m * power <= limit) return m * power;
  return power;
}

std::vector<double> ticks(double lo, double hi) {
  std::vector<double> out;
  if (!(hi > lo)) return {lo};
  const double step = nice_below((hi - lo) / 4.0);
  for (double t = std::ceil(lo / step - 1e-9) * step; t <= hi + step * 1e-9; t += step) out.push_back(std::abs(t) < step * 1e-9 ? 0.0 : t);
  return out;
}

// At most `limit` points, evenly spaced in the sequence, the first and the last kept: a curve
// of a city's hundred thousand steps stays a few kilobytes and looks the same.
std::vector<point> thinned(const std::vector<point>& points, std::size_t limit = 800) {
  if (points.size() <= limit) return points;
  std::vector<point> out;
  out.reserve(limit);
  for (std::size_t i = 0; i < limit; ++i) out.push_back(points[i * (points.size() - 1) / (limit - 1)]);
  return out;
}

struct series {
  std::string name, colour;
  std::vector<point> points;
  bool dots = false;  // points, not a line
  bool dashed = false;
};

struct chart {
  std::string id, title, x_label, y_label;
  std::vector<series> lines;
  std::optional<double> x_marker;
  std::string x_marker_label;
  std::optional<double> y_max;  // else the data's
  bool log_y = false;           // a logarithmic y axis (values above 0)
};

std::string svg_chart(const chart& c) {
  // The legend sits between the title and the plot, one row per series, so it hides no curve.
  constexpr double width = 560, plot_h = 250, left = 64, right = 16, bottom = 48;
  const double top = 34 + 16.0 * static_cast<double>(c.lines.size()), height = top + plot_h + bottom;
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo, y_hi = 0, y_lo_positive = x_lo;
  for (const auto& s : c.lines)
    for (const auto& p : s.points) {
      x_lo = std::min(x_lo, p.x);
      x_hi = std::max(x_hi, p.x);
      y_hi = std::max(y_hi, p.y);
      if (p.y > 0) y_lo_positive = std::min(y_lo_positive, p.y);
    }
  if (c.x_marker) {
    x_lo = std::min(x_lo, *c.x_marker);
    x_hi = std::max(x_hi, *c.x_marker);
  }
  if (!std::isfinite(x_lo)) x_lo = 0, x_hi = 1;
  if (x_hi <= x_lo) x_hi = x_lo + 1;
  x_lo = std::min(x_lo, 0.0);
  if (c.y_max) y_hi = *c.y_max;
  if (y_hi <= 0) y_hi = 1;
  const double plot_w = width - left - right;
  auto px = [&](double x) { return left + (x - x_lo) / (x_hi - x_lo) * plot_w; };
  // Log axis: whole decades from the smallest value to the largest.
  const double decade_lo = c.log_y && std::isfinite(y_lo_positive) ? std::floor(std::log10(y_lo_positive)) : 0;
  const double decade_hi = c.log_y ? std::max(decade_lo + 1, std::ceil(std::log10(y_hi))) : 0;
  auto py = [&](double y) {
    if (!c.log_y) return top + plot_h - y / y_hi * plot_h;
    const double at = (std::log10(std::max(y, std::pow(10.0, decade_lo))) - decade_lo) / (decade_hi - decade_lo);
    return top + plot_h - at * plot_h;
  };
  std::vector<double> y_ticks;
  if (c.log_y)
    for (double d = decade_lo; d <= decade_hi; ++d) y_ticks.push_back(std::pow(10.0, d));
  else
    y_ticks = ticks(0, y_hi);
  std::string svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"" + c.id + "\" class=\"chart\" width=\"" + fixed(width, 0) + "\" height=\"" +
                    fixed(height, 0) + "\" viewBox=\"0 0 " + fixed(width, 0) + " " + fixed(height, 0) + "\" role=\"img\">\n";
  svg += "<title>" + markup_escaped(c.title) + "</title>\n";
  svg += "<text class=\"chart-title\" x=\"" + fixed(left, 0) + "\" y=\"20\">" + markup_escaped(c.title) + "</text>\n";
  svg += "<g class=\"axes\">\n";
  for (const double t : ticks(x_lo, x_hi))
    svg += "<line class=\"grid\" x1=\"" + fixed(px(t), 1) + "\" y1=\"" + fixed(top, 1) + "\" x2=\"" + fixed(px(t), 1) + "\" y2=\"" + fixed(top + plot_h, 1) +
           "\"/><text class=\"tick\" x=\"" + fixed(px(t), 1) + "\" y=\"" + fixed(top + plot_h + 16, 1) + "\" text-anchor=\"middle\">" + figure(t) + "</text>\n";
  for (const double t : y_ticks)
    svg += "<line class=\"grid\" x1=\"" + fixed(left, 1) + "\" y1=\"" + fixed(py(t), 1) + "\" x2=\"" + fixed(left + plot_w, 1) + "\" y2=\"" + fixed(py(t), 1) +
           "\"/><text class=\"tick\" x=\"" + fixed(left - 6, 1) + "\" y=\"" + fixed(py(t) + 4, 1) + "\" text-anchor=\"end\">" + figure(t) + "</text>\n";
  svg += "<rect class=\"frame\" x=\"" + fixed(left, 1) + "\" y=\"" + fixed(top, 1) + "\" width=\"" + fixed(plot_w, 1) + "\" height=\"" + fixed(plot_h, 1) + "\"/>\n";
  svg += "<text class=\"label\" x=\"" + fixed(left + plot_w / 2, 1) + "\" y=\"" + fixed(height - 8, 1) + "\" text-anchor=\"middle\">" + markup_escaped(c.x_label) + "</text>\n";
  svg += "<text class=\"label\" transform=\"translate(14 " + fixed(top + plot_h / 2, 1) + ") rotate(-90)\" text-anchor=\"middle\">" + markup_escaped(c.y_label) + "</text>\n";
  svg += "</g>\n";
  if (c.x_marker) {
    svg += "<line class=\"marker\" x1=\"" + fixed(px(*c.x_marker), 1) + "\" y1=\"" + fixed(top, 1) + "\" x2=\"" + fixed(px(*c.x_marker), 1) + "\" y2=\"" +
           fixed(top + plot_h, 1) + "\"/><text class=\"tick\" x=\"" + fixed(px(*c.x_marker) - 4, 1) + "\" y=\"" + fixed(top + 12, 1) +
           "\" text-anchor=\"end\">" + markup_escaped(c.x_marker_label) + "</text>\n";
  }
  double legend_y = 40;
  for (const auto& s : c.lines) {
    const auto points = thinned(s.points);
    if (s.dots) {
      svg += "<g class=\"dots\" fill=\"" + s.colour + "\">";
      for (const auto& p : points) svg += "<circle cx=\"" + fixed(px(p.x), 1) + "\" cy=\"" + fixed(py(p.y), 1) + "\" r=\"1.6\"/>";
      svg += "</g>\n";
    } else if (!points.empty()) {
      svg += "<polyline class=\"series\" stroke=\"" + s.colour + (s.dashed ? "\" stroke-dasharray=\"5 3" : "") + "\" points=\"";
      for (std::size_t i = 0; i < points.size(); ++i) svg += (i ? " " : "") + fixed(px(points[i].x), 1) + "," + fixed(py(points[i].y), 1);
      svg += "\"/>\n";
    }
    const double lx = left;
    svg += "<g class=\"legend\"><rect x=\"" + fixed(lx, 1) + "\" y=\"" + fixed(legend_y - 6, 1) + "\" width=\"14\" height=\"" + (s.dots ? "4" : "3") +
           "\" fill=\"" + s.colour + "\"/><text x=\"" + fixed(lx + 20, 1) + "\" y=\"" + fixed(legend_y, 1) + "\">" + markup_escaped(s.name) + "</text></g>\n";
    legend_y += 16;
  }
  return svg + "</svg>\n";
}

// The SVG path of a shape, through `to_px` (metres to pixels); rings closed, holes by even-odd.
template <class ToPx>
std::string path_data(const geom::local_shape& shape, ToPx&& to_px) {
  std::string d;
  auto ring = [&](const std::vector<point>& r) {
    for (std::size_t i = 0; i < r.size(); ++i) {
      const point p = to_px(r[i]);
      d += (i == 0 ? "M" : "L") + fixed(p.x, 1) + " " + fixed(p.y, 1);
    }
    if (!r.empty()) d += "Z";
  };
  for (const auto& polygon : shape) {
    ring(polygon.shell);
    for (const auto& hole : polygon.holes) ring(hole);
  }
  return d;
}

struct extent {
  double min_x = std::numeric_limits<double>::infinity(), min_y = min_x, max_x = -min_x, max_y = -min_x;
  void add(const geom::local_shape& shape) {
    for (const auto& polygon : shape)
      for (const auto& p : polygon.shell) {
        min_x = std::min(min_x, p.x), max_x = std::max(max_x, p.x);
        min_y = std::min(min_y, p.y), max_y = std::max(max_y, p.y);
      }
  }
  bool empty() const { return !(max_x >= min_x && max_y >= min_y); }
  double width() const { return std::max(max_x - min_x, 1e-6); }
  double height() const { return std::max(max_y - min_y, 1e-6); }
};

// A north-up frame: metres (x east, y north) onto `width` x `height` pixels with `margin`.
struct map_frame {
  double scale, min_x, max_y, margin_x, margin_y;
  map_frame(const extent& e, double width, double height, double margin)
      : scale(std::min((width - 2 * margin) / e.width(), (height - 2 * margin) / e.height())), min_x(e.min_x), max_y(e.max_y),
        margin_x((width - e.width() * scale) / 2), margin_y((height - e.height() * scale) / 2) {}
  point operator()(const point& p) const { return {margin_x + (p.x - min_x) * scale, margin_y + (max_y - p.y) * scale}; }
};

std::string scale_bar(double metres_per_px_inverse, double width, double x, double y) {
  const double metres = nice_below(width * 0.25 / metres_per_px_inverse);
  const double length = metres * metres_per_px_inverse;
  return "<g class=\"scale-bar\"><path d=\"M" + fixed(x, 1) + " " + fixed(y - 5, 1) + "V" + fixed(y, 1) + "H" + fixed(x + length, 1) + "V" + fixed(y - 5, 1) +
         "\"/><text x=\"" + fixed(x + length / 2, 1) + "\" y=\"" + fixed(y - 8, 1) + "\" text-anchor=\"middle\">" + figure(metres) + " m</text></g>\n";
}

std::string svg_map(const content& c) {
  extent e;
  for (const auto& s : c.sites) e.add(s.shape);
  for (const auto& w : c.word_places) e.add(w.shape);
  if (e.empty()) return "<p>No word has a geometry to map.</p>\n";
  constexpr double width = 760, margin = 24;
  const double height = std::clamp(width * e.height() / e.width(), 320.0, 760.0);
  const map_frame to_px(e, width, height, margin);
  std::string svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"map\" class=\"map\" width=\"" + fixed(width, 0) + "\" height=\"" + fixed(height, 0) +
                    "\" viewBox=\"0 0 " + fixed(width, 0) + " " + fixed(height, 0) + "\" role=\"img\">\n<title>Word sites and words</title>\n";
  svg += "<rect class=\"sea\" width=\"" + fixed(width, 0) + "\" height=\"" + fixed(height, 0) + "\"/>\n<g class=\"sites\">\n";
  for (const auto& s : c.sites)
    svg += "<path data-cluster=\"" + std::to_string(s.id) + "\" fill=\"" + io::id_colour(s.id) + "\" d=\"" + path_data(s.shape, to_px) + "\"/>\n";
  svg += "</g>\n<g class=\"words\">\n";
  for (const auto& w : c.word_places)
    svg += "<path data-word=\"" + std::to_string(w.id) + "\" fill=\"" + io::id_colour(w.id) + "\" d=\"" + path_data(w.shape, to_px) + "\"/>\n";
  svg += "</g>\n";
  svg += scale_bar(to_px.scale, width, margin, height - margin / 2);
  const double nx = width - margin - 8;
  svg += "<g class=\"north\"><path d=\"M" + fixed(nx, 1) + " " + fixed(margin, 1) + "L" + fixed(nx + 7, 1) + " " + fixed(margin + 20, 1) + "L" + fixed(nx, 1) + " " +
         fixed(margin + 15, 1) + "L" + fixed(nx - 7, 1) + " " + fixed(margin + 20, 1) + "Z\"/><text x=\"" + fixed(nx, 1) + "\" y=\"" + fixed(margin + 34, 1) +
         "\" text-anchor=\"middle\">N</text></g>\n";
  return svg + "</svg>\n";
}

std::string svg_thumbnail(const word_sketch& w) {
  extent e;
  e.add(w.parcel);
  for (const auto& b : w.buildings) e.add(b);
  if (e.empty()) return "";
  constexpr double size = 150, margin = 10, bar_room = 16;
  const map_frame to_px(e, size, size - bar_room, margin);
  std::string svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"word\" width=\"150\" height=\"150\" viewBox=\"0 0 150 150\" role=\"img\"><title>word " +
                    std::to_string(w.word_id) + "</title>";
  svg += "<path class=\"parcel\" fill=\"" + io::id_colour(w.word_id) + "\" d=\"" + path_data(w.parcel, to_px) + "\"/>";
  for (const auto& b : w.buildings) svg += "<path class=\"building\" d=\"" + path_data(b, to_px) + "\"/>";
  svg += scale_bar(to_px.scale, size * 1.4, 6, size - 4);
  return svg + "</svg>";
}

const std::string* value_of(const content& c, const std::string& key) {
  for (const auto& m : c.metrics)
    if (m.key == key) return &m.value;
  return nullptr;
}

double number_of(const content& c, const std::string& key) {
  const std::string* text = value_of(c, key);
  if (text == nullptr) return NAN;
  double v = NAN;
  std::from_chars(text->data(), text->data() + text->size(), v);
  return v;
}

// The imagery section: the figures, then each picture's three windows side by side, enlarged
// with their pixels kept square (image-rendering: pixelated) so the reader sees them.
std::string image_html(const image_section& image) {
  std::string out = "<h2>The imagery rebuilt from the words</h2>\n<p>Each word's orthophoto patch is kept once; every structure's "
                    "pixels are then rebuilt from its word's, turned and moved as its outline is. How close they come to the original, "
                    "over the structures' footprints:</p>\n<table class=\"facts image-figures\">\n";
  for (const auto& [label, text] : image.figures) out += "<tr><th>" + markup_escaped(label) + "</th><td>" + markup_escaped(text) + "</td></tr>\n";
  out += "</table>\n<p>The original, the rebuilt and their difference (" + markup_escaped(image.difference_scale) +
         "), for the largest structures rebuilt from another structure's word.</p>\n";
  for (const auto& p : image.pictures) {
    const int shown = std::max(160, std::min(320, 4 * p.width));
    const std::string size = " width=\"" + std::to_string(shown) + "\" height=\"" + std::to_string(shown * p.height / std::max(p.width, 1)) + "\"";
    out += "<figure class=\"rebuilt\">";
    for (const auto& [src, alt] : {std::pair{&p.original, "original"}, {&p.rebuilt, "rebuilt"}, {&p.difference, "difference"}})
      out += "<img src=\"" + *src + "\" alt=\"" + alt + "\"" + size + ">";
    out += "<figcaption>" + markup_escaped(p.caption) + "</figcaption></figure>\n";
  }
  return out;
}

const char* style_sheet = R"css(
body { font: 14px/1.45 "DejaVu Sans", "Liberation Sans", Arial, sans-serif; color: #222; margin: 24px auto; max-width: 1200px; padding: 0 16px; background: #fff; }
h1 { font-size: 24px; margin: 0 0 4px; } h2 { font-size: 18px; margin: 28px 0 8px; border-bottom: 1px solid #ddd; padding-bottom: 4px; }
p.lead { color: #555; margin: 0 0 16px; }
.cards { display: flex; flex-wrap: wrap; gap: 10px; }
.card { border: 1px solid #ddd; border-radius: 6px; padding: 8px 12px; min-width: 120px; background: #fafafa; }
.card .value { font-size: 22px; font-weight: bold; } .card .name { color: #555; font-size: 12px; }
.card { max-width: 260px; } .card .hint { color: #666; font-size: 11px; margin-top: 4px; }
p.explain { max-width: 900px; } .notes { font-size: 12px; color: #555; margin-top: 32px; border-top: 1px solid #ddd; }
table { border-collapse: collapse; } td, th { padding: 2px 10px 2px 0; text-align: left; vertical-align: top; }
th { font-weight: normal; color: #555; } td.number { text-align: right; font-variant-numeric: tabular-nums; }
.charts { display: flex; flex-wrap: wrap; gap: 16px; }
.tables { display: flex; flex-wrap: wrap; gap: 0 48px; } .tables section { flex: 1 1 420px; }
svg text { font: 11px "DejaVu Sans", "Liberation Sans", Arial, sans-serif; fill: #333; }
svg .chart-title { font-size: 13px; font-weight: bold; }
svg .grid { stroke: #e5e5e5; } svg .frame { fill: none; stroke: #999; }
svg .series { fill: none; stroke-width: 1.8; } svg .marker { stroke: #555; stroke-dasharray: 4 3; }
svg.map .sea { fill: #f4f4f0; } svg.map .sites path { fill-opacity: 0.3; stroke: #3f007d; stroke-width: 1.2; }
svg.map .words path { stroke: #000; stroke-width: 0.6; }
svg .scale-bar path { fill: none; stroke: #000; stroke-width: 1.5; } svg .north path { fill: #000; }
.words-grid { display: flex; flex-wrap: wrap; gap: 10px; }
figure { margin: 0; border: 1px solid #ddd; border-radius: 6px; padding: 4px; width: 152px; }
figcaption { font-size: 11px; color: #333; } svg.word .parcel { fill-opacity: 0.55; stroke: #000; stroke-width: 0.8; }
svg.word .building { fill: #636363; stroke: #252525; stroke-width: 0.6; }
figure.rebuilt { width: auto; display: inline-block; vertical-align: top; margin: 0 10px 10px 0; }
figure.rebuilt img { image-rendering: pixelated; margin-right: 4px; background: #000; }
)css";

}  // namespace

namespace {

// The headline figures, each with what it means for someone who plans a city rather than
// reads the paper; then every metric of the run table, and what was run on what.
std::string summary_html(const content& c, const std::string& unit) {
  std::string out;
  struct card {
    const char* key;
    const char* name;
    std::string suffix;
    double factor;
    const char* hint;
  };
  const card cards[] = {
      {"metric.structures", "structures", "", 1, "The parcels read, each with the buildings standing on it."},
      {"metric.words", "words", "", 1,
       "Real parcels kept as models: every structure is one of them, turned and moved into place."},
      {"metric.words_per_structure", "words per structure", " %", 100,
       "Models needed per structure: the lower, the more the city repeats the same plots."},
      {"metric.error.mean", "mean error", unit, 1, "How far a copied outline lies from the real one, on average."},
      {"metric.error.max", "largest error", unit, 1, "The same at worst; never more than the error bound."},
      {"metric.iou.area_weighted_mean", "area-weighted IoU", "", 1,
       "How much each copy overlaps its real parcel (1 = exactly), larger parcels counting more."},
      {"metric.word_sites.count", "word sites", "", 1, "Compact places holding the models: where to survey."},
      {"metric.geometry_bytes.ratio", "geometry kept", " %", 100,
       "Size of the models plus each structure's placement, against all the outlines: under 100 % the "
       "dictionary is the smaller; over 100 % when most structures are models of their own."}};
  out += "<h2>Summary</h2>\n<div class=\"cards\">\n";
  for (const auto& k : cards) {
    const double v = number_of(c, k.key);
    if (!std::isfinite(v)) continue;
    out += "<div class=\"card\" data-key=\"" + std::string(k.key) + "\"><div class=\"value\">" + figure(v * k.factor) + markup_escaped(k.suffix) +
           "</div><div class=\"name\">" + k.name + "</div><div class=\"hint\">" + k.hint + "</div></div>\n";
  }
  out += "</div>\n<div class=\"tables\">\n<section>\n<h2>Metrics</h2>\n<table class=\"metrics\">\n";
  for (const auto& m : c.metrics) {
    double v = NAN;
    const auto parsed = std::from_chars(m.value.data(), m.value.data() + m.value.size(), v);
    const bool numeric = parsed.ec == std::errc() && parsed.ptr == m.value.data() + m.value.size();
    out += "<tr data-key=\"" + markup_escaped(m.key) + "\" data-value=\"" + markup_escaped(m.value) + "\"><th>" + markup_escaped(m.label) + "</th><td" +
           (numeric ? " class=\"number\">" + figure(v) : ">" + markup_escaped(m.value)) + "</td></tr>\n";
  }
  out += "</table>\n</section>\n<section>\n<h2>Run</h2>\n<table class=\"facts\">\n";
  for (const auto& [label, text] : c.facts) out += "<tr><th>" + markup_escaped(label) + "</th><td>" + markup_escaped(text) + "</td></tr>\n";
  out += "</table>\n</section>\n</div>\n";
  return out;
}

// Words against error: the queue's merges in order, each needing the largest error so far;
// the local search then retires words at the same error.
chart words_chart(const content& c, const std::string& unit) {
  chart words{"words-vs-error", "Words against error", "error bound reached" + (unit.empty() ? std::string(" (relative)") : " (" + c.error_unit + ")"), "words", {}, c.eps, "\xCE\xB5 = " + figure(c.eps) + unit, std::nullopt};
  series staircase{"after each merge", "#2c7bb6", {{0, static_cast<double>(c.structures)}}, false};
  series retired{"after the local search", "#d7191c", {}, true};
  double reached = 0;
  for (const auto& s : c.steps) {
    if (s.kind == "merge") {
      const double before = staircase.points.back().y;
      reached = std::max(reached, s.cost);
      staircase.points.push_back({reached, before});
      staircase.points.push_back({reached, static_cast<double>(s.words)});
    } else if (s.kind == "retire") {
      retired.points.push_back({reached, static_cast<double>(s.words)});
    }
  }
  series tree{"class tree cut at each \xCE\xB5 (cut)", "#1a9641", {{0, static_cast<double>(c.structures)}}, false, true};
  for (const auto& p : c.words_at_level) {
    tree.points.push_back({p.x, tree.points.back().y});
    tree.points.push_back(p);
  }
  words.lines = {staircase, tree, retired};
  // A city of many alike structures drops from N to a few words: a log axis shows the end.
  words.log_y = c.words > 0 && static_cast<double>(c.structures) / static_cast<double>(c.words) > 20;
  if (words.log_y) words.y_label = "words (log)";
  return words;
}

// Benefit and cost of both kinds of step (the paper's Fig. 8, cited in the notes), each
// normalised by its largest value so they share one axis, after words against error.
std::string steps_html(const content& c, const std::string& unit) {
  const chart words = words_chart(c, unit);
  auto normalised = [](std::vector<point> points) {
    double top = 0;
    for (const auto& p : points) top = std::max(top, p.y);
    if (top > 0)
      for (auto& p : points) p.y /= top;
    return std::make_pair(points, top);
  };
  std::vector<point> instancing, clustering, threshold, site_radius, merge_costs, join_costs;
  double reached = 0;
  for (const auto& s : c.steps) {
    const auto x = static_cast<double>(s.step);
    instancing.push_back({x, s.instancing_benefit});
    clustering.push_back({x, s.clustering_benefit});
    if (s.kind == "merge") {
      reached = std::max(reached, s.cost);
      merge_costs.push_back({x, s.cost});
    }
    if (s.kind == "join") join_costs.push_back({x, s.cost});
    threshold.push_back({x, reached});
    site_radius.push_back({x, s.mean_site_radius_m});
  }
  const auto [instancing_n, instancing_top] = normalised(instancing);
  const auto [clustering_n, clustering_top] = normalised(clustering);
  chart benefit{"benefit", "What each step gains [1]", "step", "benefit / its largest", {}, std::nullopt, "", 1.0};
  benefit.lines = {{"instancing: structures per word (max " + figure(instancing_top) + ")", "#2c7bb6", instancing_n, false},
                   {"clustering: served per site (max " + figure(clustering_top) + ")", "#d7191c", clustering_n, false}};
  const auto [threshold_n, threshold_top] = normalised(threshold);
  const auto [radius_n, radius_top] = normalised(site_radius);
  const auto [merge_n, merge_top] = normalised(merge_costs);
  const auto [join_n, join_top] = normalised(join_costs);
  chart cost{"cost", "What each step costs [1]", "step", "cost / its largest", {}, std::nullopt, "", 1.0};
  cost.lines = {{"merge: error reached (max " + figure(threshold_top) + unit + ")", "#2c7bb6", threshold_n, false},
                {"join: mean site radius (max " + figure(radius_top) + " m)", "#d7191c", radius_n, false},
                {"each merge's error (max " + figure(merge_top) + unit + ")", "#74add1", merge_n, true},
                {"each join's radius (max " + figure(join_top) + " m)", "#f4a582", join_n, true}};
  return "<h2>How the dictionary was found</h2>\n<p class=\"explain\">The dictionary is found step by step. A "
         "<em>merge</em> lets two groups of alike structures share one model, which raises the error "
         "a little; a <em>join</em> puts two neighbouring word sites together, which makes the places to "
         "survey fewer but larger. <em>Words against error</em> is the price of a smaller dictionary: "
         "where the curve falls steeply, accepting a slightly larger error saves many models. "
         "<em>What each step gains</em> shows the structures each model serves and the structures "
         "each site serves; <em>what each step costs</em> shows the error reached and the size of "
         "the sites. Each curve is drawn against its own largest value, given in its legend.</p>\n"
         "<div class=\"charts\">\n" +
         svg_chart(words) + svg_chart(benefit) + svg_chart(cost) + "</div>\n";
}

// The words one by one, the most used first.
std::string words_html(const content& c, const std::string& unit) {
  std::string out;
  out += "<h2>The words</h2>\n<p>";
  out += c.thumbnails.size() < static_cast<std::size_t>(c.words)
             ? "The " + std::to_string(c.thumbnails.size()) + " most used of the " + std::to_string(c.words) + " words"
             : "All " + std::to_string(c.words) + " words";
  out += ", each in its own metres (scale bar) with its buildings, by the number of structures it instantiates.</p>\n<div class=\"words-grid\">\n";
  for (const auto& w : c.thumbnails)
    out += "<figure data-word=\"" + std::to_string(w.word_id) + "\" data-members=\"" + std::to_string(w.members) + "\">" + svg_thumbnail(w) +
           "<figcaption>word " + std::to_string(w.word_id) + ": " + std::to_string(w.members) + (w.members == 1 ? " member" : " members") +
           "<br>error max " + figure(w.max_error) + markup_escaped(unit) + ", mean " + figure(w.mean_error) + markup_escaped(unit) + "<br>" + figure(w.area_m2) +
           " m&#178;</figcaption></figure>\n";
  out += "</div>\n";
  return out;
}

}  // namespace

std::string html(const content& c) {
  const std::string unit = c.error_unit.empty() ? "" : " " + c.error_unit;
  std::string out = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>urbandict report: " + markup_escaped(c.title) +
                    "</title>\n<style>" + style_sheet + "</style>\n</head>\n<body>\n";
  out += "<h1>Urban dictionary: " + markup_escaped(c.title) + "</h1>\n";
  out += "<p class=\"lead\">" + std::to_string(c.words) + " words re-instantiate all " + std::to_string(c.structures) +
         " structures, each within the error bound &#949; = " + figure(c.eps) + markup_escaped(unit) + ".</p>\n";

  out += summary_html(c, unit);
  out += steps_html(c, unit);

  out += "<h2>Where the words stand</h2>\n<p>Word sites (the clusters that hold words, as hulls) and the words' parcels, north up, "
         "in ground metres (an azimuthal equidistant projection about the words' centre). " +
         std::to_string(c.sites.size()) + " sites, " + std::to_string(c.word_places.size()) + " words.</p>\n" + svg_map(c);

  out += words_html(c, unit);
  if (c.image) out += image_html(*c.image);
  out += "<section class=\"notes\">\n<p>[1] The two step charts follow Fig. 8 of the paper this "
         "tool implements, &#8220;Urban Dictionaries: Modeling and Simplifying City Environments&#8221;, "
         "where a merge is an instancing step and a join a clustering step.</p>\n</section>\n</body>\n</html>\n";
  return out;
}

}  // namespace urbandict::report
