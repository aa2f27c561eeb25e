// Fuzz target: a command that reads a result (cut, export, report, synthesize), through the C
// ABI, on a real result the bytes change as a careless tool or a broken disk could.
//
// The result: a build of the Tenerife sample with its buildings, made once per process, its
// triggers dropped (they call GDAL's SQL functions, which plain SQLite does not have) so that a
// geometry can be changed too. Bytes: [command][edit]..., at most 8 edits of 5 bytes and a value:
//   command  bits 0-1: 0 cut at eps 0.1 + bits 2-7 / 8 m; 1 export to gpkg, geojson, csv,
//            shapefile, cityjson or glb (bits 2-4, mod 6), all layers with bit 5; 2 report to
//            HTML; 3 synthesize the sample's parcels at the result's eps
//   edit     [table][row][column][kind][n][n bytes]: table, row and column (any column, fid and
//            geometry included) counted modulo what there is, in a fixed order; kind mod 8:
//            0 NULL, 1 an integer (the n bytes, little-endian), 2 a real (8 bytes, so NaN and
//            infinities too), 3 text (any bytes, UTF-8 or not), 4 a blob, 5 the row deleted,
//            6 a whole table emptied, 7 one of 0, -1, 1e308, -1e-300, 2^63 (by the first byte)
// Promises: the changed result is never modified by the command; the command succeeds, or is
// refused as an input's or the request's fault (never an internal error) with a non-empty UTF-8
// message and no output left; a success leaves only its output.
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>

#include <sqlite3.h>

#include "core/utf8.hpp"
#include "fuzz_targets.hpp"
#include "run_support.hpp"
#include "urbandict.h"

namespace urbandict::fuzz {
namespace {

namespace fs = std::filesystem;
constexpr std::size_t max_edits = 8;

struct sqlite_closer {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct statement_closer {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using statement = std::unique_ptr<sqlite3_stmt, statement_closer>;

statement prepare(sqlite3* db, const std::string& sql) {
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) return statement(nullptr);
  return statement(s);
}

std::string quoted(const std::string& name) {
  std::string q = "\"";
  for (const char c : name) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string sample(const char* name) { return std::string(URBANDICT_SAMPLE_DATA) + "/" + name; }

// The result every input starts from, built once.
const std::string& base_result() {
  static scratch_directory dir;
  static const std::string path = [] {
    const std::string out = dir.path + "/result.gpkg";
    const run_outcome built = run({{"algorithm", "build"},
                                   {"parameters", {{"parcels", sample("tenerife.gpkg")}, {"parcels_layer", "parcels"},
                                                   {"buildings", sample("tenerife.gpkg")}, {"buildings_layer", "buildings"},
                                                   {"floors_field", "floors"}, {"eps", 1.5}, {"angles", 32}, {"output", out}}}});
    require(built.status == UD_OK, "the base result cannot be built: " + built.message);
    sqlite3* raw = nullptr;
    require(sqlite3_open(out.c_str(), &raw) == SQLITE_OK, "cannot open " + out);
    std::unique_ptr<sqlite3, sqlite_closer> db(raw);
    std::vector<std::string> triggers;
    for (statement s = prepare(db.get(), "SELECT name FROM sqlite_master WHERE type = 'trigger' ORDER BY name"); s && sqlite3_step(s.get()) == SQLITE_ROW;)
      triggers.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(s.get(), 0)));
    for (const auto& t : triggers) require(sqlite3_exec(db.get(), ("DROP TRIGGER " + quoted(t)).c_str(), nullptr, nullptr, nullptr) == SQLITE_OK, "cannot drop " + t);
    return out;
  }();
  return path;
}

// Applies the edits of the bytes from `at` to the GeoPackage at `path`. An edit SQLite refuses
// (a constraint, a virtual table's rule) is skipped: the file is then as SQLite keeps it.
void apply_edits(const std::string& path, const std::uint8_t* data, std::size_t size, std::size_t at) {
  sqlite3* raw = nullptr;
  require(sqlite3_open(path.c_str(), &raw) == SQLITE_OK, "cannot open " + path);
  std::unique_ptr<sqlite3, sqlite_closer> db(raw);
  std::vector<std::string> tables;
  for (statement s = prepare(db.get(), "SELECT name FROM sqlite_master WHERE type = 'table' AND sql NOT LIKE 'CREATE VIRTUAL%' ORDER BY name");
       s && sqlite3_step(s.get()) == SQLITE_ROW;)
    tables.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(s.get(), 0)));
  require(!tables.empty(), "the result has no tables");
  for (std::size_t edit = 0; edit < max_edits && at + 5 <= size; ++edit) {
    const std::string table = tables[data[at] % tables.size()];
    std::vector<std::string> columns;
    for (statement s = prepare(db.get(), "PRAGMA table_info(" + quoted(table) + ")"); s && sqlite3_step(s.get()) == SQLITE_ROW;)
      columns.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(s.get(), 1)));
    const unsigned row_pick = data[at + 1], column_pick = data[at + 2], kind = data[at + 3] % 8;
    const std::size_t n = std::min<std::size_t>(data[at + 4], size - (at + 5));
    const std::uint8_t* value = data + at + 5;
    at += 5 + n;
    if (columns.empty()) continue;
    const std::string column = columns[column_pick % columns.size()];
    std::int64_t count = 0;
    if (statement s = prepare(db.get(), "SELECT count(*) FROM " + quoted(table)); s && sqlite3_step(s.get()) == SQLITE_ROW) count = sqlite3_column_int64(s.get(), 0);
    if (kind == 6) {
      sqlite3_exec(db.get(), ("DELETE FROM " + quoted(table)).c_str(), nullptr, nullptr, nullptr);
      continue;
    }
    if (count == 0) continue;
    const std::string row = "(SELECT rowid FROM " + quoted(table) + " ORDER BY rowid LIMIT 1 OFFSET " + std::to_string(row_pick % count) + ")";
    if (kind == 5) {
      sqlite3_exec(db.get(), ("DELETE FROM " + quoted(table) + " WHERE rowid = " + row).c_str(), nullptr, nullptr, nullptr);
      continue;
    }
    statement update = prepare(db.get(), "UPDATE " + quoted(table) + " SET " + quoted(column) + " = ?1 WHERE rowid = " + row);
    if (!update) continue;
    switch (kind) {
      case 0: sqlite3_bind_null(update.get(), 1); break;
      case 1: {
        std::uint64_t v = 0;
        for (std::size_t i = 0; i < std::min<std::size_t>(n, 8); ++i) v |= static_cast<std::uint64_t>(value[i]) << (8 * i);
        sqlite3_bind_int64(update.get(), 1, static_cast<sqlite3_int64>(v));
        break;
      }
      case 2: {
        std::uint8_t b[8] = {0};
        std::memcpy(b, value, std::min<std::size_t>(n, 8));
        double v = 0;
        std::memcpy(&v, b, 8);
        sqlite3_bind_double(update.get(), 1, v);
        break;
      }
      case 3: sqlite3_bind_text(update.get(), 1, reinterpret_cast<const char*>(value), static_cast<int>(n), SQLITE_TRANSIENT); break;
      case 4: sqlite3_bind_blob(update.get(), 1, value, static_cast<int>(n), SQLITE_TRANSIENT); break;
      default: {
        static const double odd[] = {0.0, -1.0, 1e308, -1e-300, 9223372036854775808.0};
        sqlite3_bind_double(update.get(), 1, odd[(n > 0 ? value[0] : 0) % 5]);
        break;
      }
    }
    sqlite3_step(update.get());
  }
}

}  // namespace

