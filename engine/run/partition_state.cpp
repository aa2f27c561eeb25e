#include "run/partition_state.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <optional>

#include <unistd.h>

#include <cpl_vsi.h>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/version.hpp"
#include "run/detail/dictionary_stages.hpp"
#include "run/detail/partitioned_clusters.hpp"
#include "run/dictionary_run.hpp"

namespace urbandict::run {
namespace {

using nlohmann::json;

// The file's own version: a merge refuses a file another version wrote.
constexpr int state_format = 2;

// Plain values as their bytes (the file is read on the machines of one build: same byte order).
template <typename T>
json packed(const std::vector<T>& v) {
  std::vector<std::uint8_t> bytes(v.size() * sizeof(T));
  if (!v.empty()) std::memcpy(bytes.data(), v.data(), bytes.size());
  return json::binary(std::move(bytes));
}

template <typename T>
std::vector<T> unpacked(const json& j) {
  const auto& bytes = j.get_binary();
  std::vector<T> v(bytes.size() / sizeof(T));
  if (!v.empty()) std::memcpy(v.data(), bytes.data(), v.size() * sizeof(T));
  return v;
}

// The build's parameters that shape its plan and partitions: all but where the outputs go and
// which step runs.
json shaping_parameters(const context& c) {
  json parameters = c.request().parameters;
  for (const char* where : {"output", "report_html", "overwrite", "partition_step", "partition_index", "work_dir"}) parameters.erase(where);
  return parameters;
}

// A work file's blocks: each its length (8 bytes, little-endian) and that many bytes: CBOR for a
// state, for structures the plain encoding below (a structure's shapes are most of a partition's
// file, and a JSON document of them would cost more than assembling them again).
constexpr std::size_t structures_per_block = 4096;

// Plain values as their bytes (the file is read on the machines of one build: same byte order).
class byte_writer {
public:
  template <typename T>
  void put(T v) {
    const auto* b = reinterpret_cast<const std::uint8_t*>(&v);
    bytes.insert(bytes.end(), b, b + sizeof v);
  }
  void put(const std::string& v) {
    put<std::uint64_t>(v.size());
    bytes.insert(bytes.end(), v.begin(), v.end());
  }
  template <typename T>
  void put_all(const std::vector<T>& v) {
    put<std::uint64_t>(v.size());
    for (const T& x : v) put(x);
  }
  void put(const std::optional<double>& v) {
    put<std::uint8_t>(v ? 1 : 0);
    put<double>(v.value_or(0.0));
  }
  void put(const std::vector<geom::point>& ring) {
    put<std::uint64_t>(ring.size());
    for (const auto& q : ring) {
      put(q.x);
      put(q.y);
    }
  }
  void put(const geom::local_shape& shape) {
    put<std::uint64_t>(shape.size());
    for (const auto& polygon : shape) {
      put(polygon.shell);
      put<std::uint64_t>(polygon.holes.size());
      for (const auto& h : polygon.holes) put(h);
    }
  }
  std::vector<std::uint8_t> bytes;
};

class byte_reader {
public:
  explicit byte_reader(const std::vector<std::uint8_t>& data) : m_at(data.data()), m_end(data.data() + data.size()) {}
  bool done() const { return m_at == m_end; }
  template <typename T>
  T get() {
    T v;
    take(&v, sizeof v);
    return v;
  }
  std::string text() {
    std::string v(count(1), '\0');
    take(v.data(), v.size());
    return v;
  }
  std::vector<std::int64_t> ids() {
    std::vector<std::int64_t> v(count(8));
    for (auto& x : v) x = get<std::int64_t>();
    return v;
  }
  std::optional<double> maybe() {
    const bool set = get<std::uint8_t>() != 0;
    const double v = get<double>();
    return set ? std::optional<double>(v) : std::nullopt;
  }
  std::vector<geom::point> ring() {
    std::vector<geom::point> v(count(16));
    for (auto& q : v) {
      q.x = get<double>();
      q.y = get<double>();
    }
    return v;
  }
  geom::local_shape shape() {
    geom::local_shape v(count(24));
    for (auto& polygon : v) {
      polygon.shell = ring();
      polygon.holes.resize(count(8));
      for (auto& h : polygon.holes) h = ring();
    }
    return v;
  }
  std::vector<unsigned char> blob() {
    std::vector<unsigned char> v(count(1));
    take(v.data(), v.size());
    return v;
  }

private:
  // A count of items of at least `size` bytes each, no more than the bytes left can hold.
  std::size_t count(std::size_t size) {
    const auto n = get<std::uint64_t>();
    if (n > static_cast<std::uint64_t>(m_end - m_at) / size) throw std::runtime_error("it ends inside a structure");
    return static_cast<std::size_t>(n);
  }
  void take(void* out, std::size_t n) {
    if (static_cast<std::size_t>(m_end - m_at) < n) throw std::runtime_error("it ends inside a structure");
    if (n > 0) std::memcpy(out, m_at, n);
    m_at += n;
  }
  const std::uint8_t* m_at;
  const std::uint8_t* m_end;
};

void put_structure(byte_writer& w, const geom::structure& s, const geom::geos_context& geos) {
  w.put(s.source);
  w.put(s.source_fid);
  w.put_all(s.parcel_fids);
  w.put_all(s.building_fids);
  const std::vector<unsigned char> wkb = geom::geometry_wkb(geos, s);
  w.put<std::uint64_t>(wkb.size());
  w.bytes.insert(w.bytes.end(), wkb.begin(), wkb.end());
  w.put(s.area_m2);
  w.put(s.perimeter_m);
  w.put(s.building_area_m2);
  w.put(s.height_m);
  w.put(s.max_height_m);
  w.put(s.scale_factor);
  w.put(s.origin_lonlat.x);
  w.put(s.origin_lonlat.y);
  w.put(s.shape);
  w.put<std::uint64_t>(s.building_shapes.size());
  for (const auto& b : s.building_shapes) w.put(b);
}

geom::structure get_structure(byte_reader& r) {
  geom::structure s;
  s.source = r.text();
  s.source_fid = r.get<std::int64_t>();
  s.parcel_fids = r.ids();
  s.building_fids = r.ids();
  // Kept as read, stowed (geom::stow_geometries): the merge parses a structure's geometry only
  // where it needs it (a border's envelope, a site's hull, an instance's centroid).
  s.stowed_wkb = r.blob();
  s.area_m2 = r.get<double>();
  s.perimeter_m = r.get<double>();
  s.building_area_m2 = r.get<double>();
  s.height_m = r.maybe();
  s.max_height_m = r.maybe();
  s.scale_factor = r.maybe();
  s.origin_lonlat.x = r.get<double>();
  s.origin_lonlat.y = r.get<double>();
  s.shape = r.shape();
  s.building_shapes.resize(static_cast<std::size_t>(r.get<std::uint64_t>()));
  for (auto& b : s.building_shapes) b = r.shape();
  return s;
}

json bytes(const std::vector<unsigned char>& b) { return json::binary(std::vector<std::uint8_t>(b.begin(), b.end())); }
std::vector<unsigned char> bytes_of(const json& j) {
  const auto& b = j.get_binary();
  return {b.begin(), b.end()};
}

json counts_json(const geom::assembly& a) {
  return {a.parcels_accepted, a.parcels_repaired, a.buildings_accepted, a.buildings_repaired, a.buildings_on_no_parcel, a.heights_with_value, a.heights_missing};
}

geom::assembly counts_of(const json& j) {
  geom::assembly a;
  a.parcels_accepted = j.at(0);
  a.parcels_repaired = j.at(1);
  a.buildings_accepted = j.at(2);
  a.buildings_repaired = j.at(3);
  a.buildings_on_no_parcel = j.at(4);
  a.heights_with_value = j.at(5);
  a.heights_missing = j.at(6);
  return a;
}

json state_json(const partition_state& s, const geom::geos_context& geos) {
  json own = json::array(), tree = json::array(), steps = json::array(), rejected = json::array();
  for (const auto& o : s.own) own.push_back({o.candidate, o.error});
  for (const auto& t : s.tree) tree.push_back({t.node, t.parent, t.representative, t.members, t.formed_at_error, t.step});
  for (const auto& t : s.steps)
    steps.push_back({t.step, static_cast<int>(t.kind), t.cost, t.key, t.words, t.clusters, t.word_sites, t.mean_site_radius_m});
  byte_writer encoded;
  for (const auto& c : s.candidates) put_structure(encoded, c, geos);
  std::vector<double> site_numbers, gaps;
  std::vector<std::uint32_t> ends;
  for (const auto& site : s.sites) site_numbers.insert(site_numbers.end(), {site.x, site.y, site.reach_m});
  for (const auto& e : s.adjacency) {
    ends.insert(ends.end(), {e.a, e.b});
    gaps.push_back(e.gap_m);
  }
  for (const auto& r : s.rejected) rejected.push_back({r.source, r.fid, r.reason, r.detail, bytes(r.wkb)});
  return {{"format", state_format}, {"urbandict", version_string()}, {"key", s.key}, {"partition", s.partition}, {"count", s.count},
          {"source_fids", s.source_fids}, {"own", own}, {"tree", tree}, {"steps", steps}, {"words", s.words}, {"clusters", s.clusters},
          {"word_sites", s.word_sites}, {"candidates", json::binary(std::move(encoded.bytes))}, {"candidate_index", s.candidate_index},
          {"sites", packed<double>(site_numbers)}, {"adjacency", ends}, {"gaps", packed<double>(gaps)},
          {"extent", packed<double>({s.extent.min_x, s.extent.min_y, s.extent.max_x, s.extent.max_y})}, {"rejected", rejected}, {"counts", counts_json(s.counts)},
          {"tally", {packed<double>(s.tally.areas), s.tally.joined, s.tally.with_buildings}}};
}

partition_state state_of(const json& j, bool candidates) {
  partition_state s;
  s.key = j.at("key").get<std::string>();
  s.partition = j.at("partition");
  s.count = j.at("count");
  s.source_fids = j.at("source_fids").get<std::vector<std::int64_t>>();
  for (const auto& o : j.at("own")) s.own.push_back({o.at(0).get<std::uint32_t>(), o.at(1).get<double>()});
  for (const auto& t : j.at("tree"))
    s.tree.push_back({t.at(0).get<std::int64_t>(), t.at(1).get<std::int64_t>(), t.at(2).get<std::size_t>(), t.at(3).get<std::size_t>(),
                      t.at(4).get<double>(), t.at(5).get<std::int64_t>()});
  for (const auto& t : j.at("steps")) {
    dictionary::step_record r;
    r.step = t.at(0);
    r.kind = static_cast<dictionary::step_kind>(t.at(1).get<int>());
    r.cost = t.at(2);
    r.key = t.at(3);
    r.words = t.at(4);
    r.clusters = t.at(5);
    r.word_sites = t.at(6);
    r.mean_site_radius_m = t.at(7);
    s.steps.push_back(r);
  }
  s.words = j.at("words");
  s.clusters = j.at("clusters");
  s.word_sites = j.at("word_sites");
  if (candidates)
    for (byte_reader r(j.at("candidates").get_binary()); !r.done();) s.candidates.push_back(get_structure(r));
  s.candidate_index = j.at("candidate_index").get<std::vector<std::size_t>>();
  const std::vector<double> site_numbers = unpacked<double>(j.at("sites")), gaps = unpacked<double>(j.at("gaps"));
  const auto ends = j.at("adjacency").get<std::vector<std::uint32_t>>();
  const std::vector<double> extent = unpacked<double>(j.at("extent"));
  if (extent.size() != 4) throw std::runtime_error("its extent is not 4 numbers");
  s.extent = {extent[0], extent[1], extent[2], extent[3]};
  if (site_numbers.size() != 3 * s.count || ends.size() != 2 * gaps.size()) throw std::runtime_error("its sites or adjacency do not agree in size");
  for (std::size_t i = 0; i < s.count; ++i) s.sites.push_back({site_numbers[3 * i], site_numbers[3 * i + 1], site_numbers[3 * i + 2]});
  for (std::size_t k = 0; k < gaps.size(); ++k) {
    if (ends[2 * k] >= s.count || ends[2 * k + 1] >= s.count) throw std::runtime_error("an adjacency edge names a structure it does not hold");
    s.adjacency.push_back({ends[2 * k], ends[2 * k + 1], gaps[k]});
  }
  for (const auto& r : j.at("rejected"))
    s.rejected.push_back({r.at(0).get<std::string>(), r.at(1).get<std::int64_t>(), r.at(2).get<std::string>(), r.at(3).get<std::string>(), bytes_of(r.at(4))});
  s.counts = counts_of(j.at("counts"));
  s.tally.areas = unpacked<double>(j.at("tally").at(0));
  s.tally.joined = j.at("tally").at(1);
  s.tally.with_buildings = j.at("tally").at(2);
  if (s.own.size() != s.count || s.source_fids.size() != s.count || (candidates && s.candidate_index.size() != s.candidates.size()))
    throw std::runtime_error("its parts do not agree in size");
  for (const auto& o : s.own)
    if (o.candidate >= s.candidate_index.size()) throw std::runtime_error("a structure's word is not one of its candidates");
  return s;
}

void write_block(std::ofstream& out, const std::vector<std::uint8_t>& data) {
  std::uint8_t length[8];
  for (int i = 0; i < 8; ++i) length[i] = static_cast<std::uint8_t>(static_cast<std::uint64_t>(data.size()) >> (8 * i));
  out.write(reinterpret_cast<const char*>(length), 8);
  out.write(reinterpret_cast<const char*>(data.data()), static_cast<std::streamsize>(data.size()));
}

// The next block into `data`; false at the end of the file. Throws on a truncated block.
bool read_block(std::ifstream& in, std::vector<std::uint8_t>& data) {
  std::uint8_t length[8];
  if (!in.read(reinterpret_cast<char*>(length), 8)) {
    if (in.gcount() == 0) return false;
    throw std::runtime_error("it ends inside a block's length");
  }
  std::uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= static_cast<std::uint64_t>(length[i]) << (8 * i);
  data.resize(static_cast<std::size_t>(n));
  if (!in.read(reinterpret_cast<char*>(data.data()), static_cast<std::streamsize>(n))) throw std::runtime_error("it ends inside a block");
  return true;
}

std::ifstream open_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw error(status::input_invalid, "the partition's file '" + path + "' cannot be read: " + std::strerror(errno) +
                                                  " (is every partition built into this work directory?)");
  return in;
}

// Writes a work file to `path` whole or not at all: a temporary file beside it, renamed over it
// (a task that is run again replaces it).
template <typename Fn>
void write_whole(const std::string& path, Fn&& write) {
  const std::string temporary = path + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (out) write(out);
    out.flush();
    if (!out) {
      const int why = errno;
      std::remove(temporary.c_str());
      throw error(status::output, "cannot write the work file '" + temporary + "': " + std::strerror(why));
    }
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    const int why = errno;
    std::remove(temporary.c_str());
    throw error(status::output, "cannot put the work file in place as '" + path + "': " + std::strerror(why));
  }
}

