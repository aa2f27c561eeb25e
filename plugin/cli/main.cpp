// urbandict: the command-line tool. A thin client of the C ABI (urbandict.h): its subcommands
// and options are built from ud_algorithms_json(), so a parameter declared in
// schemas/v1/algorithms.json appears here, with its help, without being written again.
//
// Exit status: 0 success, 1 the run failed, 2 a bad command line or request.
#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "core/utf8.hpp"  // header-only: the engine's one UTF-8 check, nothing linked
#include "urbandict.h"

namespace {

using nlohmann::json;

constexpr int exit_failed = 1;
constexpr int exit_usage = 2;

// Ctrl-C and SIGTERM ask the run to stop, so it removes its temporary output and returns;
// ud_cancel only stores an atomic flag, which a signal handler may do.
std::atomic<ud_context*> running_context{nullptr};

extern "C" void on_interrupt(int) {
  if (ud_context* ctx = running_context.load()) ud_cancel(ctx);
}

struct context_closer {
  void operator()(ud_context* ctx) const noexcept { ud_context_free(ctx); }
};

// GDAL's terminal progress: 0...10...20...30...40...50...60...70...80...90...100 - done.
// `printed` counts the 40 ticks written so far; -1 before the leading "0".
int print_progress(double complete, const char*, void* user_data) {
  int& printed = *static_cast<int*>(user_data);
  if (printed < 0) {
    std::fputc('0', stderr);
    printed = 0;
  }
  const int reached = static_cast<int>(std::floor(complete * 40.0 + 1e-9));
  for (; printed < reached && printed < 40; ++printed) {
    const int step = printed + 1;
    if (step % 4 == 0) std::fprintf(stderr, "%d", step / 4 * 10);
    else std::fputc('.', stderr);
  }
  if (complete >= 1.0 && printed == 40) {
    std::fputs(" - done.\n", stderr);
    ++printed;
  }
  std::fflush(stderr);
  return 1;
}

std::string figure(double v, int precision = 1) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(precision);
  s << v;
  return s.str();
}

std::string describe_crs(const json& crs) {
  std::string text = crs.value("name", "?");
  if (crs.contains("authority") && crs["authority"].is_string()) text += " (" + crs["authority"].get<std::string>() + ")";
  text += ", " + crs.value("kind", "?");
  if (crs.contains("linear_unit") && crs["linear_unit"].is_string()) text += ", unit " + crs["linear_unit"].get<std::string>();
  if (crs.value("assumed", false)) text += ", assumed (the source declares none)";
  return text;
}

void print_vector_input(const char* label, const json& in) {
  std::printf("%-11s%s, layer '%s' (%s)\n", label, in["path"].get<std::string>().c_str(), in["layer"].get<std::string>().c_str(),
              in["driver"].get<std::string>().c_str());
  std::printf("%-11sCRS %s\n", "", describe_crs(in["crs"]).c_str());
  std::printf("%-11s%lld features: %lld accepted (%lld repaired), %lld rejected\n", "", in["features"].get<long long>(),
              in["accepted"].get<long long>(), in.value("repaired", 0LL), in["rejected"].get<long long>());
  if (in.contains("height"))
    std::printf("%-11s%s field '%s': %lld with a value, %lld missing\n", "", in["height"]["kind"].get<std::string>().c_str(),
                in["height"]["field"].get<std::string>().c_str(), in["height"]["with_value"].get<long long>(),
                in["height"]["missing"].get<long long>());
  if (in.contains("on_no_parcel") && in["on_no_parcel"].get<long long>() > 0)
    std::printf("%-11s%lld buildings lie on no parcel (listed in rejected)\n", "", in["on_no_parcel"].get<long long>());
}

