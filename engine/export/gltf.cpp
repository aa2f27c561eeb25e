#include "export/gltf.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "reconstruct/placement.hpp"

namespace urbandict::exporting {
namespace {

using nlohmann::json;

constexpr int array_buffer = 34962;
constexpr int element_array_buffer = 34963;
constexpr int float_type = 5126;
constexpr int uint_type = 5125;

struct mesh_data {
  std::vector<float> positions;  // glTF axes
  std::vector<float> normals;
  std::vector<std::uint32_t> indices;
  std::vector<float> uvs;        // TEXCOORD_0, empty for an untextured primitive

  // A vertex from export-CRS metres (x east, y north, z up) and its face normal.
  void vertex(double x, double y, double z, double nx, double ny, double nz) {
    positions.insert(positions.end(), {static_cast<float>(x), static_cast<float>(z), static_cast<float>(-y)});
    normals.insert(normals.end(), {static_cast<float>(nx), static_cast<float>(nz), static_cast<float>(-ny)});
  }
  std::uint32_t next() const { return static_cast<std::uint32_t>(positions.size() / 3); }
};

// The triangles of a footprint (GEOS constrained Delaunay), each counter-clockwise from above.
std::vector<std::array<geom::point, 3>> triangles_of(const geom::geos_context& geos, const footprint& f, std::int64_t word_id) {
  geom::local_polygon polygon;
  for (std::size_t r = 0; r < f.rings.size(); ++r) {
    auto ring = f.rings[r];
    ring.push_back(ring.front());
    if (r == 0) polygon.shell = std::move(ring);
    else polygon.holes.push_back(std::move(ring));
  }
  const auto shape = reconstruct::local_geometry(geos, {polygon});
  const auto tin = shape ? geom::own(geos, GEOSConstrainedDelaunayTriangulation_r(geos.handle(), shape.get())) : geom::geometry_ptr(nullptr, {geos.handle()});
  // The footprint comes from the result: one GEOS cannot triangulate is the data's, not a bug.
  if (!tin) throw error(status::input_invalid, "word " + std::to_string(word_id) + ": GEOS cannot triangulate a building's footprint: " + geos.last_error());
  std::vector<std::array<geom::point, 3>> out;
  const int n = GEOSGetNumGeometries_r(geos.handle(), tin.get());
  for (int i = 0; i < n; ++i) {
    const GEOSGeometry* triangle = GEOSGetGeometryN_r(geos.handle(), tin.get(), i);
    const GEOSCoordSequence* seq = GEOSGeom_getCoordSeq_r(geos.handle(), GEOSGetExteriorRing_r(geos.handle(), triangle));
    std::array<geom::point, 3> t;
    for (unsigned k = 0; k < 3; ++k) GEOSCoordSeq_getXY_r(geos.handle(), seq, k, &t[k].x, &t[k].y);
    const double twice_area = (t[1].x - t[0].x) * (t[2].y - t[0].y) - (t[2].x - t[0].x) * (t[1].y - t[0].y);
    if (std::abs(twice_area) < 1e-12) continue;
    if (twice_area < 0) std::swap(t[1], t[2]);
    out.push_back(t);
  }
  return out;
}

// A word's primitives: with a texture, its roofs apart (with UVs) from its floors and walls;
// without, all in `rest`, in the order the untextured file has always had.
struct word_mesh {
  mesh_data roofs;
  mesh_data rest;
};

word_mesh mesh_of(const geom::geos_context& geos, const word_template& word, const roof_texture* texture) {
  word_mesh out;
  const auto to_pixels = texture ? texture->to_pixels.find(word.word_id) : std::map<std::int64_t, similarity2>::const_iterator{};
  const bool textured = texture && to_pixels != texture->to_pixels.end();
  mesh_data& roofs = textured ? out.roofs : out.rest;
  mesh_data& m = out.rest;
  const double h = word.height_m;
  for (const auto& building : word.buildings) {
    for (const auto& t : triangles_of(geos, building, word.word_id)) {
      // Roof, facing up; floor, facing down (the same triangle reversed).
      const auto roof = roofs.next();
      for (const auto& p : t) {
        roofs.vertex(p.x, p.y, h, 0, 0, 1);
        if (!textured) continue;
        const geom::point q = to_pixels->second.apply(p);
        roofs.uvs.insert(roofs.uvs.end(), {static_cast<float>(q.x / texture->width), static_cast<float>(q.y / texture->height)});
      }
      roofs.indices.insert(roofs.indices.end(), {roof, roof + 1, roof + 2});
      const auto floor = m.next();
      for (const auto& p : t) m.vertex(p.x, p.y, 0, 0, 0, -1);
      m.indices.insert(m.indices.end(), {floor, floor + 2, floor + 1});
    }
    // Walls: for edge a -> b with the interior on its left, the outward normal is (ey, -ex).
    for (const auto& ring : building.rings) {
      for (std::size_t i = 0; i < ring.size(); ++i) {
        const auto& a = ring[i];
        const auto& b = ring[(i + 1) % ring.size()];
        const double ex = b.x - a.x, ey = b.y - a.y, length = std::hypot(ex, ey);
        if (length < 1e-9) continue;
        const double nx = ey / length, ny = -ex / length;
        const auto w = m.next();
        m.vertex(a.x, a.y, 0, nx, ny, 0);
        m.vertex(b.x, b.y, 0, nx, ny, 0);
        m.vertex(b.x, b.y, h, nx, ny, 0);
        m.vertex(a.x, a.y, h, nx, ny, 0);
        m.indices.insert(m.indices.end(), {w, w + 1, w + 2, w, w + 2, w + 3});
      }
    }
  }
  return out;
}

// The binary buffer and its views and accessors, built together.
class buffer_builder {
public:
  template <class T>
  int add(const std::vector<T>& values, int component, const char* type, std::size_t count, int target, bool bounds) {
    while (m_bytes.size() % 4 != 0) m_bytes.push_back(0);
    const std::size_t offset = m_bytes.size();
    m_bytes.resize(offset + values.size() * sizeof(T));
    std::memcpy(m_bytes.data() + offset, values.data(), values.size() * sizeof(T));
    json view = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", values.size() * sizeof(T)}};
    if (target != 0) view["target"] = target;
    m_views.push_back(view);
    json accessor = {{"bufferView", m_views.size() - 1}, {"componentType", component}, {"count", count}, {"type", type}};
    if (bounds) {
      const std::size_t width = values.size() / count;
      std::vector<double> lo(width, std::numeric_limits<double>::max()), hi(width, -std::numeric_limits<double>::max());
      for (std::size_t i = 0; i < values.size(); ++i) {
        lo[i % width] = std::min(lo[i % width], static_cast<double>(values[i]));
        hi[i % width] = std::max(hi[i % width], static_cast<double>(values[i]));
      }
      accessor["min"] = lo;
      accessor["max"] = hi;
    }
    m_accessors.push_back(accessor);
    return static_cast<int>(m_accessors.size() - 1);
  }
  // A view of raw bytes with no accessor (an image).
  int add_view(const std::vector<std::uint8_t>& values) {
    while (m_bytes.size() % 4 != 0) m_bytes.push_back(0);
    const std::size_t offset = m_bytes.size();
    m_bytes.insert(m_bytes.end(), values.begin(), values.end());
    m_views.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", values.size()}});
    return static_cast<int>(m_views.size() - 1);
  }
  std::vector<std::uint8_t>& bytes() { return m_bytes; }
  const json& views() const { return m_views; }
  const json& accessors() const { return m_accessors; }

private:
  std::vector<std::uint8_t> m_bytes;
  json m_views = json::array();
  json m_accessors = json::array();
};

// The word's mesh with one placement applied to its vertices, relative to the origin: what a
// viewer without EXT_mesh_gpu_instancing draws. A mirrored placement reverses the triangles'
// winding, so it is reversed back and roofs still face up and floors down; the normals turn
// with the placement (a similarity: divided by its scale they stay unit length).
mesh_data baked(const mesh_data& word, const similarity2& t, double origin_x, double origin_y) {
  mesh_data out;
  const double s = t.scale();
  for (std::size_t v = 0; v + 2 < word.positions.size(); v += 3) {
    // Back from glTF axes to export-CRS metres: x east, y north, z up.
    const double x = word.positions[v], y = -word.positions[v + 2], z = word.positions[v + 1];
    const double nx = word.normals[v], ny = -word.normals[v + 2], nz = word.normals[v + 1];
    out.vertex(t.a * x + t.b * y + t.tx - origin_x, t.c * x + t.d * y + t.ty - origin_y, z, (t.a * nx + t.b * ny) / s, (t.c * nx + t.d * ny) / s, nz);
  }
  out.indices = word.indices;
  out.uvs = word.uvs;
  if (t.mirrored())
    for (std::size_t i = 0; i + 2 < out.indices.size(); i += 3) std::swap(out.indices[i + 1], out.indices[i + 2]);
  return out;
}

constexpr int plain_material = 0, roof_material = 1;

// One primitive of the buffer: its vertices, normals, UVs when it has them, and triangles.
json primitive_json(buffer_builder& buffer, const mesh_data& m) {
  const std::size_t vertices = m.positions.size() / 3;
  const int position = buffer.add(m.positions, float_type, "VEC3", vertices, array_buffer, true);
  const int normal = buffer.add(m.normals, float_type, "VEC3", vertices, array_buffer, false);
  json attributes = {{"POSITION", position}, {"NORMAL", normal}};
  if (!m.uvs.empty()) attributes["TEXCOORD_0"] = buffer.add(m.uvs, float_type, "VEC2", vertices, array_buffer, false);
  const int index = buffer.add(m.indices, uint_type, "SCALAR", m.indices.size(), element_array_buffer, false);
  return {{"attributes", attributes}, {"indices", index}, {"material", m.uvs.empty() ? plain_material : roof_material}};
}

// One mesh of the buffer: the textured roofs first when there are any, then the rest.
json mesh_json(buffer_builder& buffer, const word_mesh& m, const std::string& name) {
  json primitives = json::array();
  if (!m.roofs.indices.empty()) primitives.push_back(primitive_json(buffer, m.roofs));
  if (!m.rest.indices.empty()) primitives.push_back(primitive_json(buffer, m.rest));
  return {{"name", name}, {"primitives", primitives}};
}

word_mesh baked(const word_mesh& word, const similarity2& t, double origin_x, double origin_y) {
  return {baked(word.roofs, t, origin_x, origin_y), baked(word.rest, t, origin_x, origin_y)};
}

// The roof material (roof_material) and its one texture, the image in bufferView `image_view`.
// Linear filters without mipmaps: a mipmap would blend a patch with its neighbours in the atlas.
void add_roof_texture(json& document, int image_view) {
  constexpr int linear = 9729, clamp_to_edge = 33071;
  document["materials"].push_back({{"name", "roof"},
                                   {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}, {"metallicFactor", 0.0}, {"roughnessFactor", 0.9}}}});
  document["images"] = json::array({{{"name", "word atlas"}, {"bufferView", image_view}, {"mimeType", "image/png"}}});
  document["samplers"] = json::array({{{"magFilter", linear}, {"minFilter", linear}, {"wrapS", clamp_to_edge}, {"wrapT", clamp_to_edge}}});
  document["textures"] = json::array({{{"sampler", 0}, {"source", 0}}});
}