// The plan file's own version.
constexpr int plan_format = 1;

json window_json(const io::window& w) { return json::array({w.min_x, w.min_y, w.max_x, w.max_y}); }
io::window window_of(const json& j) { return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>(), j.at(3).get<double>()}; }

// A file's size and modification time as GDAL's virtual file system sees them (a /vsicurl/
// file's are its server's); nothing when it cannot say.
std::optional<std::pair<std::uint64_t, std::int64_t>> file_stat(const std::string& path) {
  VSIStatBufL st{};
  if (VSIStatL(path.c_str(), &st) != 0) return std::nullopt;
  return std::make_pair(static_cast<std::uint64_t>(st.st_size), static_cast<std::int64_t>(st.st_mtime));
}

json layer_json(const io::vector_layer& l) {
  const io::crs_description& c = l.crs;
  json crs = {{"name", c.name}, {"authority", c.authority}, {"kind", c.kind}, {"linear_unit", c.linear_unit}, {"assumed", c.assumed}, {"wkt", c.wkt}};
  if (c.unit_to_metre) crs["unit_to_metre"] = *c.unit_to_metre;
  json files = json::array();
  for (const auto& f : l.files) {
    const auto now = file_stat(f.path);
    files.push_back({{"path", f.path}, {"bytes", f.bytes}, {"sha256", f.sha256}, {"modified", now ? now->second : -1}});
  }
  return {{"role", l.role}, {"path", l.path}, {"layer", l.layer}, {"driver", l.driver}, {"geometry_type", l.geometry_type}, {"crs", crs},
          {"files", files}, {"curved_or_3d_flattened", l.curved_or_3d_flattened}, {"shapefile_without_dbf", l.shapefile_without_dbf},
          {"crs_note", l.crs_note}};
}