// The report algorithm reads a result, not parcels: its figures and the file written.
void print_report_summary(const json& report) {
  const json& h = report["report"];
  std::printf("%-11s%s: %lld structures, %lld words, %lld word sites\n", "result", report["inputs"]["result"]["path"].get<std::string>().c_str(),
              h["structures"].get<long long>(), h["words"].get<long long>(), h["word_sites"].get<long long>());
  for (const auto& w : report.value("warnings", json::array())) std::printf("%-11s%s\n", "warning", w.get<std::string>().c_str());
  std::printf("%-11s%s (%lld bytes): %lld metrics, %lld steps plotted, %lld words pictured\n", "report", h["path"].get<std::string>().c_str(),
              h["bytes"].get<long long>(), h["metrics"].get<long long>(), h["steps"].get<long long>(), h["thumbnails"].get<long long>());
}

// A dictionary's metrics.
void print_dictionary(const json& d) {
  const std::string unit = d["units"] == "relative" ? "" : " m";
  std::printf("%-11s%lld words for %lld structures (%s %%), every one within eps %s%s (%s)\n", "dictionary", d["words"].get<long long>(),
              d["structures"].get<long long>(), figure(100.0 * d["words_per_structure"].get<double>()).c_str(),
              figure(d["eps"].get<double>()).c_str(), unit.c_str(), d["norm"].get<std::string>().c_str());
  std::printf("%-11smean %s%s, max %s%s; area-weighted IoU %s (min %s); Hausdorff mean %s m, max %s m\n", "error",
              figure(d["error"]["mean"].get<double>(), 3).c_str(), unit.c_str(), figure(d["error"]["max"].get<double>(), 3).c_str(), unit.c_str(),
              figure(d["iou"]["area_weighted_mean"].get<double>(), 3).c_str(), figure(d["iou"]["min"].get<double>(), 3).c_str(),
              figure(d["hausdorff_m"]["mean"].get<double>(), 3).c_str(), figure(d["hausdorff_m"]["max"].get<double>(), 3).c_str());
  std::printf("%-11s%lld clusters hold the words (mean radius %s m); geometry %lld -> %lld bytes (%s %%)\n", "word sites",
              d["word_sites"]["count"].get<long long>(), figure(d["word_sites"]["mean_radius_m"].get<double>()).c_str(),
              d["geometry_bytes"]["before"].get<long long>(), d["geometry_bytes"]["after"].get<long long>(),
              figure(100.0 * d["geometry_bytes"]["ratio"].get<double>()).c_str());
}

// Where a result went: its output file and its HTML report.
void print_outputs(const json& report) {
  if (report.contains("output")) {
    const json& o = report["output"];
    std::printf("%-11s%s (%s):", "output", o["path"].get<std::string>().c_str(), o["driver"].get<std::string>().c_str());
    for (const auto& l : o["layers"]) std::printf(" %s %lld", l["name"].get<std::string>().c_str(), l["features"].get<long long>());
    std::printf("\n");
  }
  if (report.contains("report"))
    std::printf("%-11s%s (%lld bytes)\n", "report", report["report"]["path"].get<std::string>().c_str(), report["report"]["bytes"].get<long long>());
}

// A distributed build's plan or partition step: what it planned or built, and where.
void print_partition_step(const json& report) {
  const json& p = report["partitions"];
  std::printf("%-11s%zu partitions of", "plan", p["count"].get<std::size_t>());
  for (const auto& n : p["size"]) std::printf(" %lld", n.get<long long>());
  std::printf(" features\n");
  if (!report.contains("partition")) return;
  const json& one = report["partition"];
  std::printf("%-11s%lld: %lld structures, %lld words, %lld candidate words, in %s\n", "partition", one["index"].get<long long>(),
              one["structures"].get<long long>(), one["words"].get<long long>(), one["candidate_words"].get<long long>(),
              one["file"].get<std::string>().c_str());
}

