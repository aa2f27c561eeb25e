#include "io/qgis_project.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/markup.hpp"
#include "request/schemas.hpp"

namespace urbandict::io {
namespace {

using nlohmann::json;

const json& styles() {
  static const json all = json::parse(request::embedded_schema("styles.json"))["styles"];
  return all;
}

std::string escaped(const std::string& text) { return markup_escaped(text); }

std::string layer_id(const std::string& name) { return name + "_urbandict"; }

// The children of the QML document's <qgis> root (renderer, labels, blending), which a
// project's <maplayer> holds the same way, and whether the QML enables labels.
std::pair<std::string, bool> style_body(const std::string& qml) {
  const std::size_t root = qml.find("<qgis ");
  const std::size_t open = qml.find('>', root), close = qml.rfind("</qgis>");
  if (root == std::string::npos || open == std::string::npos || close == std::string::npos) return {"", false};
  const std::string root_tag = qml.substr(root, open - root);
  return {qml.substr(open + 1, close - open - 1), root_tag.find("labelsEnabled=\"1\"") != std::string::npos};
}

std::uint32_t crc32(const std::string& bytes) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) != 0 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (const unsigned char b : bytes) c = table[(c ^ b) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void put16(std::string& out, std::uint32_t v) {
  out += static_cast<char>(v & 0xFFu);
  out += static_cast<char>((v >> 8) & 0xFFu);
}
void put32(std::string& out, std::uint32_t v) {
  put16(out, v & 0xFFFFu);
  put16(out, v >> 16);
}

}  // namespace

std::vector<layer_relation> layer_relations(const std::vector<std::string>& present) {
  static const json layers = json::parse(request::embedded_schema("layers.json"))["layers"];
  const std::set<std::string> here(present.begin(), present.end());
  std::vector<layer_relation> out;
  for (const auto& [name, layer] : layers.items()) {
    if (!here.count(name)) continue;
    for (const auto& field : layer["fields"])
      if (field.contains("references") && here.count(field["references"].get<std::string>()))
        out.push_back({name, field["name"].get<std::string>(), field["references"].get<std::string>()});
  }
  return out;
}

std::vector<std::string> map_order(const std::vector<std::string>& written) {
  static const json algorithms = json::parse(request::embedded_schema("algorithms.json"))["algorithms"];
  const std::set<std::string> have(written.begin(), written.end());
  std::vector<std::string> best;
  std::size_t best_count = 0;
  for (const auto& algorithm : algorithms) {
    std::vector<std::string> order;
    for (const auto& name : algorithm.value("outputs", json::array()))
      if (have.count(name) && styles().contains(name)) order.push_back(name);
    if (order.size() > best_count) best_count = order.size(), best = order;
  }
  // A styled layer that no algorithm declares goes below the declared ones, in written order.
  for (const auto& name : written)
    if (styles().contains(name) && std::find(best.begin(), best.end(), name) == best.end()) best.push_back(name);
  return best;
}

std::string qgis_project_xml(const std::string& project_name, const std::string& file_name, const std::string& crs_wkt,
                             const std::vector<project_layer>& top_first) {
  const std::string srs = "<spatialrefsys><wkt>" + escaped(crs_wkt) + "</wkt></spatialrefsys>";
  auto source = [&](const std::string& name) { return escaped("./" + file_name + "|layername=" + name); };
  auto visible = [&](const std::string& name) { return styles()[name].value("visible", true); };
  std::string tree, layers;
  std::set<std::string> present;
  for (const auto& l : top_first) {
    present.insert(l.name);
    tree += "   <layer-tree-layer id=\"" + layer_id(l.name) + "\" name=\"" + escaped(l.name) + "\" source=\"" + source(l.name) +
            "\" providerKey=\"ogr\" checked=\"" + (visible(l.name) ? "Qt::Checked" : "Qt::Unchecked") + "\" expanded=\"1\"/>\n";
    const auto [body, labels] = style_body(l.qml);
    layers += "  <maplayer type=\"vector\" labelsEnabled=\"" + std::string(labels ? "1" : "0") + "\">\n   <id>" + layer_id(l.name) +
              "</id>\n   <datasource>" + source(l.name) + "</datasource>\n   <layername>" + escaped(l.name) +
              "</layername>\n   <srs>" + srs + "</srs>\n   <provider encoding=\"UTF-8\">ogr</provider>\n" + body + "\n  </maplayer>\n";
  }
  // QGIS relations (the attribute form of a word lists its instances, a cluster its words).
  std::string relations;
  for (const layer_relation& r : layer_relations(std::vector<std::string>(present.begin(), present.end())))
    relations += "  <relation id=\"" + r.referencing + "_" + r.referenced + "\" name=\"" + r.referencing + " of " + r.referenced +
                 "\" referencingLayer=\"" + layer_id(r.referencing) + "\" referencedLayer=\"" + layer_id(r.referenced) +
                 "\" strength=\"Association\">\n   <fieldRef referencingField=\"" + r.field + "\" referencedField=\"" + r.field +
                 "\"/>\n  </relation>\n";
  return "<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n"
         "<qgis version=\"3.22.16-Bia\u0142owie\u017ca\" projectname=\"" + escaped(project_name) + "\">\n"
         " <homePath path=\"\"/>\n <title>" + escaped(project_name) + "</title>\n"
         " <projectCrs>" + srs + "</projectCrs>\n"
         " <layer-tree-group>\n  <customproperties/>\n  <layer-tree-group name=\"" + escaped(project_name) +
         "\" checked=\"Qt::Checked\" expanded=\"1\">\n   <customproperties/>\n" + tree + "  </layer-tree-group>\n </layer-tree-group>\n"
         " <relations>\n" + relations + " </relations>\n"
         " <projectlayers>\n" + layers + " </projectlayers>\n"
         " <properties>\n  <Paths>\n   <Absolute type=\"bool\">false</Absolute>\n  </Paths>\n </properties>\n</qgis>\n";
}

std::string qgz_bytes(const std::string& project_name, const std::string& qgs) {
  const std::string name = project_name + ".qgs";
  const std::uint32_t crc = crc32(qgs), size = static_cast<std::uint32_t>(qgs.size());
  const std::uint32_t dos_time = 0, dos_date = (0u << 9) | (1u << 5) | 1u;  // 1980-01-01 00:00
  std::string zip;
  // Local file header, the stored bytes, then the central directory and its end record.
  put32(zip, 0x04034b50u); put16(zip, 20); put16(zip, 0x0800u); put16(zip, 0);  // version, UTF-8 name, stored
  put16(zip, dos_time); put16(zip, dos_date); put32(zip, crc); put32(zip, size); put32(zip, size);
  put16(zip, static_cast<std::uint32_t>(name.size())); put16(zip, 0);
  zip += name;
  zip += qgs;
  const auto directory = static_cast<std::uint32_t>(zip.size());
  put32(zip, 0x02014b50u); put16(zip, 20); put16(zip, 20); put16(zip, 0x0800u); put16(zip, 0);
  put16(zip, dos_time); put16(zip, dos_date); put32(zip, crc); put32(zip, size); put32(zip, size);
  put16(zip, static_cast<std::uint32_t>(name.size())); put16(zip, 0); put16(zip, 0); put16(zip, 0); put16(zip, 0);
  put32(zip, 0); put32(zip, 0);  // attributes; the local header at offset 0
  zip += name;
  const auto directory_size = static_cast<std::uint32_t>(zip.size()) - directory;
  put32(zip, 0x06054b50u); put16(zip, 0); put16(zip, 0); put16(zip, 1); put16(zip, 1);
  put32(zip, directory_size); put32(zip, directory); put16(zip, 0);
  return zip;
}

void store_qgis_project(const std::string& path, const std::string& target, const std::string& project_name, const std::string& qgz) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
    const std::string why = db != nullptr ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    throw error(status::output, "cannot add the QGIS project to '" + target + "': " + why);
  }
  static const char hex[] = "0123456789abcdef";
  std::string content;
  content.reserve(qgz.size() * 2);
  for (const unsigned char b : qgz) content += hex[b >> 4], content += hex[b & 15];
  // As QGIS 3.22 creates and fills it; the date is fixed so the bytes are the same run to run.
  const std::string metadata = R"({"last_modified_time": "2000-01-01T00:00:00", "last_modified_user": "urbandict" })";
  sqlite3_stmt* insert = nullptr;
  const bool ok =
      sqlite3_exec(db, "CREATE TABLE IF NOT EXISTS qgis_projects(name TEXT PRIMARY KEY, metadata BLOB, content BLOB)", nullptr, nullptr, nullptr) == SQLITE_OK &&
      sqlite3_prepare_v2(db, "INSERT OR REPLACE INTO qgis_projects VALUES (?, ?, ?)", -1, &insert, nullptr) == SQLITE_OK &&
      sqlite3_bind_text(insert, 1, project_name.c_str(), -1, SQLITE_TRANSIENT) == SQLITE_OK &&
      sqlite3_bind_text(insert, 2, metadata.c_str(), -1, SQLITE_TRANSIENT) == SQLITE_OK &&
      sqlite3_bind_text(insert, 3, content.c_str(), static_cast<int>(content.size()), SQLITE_TRANSIENT) == SQLITE_OK &&
      sqlite3_step(insert) == SQLITE_DONE;
  const std::string why = ok ? "" : sqlite3_errmsg(db);
  sqlite3_finalize(insert);
  if (sqlite3_close(db) != SQLITE_OK && ok) throw error(status::output, "cannot close '" + target + "' after adding the QGIS project");
  if (!ok) throw error(status::output, "cannot add the QGIS project to '" + target + "': " + why);
}

void store_map_project(const std::string& path, const std::string& target, const std::string& crs_wkt,
                       const std::vector<std::string>& written, const std::map<std::string, std::string>& qml_by_layer) {
  std::vector<project_layer> top_first;
  for (const auto& name : map_order(written))
    if (const auto style = qml_by_layer.find(name); style != qml_by_layer.end()) top_first.push_back({name, style->second});
  if (top_first.empty()) return;
  const std::filesystem::path file(target);
  const std::string project = file.stem().string();
  store_qgis_project(path, target, project, qgz_bytes(project, qgis_project_xml(project, file.filename().string(), crs_wkt, top_first)));
}

}  // namespace urbandict::io