// The layer as planned; nothing when one of its files is not as it was then.
std::optional<io::vector_layer> layer_of(const json& j) {
  io::vector_layer l;
  l.role = j.at("role");
  l.path = j.at("path");
  l.layer = j.at("layer");
  l.driver = j.at("driver");
  l.geometry_type = j.at("geometry_type");
  const json& c = j.at("crs");
  l.crs = {c.at("name"), c.at("authority"), c.at("kind"), c.at("linear_unit"), std::nullopt, c.at("assumed"), c.at("wkt")};
  if (c.contains("unit_to_metre")) l.crs.unit_to_metre = c.at("unit_to_metre").get<double>();
  for (const auto& f : j.at("files")) {
    io::file_fingerprint print{f.at("path"), f.at("bytes"), f.at("sha256")};
    const auto now = file_stat(print.path);
    if (!now || now->first != print.bytes || now->second != f.at("modified").get<std::int64_t>()) return std::nullopt;
    l.files.push_back(std::move(print));
  }
  l.curved_or_3d_flattened = j.at("curved_or_3d_flattened");
  l.shapefile_without_dbf = j.at("shapefile_without_dbf");
  l.crs_note = j.at("crs_note");
  return l;
}

json owners_json(const partition::owners& o) {
  std::vector<std::int64_t> fids;
  std::vector<std::uint32_t> partitions;
  fids.reserve(o.size());
  partitions.reserve(o.size());
  for (const auto& [fid, p] : o.entries()) {
    fids.push_back(fid);
    partitions.push_back(p);
  }
  return {{"fids", packed(fids)}, {"partitions", packed(partitions)}};
}