void print_summary(const json& report) {
  if (report["algorithm"] == "report") return print_report_summary(report);
  if (report.contains("partitions") && !report.contains("output")) return print_partition_step(report);
  const json& inputs = report["inputs"];
  if (inputs.contains("parcels")) print_vector_input("parcels", inputs["parcels"]);
  if (inputs.contains("buildings")) print_vector_input("buildings", inputs["buildings"]);
  if (inputs.contains("raster")) {
    const json& r = inputs["raster"];
    std::printf("%-11s%s (%s), %d x %d px, %d band(s)\n", "raster", r["path"].get<std::string>().c_str(),
                r["driver"].get<std::string>().c_str(), r["width"].get<int>(), r["height"].get<int>(), r["bands"].get<int>());
    std::printf("%-11sCRS %s\n", "", describe_crs(r["crs"]).c_str());
    if (r["pixel_size_m"].is_number()) std::printf("%-11spixel %s m on the ground", "", figure(r["pixel_size_m"].get<double>(), 2).c_str());
    std::printf(", %zu overview(s)", r["overviews"].size());
    for (const auto& o : r["overviews"]) std::printf(" %dx%d", o["width"].get<int>(), o["height"].get<int>());
    std::printf("\n");
    const json& c = r["coverage"];
    if (c["fraction"].is_number())
      std::printf("%-11scovers %lld of %lld structures (%s %%)\n", "", c["covered"].get<long long>(), c["structures"].get<long long>(),
                  figure(100.0 * c["fraction"].get<double>()).c_str());
    else
      std::printf("%-11scoverage unknown: %s\n", "", c.value("note", "no structures").c_str());
  }
  const json& s = report["structures"];
  if (s.contains("joined"))
    std::printf("%-11s%lld: %lld joined from several parcels, %lld with buildings\n", "structures", s["count"].get<long long>(),
                s.value("joined", 0LL), s.value("with_buildings", 0LL));
  else
    std::printf("%-11s%lld\n", "structures", s["count"].get<long long>());
  if (s.contains("area_m2") && s["area_m2"].contains("min")) {
    const json& a = s["area_m2"];
    std::printf("%-11sground area m2: min %s, median %s, mean %s, max %s, total %s\n", "", figure(a["min"]).c_str(),
                figure(a["median"]).c_str(), figure(a["mean"]).c_str(), figure(a["max"]).c_str(), figure(a["total"]).c_str());
  }
  const json& rej = report["rejected"];
  std::printf("%-11s%lld", "rejected", rej["count"].get<long long>());
  std::string sep = ": ";
  for (const auto& [reason, n] : rej["by_reason"].items()) {
    std::printf("%s%s %lld", sep.c_str(), reason.c_str(), n.get<long long>());
    sep = ", ";
  }
  std::printf("\n");
  for (const auto& e : rej.value("examples", json::array()))
    std::printf("%-11s%s fid %lld: %s - %s\n", "", e["source"].get<std::string>().c_str(), e["fid"].get<long long>(),
                e["reason"].get<std::string>().c_str(), e["detail"].get<std::string>().c_str());
  for (const auto& w : report.value("warnings", json::array())) std::printf("%-11s%s\n", "warning", w.get<std::string>().c_str());
  if (report.contains("comparison")) {
    const json& c = report["comparison"];
    const std::string unit = c["units"] == "relative" ? " (relative to the mean radius)" : " m";
    std::printf("%-11sstructure %lld (fid %lld) -> structure %lld (fid %lld)\n", "compare", c["a"]["structure_id"].get<long long>(),
                c["a"]["source_fid"].get<long long>(), c["b"]["structure_id"].get<long long>(), c["b"]["source_fid"].get<long long>());
    std::printf("%-11sdistance %s%s (%s), rotation %s deg counter-clockwise%s\n", "", figure(c["distance"].get<double>(), 3).c_str(),
                unit.c_str(), c["norm"].get<std::string>().c_str(), figure(c["rotation_deg"].get<double>(), 2).c_str(),
                c["mirrored"].get<bool>() ? ", mirrored" : "");
    std::printf("%-11sparcel %s, building %s, height %s, image %s\n", "terms", figure(c["parcel_term"].get<double>(), 3).c_str(),
                figure(c["building_term"].get<double>(), 3).c_str(), figure(c["height_term"].get<double>(), 3).c_str(),
                c["image_term"].is_number() ? figure(c["image_term"].get<double>(), 3).c_str() : "-");
  }
  if (report.contains("neighbours")) {
    const json& n = report["neighbours"];
    const std::string unit = n["units"] == "relative" ? "" : " m";
    std::printf("%-11s%zu nearest of structure %lld (fid %lld) among %lld, %s, %lld exact comparisons\n", "neighbours",
                n["neighbours"].size(), n["query"]["structure_id"].get<long long>(), n["query"]["source_fid"].get<long long>(),
                n["structures"].get<long long>(), n["candidates"].get<std::string>().c_str(), n["compares"].get<long long>());
    for (const auto& e : n["neighbours"])
      std::printf("%-11sstructure %lld (fid %lld): %s%s, rotation %s deg%s\n", "", e["structure_id"].get<long long>(),
                  e["source_fid"].get<long long>(), figure(e["distance"].get<double>(), 3).c_str(), unit.c_str(),
                  figure(e["rotation_deg"].get<double>(), 2).c_str(), e["mirrored"].get<bool>() ? ", mirrored" : "");
  }
  if (report.contains("cut")) {
    const json& c = report["cut"];
    const std::string target = c["words_target"].is_number() ? " (the smallest with at most " + std::to_string(c["words_target"].get<long long>()) + " words)" : "";
    std::printf("%-11s%s cut at eps %s%s from its eps %s: %lld merges of its class tree kept\n", "cut", c["result"].get<std::string>().c_str(),
                figure(c["eps"].get<double>(), 4).c_str(), target.c_str(), figure(c["from_eps"].get<double>(), 4).c_str(),
                c["kept_merges"].get<long long>());
    static const std::map<std::string, std::string> found = {
        {"relative", "relative to the result"}, {"absolute", "its absolute path"}, {"as_recorded", "as the build was given it"}};
    for (const char* role : {"parcels", "buildings", "raster"}) {
      if (!c.contains("inputs") || !c["inputs"].contains(role)) continue;
      const json& input = c["inputs"][role];
      const std::string how = input["found"].get<std::string>();
      std::printf("%-11s%s read from %s (%s)\n", "", role, input["path"].get<std::string>().c_str(), found.count(how) ? found.at(how).c_str() : how.c_str());
    }
  }
  if (report.contains("dictionary")) print_dictionary(report["dictionary"]);
  if (report.contains("partitions") && report.contains("dictionary") && report["dictionary"].contains("partitions"))
    std::printf("%-11s%zu, offering %lld candidate words; %lld structures kept their partition's word\n", "partitions",
                report["partitions"]["count"].get<std::size_t>(), report["dictionary"]["partitions"]["candidate_words"].get<long long>(),
                report["dictionary"]["partitions"]["kept_partition_word"].get<long long>());
  if (report.contains("export") && report["export"].contains("crs")) {
    const json& e = report["export"];
    std::printf("%-11s%lld of %lld structures in 3D (%lld words), in %s: %s\n", "export", e["structures"]["exported"].get<long long>(),
                e["structures"]["in_result"].get<long long>(), e["words"]["exported"].get<long long>(),
                e["crs"]["authority"].get<std::string>().c_str(), e["crs"]["reason"].get<std::string>().c_str());
    std::printf("%-11sskipped: %lld whose word has no buildings, %lld whose word has no height (give --default-height)\n", "",
                e["structures"]["skipped_no_buildings"].get<long long>(), e["structures"]["skipped_no_height"].get<long long>());
    if (e.contains("texture"))
      std::printf("%-11sroofs textured from %s: %lld words' patches in one %lld x %lld texture\n", "", e["texture"]["raster"].get<std::string>().c_str(),
                  e["texture"]["words"].get<long long>(), e["texture"]["width"].get<long long>(), e["texture"]["height"].get<long long>());
  }
  if (report.contains("export") && report["export"].contains("image")) {
    const json& i = report["export"]["image"];
    const json& r = i["rebuilt"];
    const json& b = i["bytes"];
    std::printf("%-11s%lld words' patches at %s m a pixel (%lld off the raster); atlas %lld bytes against %lld of the original over the footprints",
                "image", i["words"].get<long long>(), figure(i["pixel_m"].get<double>(), 3).c_str(), i["words_off_raster"].get<long long>(),
                b["atlas"].get<long long>(), b["original_over_footprints"].get<long long>());
    if (b["atlas_share"].is_number()) std::printf(" (%s %%)", figure(100 * b["atlas_share"].get<double>(), 1).c_str());
    std::printf("\n%-11s%lld footprint pixels of %lld instances", "rebuilt", r["pixels"].get<long long>(), r["instances"].get<long long>());
    if (r["psnr_db"].is_number()) std::printf(": PSNR %s dB, SSIM %s against the original", figure(r["psnr_db"].get<double>(), 1).c_str(), figure(r["ssim"].get<double>(), 3).c_str());
    std::printf("\n");
  }
  if (report.contains("synthesis")) {
    const json& y = report["synthesis"];
    const std::string unit = y["units"] == "relative" ? "" : " m";
    std::printf("%-11s%lld of %lld parcels fitted with %lld of %lld words (eps %s%s, setback %s m), %lld buildings placed\n", "synthesis",
                y["fitted"].get<long long>(), y["parcels"].get<long long>(), y["words_used"].get<long long>(), y["words"].get<long long>(),
                figure(y["eps"].get<double>()).c_str(), unit.c_str(), figure(y["setback_m"].get<double>()).c_str(), y["buildings"].get<long long>());
    std::printf("%-11s%lld", "unfitted", y["unfitted"].get<long long>());
    const char* before_reason = ": ";
    for (const auto& [reason, n] : y["unfitted_by_reason"].items()) {
      std::printf("%s%s %lld", before_reason, reason.c_str(), n.get<long long>());
      before_reason = ", ";
    }
    std::printf("\n%-11smean %s%s, max %s%s; area-weighted IoU %s\n", "error", figure(y["error"]["mean"].get<double>(), 3).c_str(), unit.c_str(),
                figure(y["error"]["max"].get<double>(), 3).c_str(), unit.c_str(), figure(y["iou"]["area_weighted_mean"].get<double>(), 3).c_str());
  }
  print_outputs(report);
  // build with several eps: each result in turn.
  for (const auto& r : report.value("results", json::array())) {
    print_dictionary(r["dictionary"]);
    print_outputs(r);
  }
}