void result_input(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return;
  const std::string& base = base_result();
  scratch_directory dir;
  const std::string result = dir.path + "/result.gpkg";
  fs::copy_file(base, result);
  apply_edits(result, data, size, 1);
  const std::string result_before = file_bytes(result);
  const std::vector<std::string> before = names_in(dir.path);

  const unsigned command = data[0] & 3;
  nlohmann::json request;
  std::string output;
  if (command == 0) {
    output = dir.path + "/cut.gpkg";
    request = {{"algorithm", "cut"}, {"parameters", {{"result", result}, {"eps", 0.1 + (data[0] >> 2) / 8.0}, {"output", output}}}};
  } else if (command == 1) {
    static const char* formats[] = {"gpkg", "geojson", "csv", "shapefile", "cityjson", "glb"};
    static const char* extensions[] = {".gpkg", ".geojson", ".csv", ".shp", ".city.json", ".glb"};
    const unsigned f = ((data[0] >> 2) & 7) % 6;
    const bool all = (data[0] & 32) != 0 && f >= 1 && f <= 3;
    output = dir.path + (all ? "/layers" : std::string("/export") + extensions[f]);
    request = {{"algorithm", "export"}, {"parameters", {{"result", result}, {"format", formats[f]}, {"export_layers", all ? "all" : "dictionary"},
                                                       {"default_height_m", 9.0}, {"export_output", output}}}};
  } else if (command == 2) {
    output = dir.path + "/report.html";
    request = {{"algorithm", "report"}, {"parameters", {{"result", result}, {"report_html", output}}}};
  } else {
    output = dir.path + "/synthesized.gpkg";
    request = {{"algorithm", "synthesize"},
               {"parameters", {{"result", result}, {"parcels", sample("bubenec.gpkg")}, {"parcels_layer", "plots"}, {"output", output}}}};
  }
  const run_outcome outcome = run(request);
  require(file_bytes(result) == result_before, "the command changed the result it read");
  std::vector<std::string> after = names_in(dir.path);
  if (outcome.status == UD_OK) {
    const std::string name = fs::path(output).filename().string();
    require(std::find(after.begin(), after.end(), name) != after.end(), "a success without its output " + name);
    // Sidecars of the output (a Shapefile's, the .qml styles) are the output's too.
    after.erase(std::remove_if(after.begin(), after.end(), [&](const std::string& f) { return f.rfind(fs::path(output).stem().string(), 0) == 0; }), after.end());
    require(after == before, "the command left files beside its output");
    return;
  }
  // A cut above the result's eps is refused as the request's fault, which only the result can tell.
  require(outcome.status == UD_INPUT_OPEN || outcome.status == UD_INPUT_INVALID || outcome.status == UD_BAD_REQUEST,
          "status " + std::to_string(outcome.status) + " (not an input's fault): " + outcome.message);
  require(!outcome.message.empty() && is_utf8(outcome.message), "a bad error message: " + outcome.message);
  require(after == before, "a failed command left files behind");
}

}  // namespace urbandict::fuzz