void owners_of(const json& j, partition::owners& o) {
  const auto fids = unpacked<std::int64_t>(j.at("fids"));
  const auto partitions = unpacked<std::uint32_t>(j.at("partitions"));
  if (fids.size() != partitions.size()) throw std::runtime_error("its owners do not pair up");
  for (std::size_t i = 0; i < fids.size(); ++i) o.add(fids[i], partitions[i]);
  o.seal();
}

}  // namespace

geom::assembly read_partition(const context& c, const geom::geos_context& geos, const partition::plan& plan, const geom::metric_frame& frame,
                              std::uint32_t p, const progress& progress) {
  const auto& in = c.request().inputs;
  std::optional<io::vector_layer> parcels, buildings;
  io::read_options options;
  options.assume_crs = in.assume_crs;
  options.only_within = plan.reads[p];
  options.fingerprint = false;
  if (in.parcels) {
    if (p == 0) options.also_fids = plan.frame_unplaced;
    parcels = io::read_vector_layer("parcels", *in.parcels, options, progress.sub(0.0, 0.2));
  }
  if (in.buildings) {
    options.numeric_field = !in.height_field.empty() ? in.height_field : in.floors_field;
    options.target = parcels ? &plan.parcels->crs : nullptr;
    options.also_fids = p != 0 ? std::vector<std::int64_t>{} : in.parcels ? plan.buildings_unplaced : plan.frame_unplaced;
    buildings = io::read_vector_layer("buildings", *in.buildings, options, progress.sub(0.2, 0.3));
  }
  geom::assembly_options assembly_options;
  assembly_options.min_area_m2 = in.min_area_m2;
  assembly_options.building_share_min = in.building_share_min;
  assembly_options.height_per_unit = in.floors_field.empty() ? 1.0 : in.storey_height_m;
  assembly_options.owned = [&](const std::string& source, std::int64_t fid) { return plan.owns(p, source, fid); };
  return geom::assemble(geos, frame, parcels ? &*parcels : nullptr, buildings ? &*buildings : nullptr, assembly_options, progress.sub(0.3, 1.0));
}