// One subcommand's parameters as given on the command line, kept as text until they are
// turned into the JSON types their schema declares.
struct given_parameters {
  std::map<std::string, std::string> text;
  std::map<std::string, bool> flags;
};

std::string option_help(const json& p) {
  std::string help = p["description"];
  if (p.contains("default")) help += " [default: " + p["default"].dump() + "]";
  std::string range;
  if (p.contains("minimum")) range += ">= " + p["minimum"].dump();
  if (p.contains("exclusiveMinimum")) range += "> " + p["exclusiveMinimum"].dump();
  if (p.contains("maximum")) range += std::string(range.empty() ? "" : ", ") + "<= " + p["maximum"].dump();
  if (!range.empty()) help += " [range: " + range + "]";
  if (p.contains("list_max_items"))
    help += " [or a list, a,b,c: up to " + p["list_max_items"].dump() + " values, one result per value, each named with _eps<value> before its extension]";
  if (p.contains("enum")) {
    std::string choices;
    for (const auto& c : p["enum"]) choices += (choices.empty() ? "" : ", ") + c.get<std::string>();
    help += " [choices: " + choices + "]";
  }
  return help;
}

// Whether text is a plain decimal number: an optional sign, digits with an optional fraction
// (at least one digit in all), and an optional exponent of digits. Nothing else, no spaces.
bool is_plain_decimal(const std::string& text) {
  std::size_t i = 0;
  const auto digits = [&] {
    const std::size_t from = i;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9') ++i;
    return i - from;
  };
  if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
  std::size_t mantissa = digits();
  if (i < text.size() && text[i] == '.') {
    ++i;
    mantissa += digits();
  }
  if (mantissa == 0) return false;
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
    if (digits() == 0) return false;
  }
  return i == text.size();
}