void append_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

}  // namespace

std::vector<std::uint8_t> glb(const geom::geos_context& geos, const city_model& model, const std::string& title, gltf_instancing instancing,
                              const roof_texture* texture) {
  // The origin: the centre of the instances' reference points, to the metre.
  double min_x = std::numeric_limits<double>::max(), min_y = min_x, max_x = -min_x, max_y = -min_x;
  for (const auto& inst : model.instances) {
    min_x = std::min(min_x, inst.transform.tx), max_x = std::max(max_x, inst.transform.tx);
    min_y = std::min(min_y, inst.transform.ty), max_y = std::max(max_y, inst.transform.ty);
  }
  const double origin_x = model.instances.empty() ? 0.0 : std::round(0.5 * (min_x + max_x));
  const double origin_y = model.instances.empty() ? 0.0 : std::round(0.5 * (min_y + max_y));

  buffer_builder buffer;
  json meshes = json::array(), nodes = json::array(), children = json::array();
  std::vector<std::vector<const placed_instance*>> of_word(model.words.size());
  for (const auto& inst : model.instances) of_word[inst.word].push_back(&inst);
  for (std::size_t w = 0; w < model.words.size(); ++w) {
    const auto& word = model.words[w];
    if (of_word[w].empty()) continue;
    const word_mesh m = mesh_of(geos, word, texture);
    if (m.rest.indices.empty()) continue;
    if (instancing == gltf_instancing::none) {
      // One mesh and one node per instance, the placement in the vertices: no node transform.
      for (const auto* inst : of_word[w]) {
        children.push_back(nodes.size());
        nodes.push_back({{"name", "structure " + std::to_string(inst->structure_id)},
                         {"mesh", meshes.size()},
                         {"extras", {{"word_id", word.word_id}, {"height_m", word.height_m}, {"structure_id", inst->structure_id}}}});
        meshes.push_back(mesh_json(buffer, baked(m, inst->transform, origin_x, origin_y), "structure " + std::to_string(inst->structure_id)));
      }
      continue;
    }
    const std::size_t mesh = meshes.size();
    meshes.push_back(mesh_json(buffer, m, "word " + std::to_string(word.word_id)));
    for (const bool mirror : {false, true}) {
      std::vector<const placed_instance*> group;
      for (const auto* inst : of_word[w])
        if (inst->transform.mirrored() == mirror) group.push_back(inst);
      if (group.empty()) continue;
      std::vector<float> translation, rotation, scale;
      json structure_ids = json::array();
      for (const auto* inst : group) {
        const auto& t = inst->transform;
        const double theta = std::atan2(t.c, t.a), s = t.scale();
        const double x = t.tx - origin_x, z = -(t.ty - origin_y);
        // Under the (1, 1, -1) node the placement is conjugated by the reflection: z and the
        // rotation change sign (see the header).
        const double half = 0.5 * (mirror ? -theta : theta);
        translation.insert(translation.end(), {static_cast<float>(x), 0.0f, static_cast<float>(mirror ? -z : z)});
        rotation.insert(rotation.end(), {0.0f, static_cast<float>(std::sin(half)), 0.0f, static_cast<float>(std::cos(half))});
        scale.insert(scale.end(), {static_cast<float>(s), 1.0f, static_cast<float>(s)});
        structure_ids.push_back(inst->structure_id);
      }
      const int tr = buffer.add(translation, float_type, "VEC3", group.size(), 0, false);
      const int ro = buffer.add(rotation, float_type, "VEC4", group.size(), 0, false);
      const int sc = buffer.add(scale, float_type, "VEC3", group.size(), 0, false);
      json node = {{"name", "word " + std::to_string(word.word_id) + (mirror ? " mirrored" : "")},
                   {"mesh", mesh},
                   {"extensions", {{"EXT_mesh_gpu_instancing", {{"attributes", {{"TRANSLATION", tr}, {"ROTATION", ro}, {"SCALE", sc}}}}}}},
                   {"extras", {{"word_id", word.word_id}, {"height_m", word.height_m}, {"structure_ids", structure_ids}}}};
      if (mirror) node["scale"] = {1.0, 1.0, -1.0};
      children.push_back(nodes.size());
      nodes.push_back(node);
    }
  }
  const int image_view = texture ? buffer.add_view(texture->png) : -1;
  json root = {{"name", title}, {"children", children}};
  nodes.push_back(root);
  auto& bytes = buffer.bytes();
  while (bytes.size() % 4 != 0) bytes.push_back(0);
  json document = {
      {"asset",
       {{"version", "2.0"},
        {"generator", "urbandict export"},
        {"extras",
         {{"crs", model.crs.authority.empty() ? model.crs.name : model.crs.authority},
          {"crs_name", model.crs.name},
          {"crs_choice", model.crs.reason},
          {"origin", {origin_x, origin_y, 0.0}},
          {"axes", "x = easting - origin[0], y = height above the ground (0), z = -(northing - origin[1]), metres"}}}}},
      {"scene", 0},
      {"scenes", json::array({{{"name", title}, {"nodes", {nodes.size() - 1}}}})},
      {"nodes", nodes},
      {"meshes", meshes},
      {"materials", json::array({{{"name", "building"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.85, 0.82, 0.78, 1.0}}, {"metallicFactor", 0.0}, {"roughnessFactor", 0.9}}}}})},
      {"accessors", buffer.accessors()},
      {"bufferViews", buffer.views()},
      {"buffers", json::array({{{"byteLength", bytes.size()}}})}};
  if (texture) add_roof_texture(document, image_view);
  if (instancing == gltf_instancing::gpu) {
    document["extensionsUsed"] = {"EXT_mesh_gpu_instancing"};
    document["extensionsRequired"] = {"EXT_mesh_gpu_instancing"};
  }
  if (meshes.empty()) throw error(status::internal, "glTF export: no mesh to write (the caller refuses an empty model)");
  std::string text = document.dump();
  while (text.size() % 4 != 0) text.push_back(' ');
  std::vector<std::uint8_t> out;
  const std::size_t total = 12 + 8 + text.size() + (bytes.empty() ? 0 : 8 + bytes.size());
  append_u32(out, 0x46546C67);  // "glTF"
  append_u32(out, 2);
  append_u32(out, static_cast<std::uint32_t>(total));
  append_u32(out, static_cast<std::uint32_t>(text.size()));
  append_u32(out, 0x4E4F534A);  // "JSON"
  out.insert(out.end(), text.begin(), text.end());
  if (!bytes.empty()) {
    append_u32(out, static_cast<std::uint32_t>(bytes.size()));
    append_u32(out, 0x004E4942);  // "BIN"
    out.insert(out.end(), bytes.begin(), bytes.end());
  }
  return out;
}

}  // namespace urbandict::exporting