partition_state build_partition(const algorithms::build_params& parameters, const context& c, const geom::geos_context& geos, const partition::plan& plan,
                                const geom::metric_frame& frame, const geom::point& centre, std::uint32_t p, const std::string& structures_path,
                                const progress& progress) {
  geom::assembly a = read_partition(c, geos, plan, frame, p, progress.sub(0.0, 0.3));
  save_structures(a.structures, geos, structures_path);
  partition_state state;
  state.partition = p;
  state.count = a.structures.size();
  state.rejected = std::move(a.rejected);
  state.counts = std::move(a);
  geom::assembly& built = state.counts;  // the structures, until they are taken below
  for (const auto& s : built.structures) {
    state.source_fids.push_back(s.source_fid);
    state.tally.add(s);
  }
  state.extent = detail::extent_of(geos, built.structures);
  if (state.count > 0) {
    const dictionary_layer layer(parameters, built, geos, frame, nullptr, progress.sub(0.3, 0.4), {&centre, false});
    geom::stow_geometries(geos, built.structures);
    dictionary::options o = detail::dictionary_options(parameters, nullptr);
    detail::shape_checks checks(built, geos, layer, o.threads);
    checks.attach(o, parameters.min_iou);
    const dictionary::discovery d = dictionary::discover(layer.all, layer.sites, layer.adjacency, o, progress.sub(0.4, 1.0));
    // The city's clusters are grown in the merge, across the partitions' borders.
    state.sites = layer.sites;
    state.adjacency = layer.adjacency;
    // The candidates it offers: its words and its queue's words.
    std::vector<std::size_t> offered = d.offered;
    for (const auto& w : d.words) offered.push_back(w.representative);
    std::sort(offered.begin(), offered.end());
    offered.erase(std::unique(offered.begin(), offered.end()), offered.end());
    std::vector<std::uint32_t> candidate_of(state.count, 0);
    for (std::size_t k = 0; k < offered.size(); ++k) candidate_of[offered[k]] = static_cast<std::uint32_t>(k);
    state.own.resize(state.count);
    for (std::size_t s = 0; s < state.count; ++s)
      state.own[s] = {candidate_of[d.words[d.instances[s].word].representative], d.instances[s].alignment.distance};
    state.tree = d.tree;
    state.steps = d.steps;
    state.words = static_cast<std::int64_t>(d.words.size());
    state.clusters = d.cluster_of.empty() ? 0 : *std::max_element(d.cluster_of.begin(), d.cluster_of.end());
    state.word_sites = static_cast<std::int64_t>(d.sites.size());
    for (const std::size_t s : offered) {
      state.candidates.push_back(std::move(built.structures[s]));
      state.candidate_index.push_back(s);
    }
  }
  std::vector<geom::structure>().swap(built.structures);
  return state;
}