// The JSON value of a parameter given as text, typed by its schema; bad text is a usage error.
// Where the algorithm takes a list of it (build's eps), "0.5,1,2" is the list.
json typed_value(const json& p, const std::string& text) {
  const std::string type = p["type"];
  const std::string option = p["cli"];
  if (p.contains("list_max_items") && text.find(',') != std::string::npos) {
    json values = json::array();
    json one = p;
    one.erase("list_max_items");
    for (std::size_t from = 0;;) {
      const std::size_t comma = text.find(',', from);
      values.push_back(typed_value(one, text.substr(from, comma == std::string::npos ? std::string::npos : comma - from)));
      if (comma == std::string::npos) return values;
      from = comma + 1;
    }
  }
  if (type == "number" || type == "integer") {
    // Plain decimal only, as the docs say: strtod alone would also take "0x10" (16),
    // "inf", "nan" and leading spaces, and a typo would run with a value never meant.
    if (!is_plain_decimal(text)) throw CLI::ValidationError(option, "'" + text + "' is not a number (give a plain decimal, such as 0.5 or 2e3)");
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || end == nullptr || *end != '\0' || !std::isfinite(v))
      throw CLI::ValidationError(option, "'" + text + "' is not a number");
    if (type == "integer") {
      if (v != std::floor(v)) throw CLI::ValidationError(option, "'" + text + "' is not an integer");
      // Digits that fit in 64 bits are taken exactly (a double would round FIDs near 2^63);
      // anything larger stays a number for the schema to refuse by its range.
      errno = 0;
      const long long exact = std::strtoll(text.c_str(), &end, 10);
      if (errno == 0 && *end == '\0') return exact;
      errno = 0;
      const unsigned long long beyond = std::strtoull(text.c_str(), &end, 10);
      if (errno == 0 && *end == '\0' && text[0] != '-') return beyond;
    }
    return v;
  }
  if (!urbandict::is_utf8(text)) throw CLI::ValidationError(option, "the value is not valid UTF-8 (give paths and names in UTF-8)");
  return text;
}

}  // namespace

int main(int argc, char** argv) {
  ud_context* raw = nullptr;
  if (ud_context_new(&raw) != UD_OK) {
    std::fprintf(stderr, "urbandict: error: cannot create a context\n");
    return exit_failed;
  }
  std::unique_ptr<ud_context, context_closer> ctx(raw);
  char* algorithms_text = nullptr;
  if (ud_algorithms_json(ctx.get(), &algorithms_text) != UD_OK) {
    std::fprintf(stderr, "urbandict: error: %s\n", ud_errmsg(ctx.get()));
    return exit_failed;
  }
  const json algorithms = json::parse(algorithms_text);
  ud_free(algorithms_text);

  CLI::App app{"urbandict: discover a small dictionary of real city structures (parcels with their buildings) "
               "from which every parcel is re-instantiated by rotation and translation within an error in metres."};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("urbandict ") + ud_version());
  bool as_json = false;
  bool quiet = false;
  int threads = 0;
  std::map<std::string, given_parameters> given;
  std::map<std::string, CLI::App*> subcommands;
  for (const auto& algorithm : algorithms["algorithms"]) {
    const std::string id = algorithm["id"];
    CLI::App* sub = app.add_subcommand(id, algorithm["description"].get<std::string>());
    subcommands[id] = sub;
    given_parameters& values = given[id];
    for (const auto& p : algorithm["parameters"]) {
      const std::string pid = p["id"];
      std::string names = p["cli"].get<std::string>();
      if (p.contains("cli_short")) names = p["cli_short"].get<std::string>() + "," + names;
      if (p["type"] == "boolean") {
        sub->add_flag(names, values.flags[pid], option_help(p));
      } else {
        CLI::Option* option = sub->add_option(names, values.text[pid], option_help(p));
        if (p["type"] == "number" || p["type"] == "integer") option->type_name(p.contains("list_max_items") ? "NUMBER[,NUMBER...]" : "NUMBER");
        if (p.value("required", false)) option->required();
      }
    }
    sub->add_flag("--json", as_json, "Print the JSON report (schemas/v1/report.schema.json) instead of a summary");
    sub->add_flag("-q,--quiet", quiet, "Do not print progress");
    sub->add_option("--threads", threads, "Use at most this many threads (0: one per hardware thread); the output is the same")
        ->type_name("N")
        ->check(CLI::NonNegativeNumber);
  }

  // CLI11 would answer a mistyped command with "A subcommand is required": name it instead.
  if (argc > 1 && argv[1][0] != '-' && subcommands.count(argv[1]) == 0) {
    std::string known;
    for (const auto& [id, sub] : subcommands) known += (known.empty() ? "" : ", ") + id;
    std::fprintf(stderr, "urbandict: error: '%s' is not a command (the commands: %s; see --help)\n", argv[1], known.c_str());
    return exit_usage;
  }

  std::string chosen;
  json parameters = json::object();
  try {
    app.parse(argc, argv);
    for (const auto& [id, sub] : subcommands)
      if (sub->parsed()) chosen = id;
    for (const auto& algorithm : algorithms["algorithms"]) {
      if (algorithm["id"] != chosen) continue;
      for (const auto& p : algorithm["parameters"]) {
        const std::string pid = p["id"];
        if (p["type"] == "boolean") {
          if (given[chosen].flags[pid]) parameters[pid] = true;
        } else if (subcommands[chosen]->count(p["cli"].get<std::string>()) > 0) {
          parameters[pid] = typed_value(p, given[chosen].text[pid]);
        }
      }
    }
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : exit_usage;
  }

  const std::string request = json({{"algorithm", chosen}, {"parameters", parameters}}).dump();
  int printed = -1;
  char* report_text = nullptr;
  if (ud_set_threads(ctx.get(), threads) != UD_OK) {
    std::fprintf(stderr, "urbandict %s: error: %s\n", chosen.c_str(), ud_errmsg(ctx.get()));
    return exit_usage;
  }
  running_context.store(ctx.get());
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  const int rc = ud_run(ctx.get(), request.c_str(), quiet ? nullptr : &print_progress, &printed, &report_text);
  running_context.store(nullptr);
  if (!quiet && printed >= 0 && printed <= 40) std::fputc('\n', stderr);
  if (rc != UD_OK) {
    std::fprintf(stderr, "urbandict %s: error: %s\n", chosen.c_str(), ud_errmsg(ctx.get()));
    return rc == UD_BAD_REQUEST ? exit_usage : exit_failed;
  }
  const json report = json::parse(report_text);
  ud_free(report_text);
  if (as_json) {
    std::cout << report.dump(2) << "\n";
  } else {
    // The run succeeded and its output is written: a report the summary does not expect (a
    // null where it reads a number) must not turn that into a crash.
    try {
      print_summary(report);
    } catch (const json::exception& e) {
      std::fprintf(stderr, "urbandict %s: warning: the summary cannot be printed (%s); the JSON report follows\n", chosen.c_str(), e.what());
      std::cout << report.dump(2) << "\n";
    }
  }
  return 0;
}