std::string partition_key(const context& c, const partition::plan& plan) {
  json files = json::array();
  for (const auto* layer : {plan.parcels ? &*plan.parcels : nullptr, plan.buildings ? &*plan.buildings : nullptr})
    if (layer != nullptr)
      for (const auto& f : layer->files) files.push_back(f.sha256);
  return json({{"parameters", shaping_parameters(c)}, {"inputs", files}}).dump();
}

std::string plan_file(const std::string& work_dir) { return work_dir + "/plan.cbor"; }

std::string plan_key(const context& c) { return shaping_parameters(c).dump(); }

void save_plan(const partition::plan& plan, const geom::point& centre, const std::string& key, const std::string& path) {
  json reads = json::array();
  for (const auto& w : plan.reads) reads.push_back(window_json(w));
  json j = {{"format", plan_format}, {"urbandict", version_string()}, {"key", key}, {"reads", reads},
            {"frame_features", packed(std::vector<std::uint64_t>(plan.frame_features.begin(), plan.frame_features.end()))},
            {"frame_unplaced", packed(plan.frame_unplaced)}, {"buildings_unplaced", packed(plan.buildings_unplaced)},
            {"frame_owner", owners_json(plan.frame_owner)}, {"building_owner", owners_json(plan.building_owner)},
            {"frame_role", plan.frame_role}, {"margin", plan.margin}, {"parcel_features", plan.parcel_features},
            {"building_features", plan.building_features}, {"centre", json::array({centre.x, centre.y})}};
  if (plan.parcels) j["parcels"] = layer_json(*plan.parcels);
  if (plan.buildings) j["buildings"] = layer_json(*plan.buildings);
  write_whole(path, [&](std::ofstream& out) { write_block(out, json::to_cbor(j)); });
}

std::optional<planned> load_plan(const std::string& path, const std::string& key) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  // Anything not as this build would plan it is planned again: a plan is never worth a wrong
  // partition, and planning again costs only time.
  try {
    std::vector<std::uint8_t> data;
    if (!read_block(in, data)) return std::nullopt;
    const json j = json::from_cbor(data);
    if (j.at("format") != plan_format || j.at("urbandict") != version_string() || j.at("key") != key) return std::nullopt;
    planned out;
    partition::plan& plan = out.plan;
    for (const char* role : {"parcels", "buildings"}) {
      if (!j.contains(role)) continue;
      auto layer = layer_of(j.at(role));
      if (!layer) return std::nullopt;
      (std::string(role) == "parcels" ? plan.parcels : plan.buildings) = std::move(*layer);
    }
    for (const auto& w : j.at("reads")) plan.reads.push_back(window_of(w));
    for (const auto n : unpacked<std::uint64_t>(j.at("frame_features"))) plan.frame_features.push_back(static_cast<std::size_t>(n));
    if (plan.frame_features.size() != plan.reads.size()) return std::nullopt;
    plan.frame_unplaced = unpacked<std::int64_t>(j.at("frame_unplaced"));
    plan.buildings_unplaced = unpacked<std::int64_t>(j.at("buildings_unplaced"));
    owners_of(j.at("frame_owner"), plan.frame_owner);
    owners_of(j.at("building_owner"), plan.building_owner);
    plan.frame_role = j.at("frame_role");
    plan.margin = j.at("margin");
    plan.parcel_features = j.at("parcel_features");
    plan.building_features = j.at("building_features");
    out.centre = {j.at("centre").at(0).get<double>(), j.at("centre").at(1).get<double>()};
    return out;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

std::string partition_file(const std::string& work_dir, std::uint32_t p) { return work_dir + "/partition-" + std::to_string(p + 1) + ".cbor"; }

std::string structures_file(const std::string& work_dir, std::uint32_t p) {
  return work_dir + "/partition-" + std::to_string(p + 1) + "-structures.cbor";
}

void save_partition(const partition_state& state, const geom::geos_context& geos, const std::string& path) {
  write_whole(path, [&](std::ofstream& out) { write_block(out, json::to_cbor(state_json(state, geos))); });
}

void save_structures(const std::vector<geom::structure>& structures, const geom::geos_context& geos, const std::string& path) {
  write_whole(path, [&](std::ofstream& out) {
    for (std::size_t from = 0; from < structures.size(); from += structures_per_block) {
      byte_writer block;
      for (std::size_t i = from; i < std::min(structures.size(), from + structures_per_block); ++i) put_structure(block, structures[i], geos);
      write_block(out, block.bytes);
    }
  });
}

std::vector<geom::structure> load_structures(const std::string& path) {
  std::ifstream in = open_file(path);
  std::vector<geom::structure> out;
  try {
    std::vector<std::uint8_t> data;
    while (read_block(in, data))
      for (byte_reader r(data); !r.done();) out.push_back(get_structure(r));
  } catch (const std::exception& e) {
    throw error(status::input_invalid, "the partition's file '" + path + "' is not one this build can read: " + e.what());
  }
  return out;
}

std::string pairs_file(const std::string& work_dir, std::uint32_t p, const std::string& merge) {
  return work_dir + "/partition-" + std::to_string(p + 1) + "-pairs-" + merge + ".bin";
}

std::string merge_name() {
  static std::atomic<std::uint64_t> merges{0};
  return std::to_string(::getpid()) + "-" + std::to_string(merges++);
}

void save_pairs(const std::vector<std::vector<std::pair<std::uint32_t, float>>>& pairs, const std::string& path) {
  write_whole(path, [&](std::ofstream& out) {
    for (std::size_t from = 0; from < pairs.size(); from += structures_per_block) {
      byte_writer block;
      for (std::size_t i = from; i < std::min(pairs.size(), from + structures_per_block); ++i) {
        block.put<std::uint32_t>(static_cast<std::uint32_t>(pairs[i].size()));
        for (const auto& [candidate, distance] : pairs[i]) {
          block.put<std::uint32_t>(candidate);
          block.put<float>(distance);
        }
      }
      write_block(out, block.bytes);
    }
  });
}

std::vector<std::vector<std::pair<std::uint32_t, float>>> load_pairs(const std::string& path) {
  std::ifstream in = open_file(path);
  std::vector<std::vector<std::pair<std::uint32_t, float>>> out;
  try {
    std::vector<std::uint8_t> data;
    while (read_block(in, data))
      for (byte_reader r(data); !r.done();) {
        auto& mine = out.emplace_back(r.get<std::uint32_t>());
        for (auto& [candidate, distance] : mine) {
          candidate = r.get<std::uint32_t>();
          distance = r.get<float>();
        }
      }
  } catch (const std::exception& e) {
    throw error(status::input_invalid, "the merge's file '" + path + "' is not one this build can read: " + e.what());
  }
  return out;
}

partition_state load_partition(const std::string& path, bool candidates) {
  std::ifstream in = open_file(path);
  try {
    std::vector<std::uint8_t> data;
    if (!read_block(in, data)) throw std::runtime_error("it is empty");
    const json j = json::from_cbor(data);
    if (j.at("format") != state_format || j.at("urbandict") != version_string())
      throw std::runtime_error("it was written by urbandict " + j.at("urbandict").dump() + ", not by this one (" + version_string() + ")");
    return state_of(j, candidates);
  } catch (const error&) {
    throw;
  } catch (const std::exception& e) {
    throw error(status::input_invalid, "the partition's file '" + path + "' is not one this build can read: " + e.what());
  }
}

}  // namespace urbandict::run
