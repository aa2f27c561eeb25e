// Dictionary discovery through the whole build run, on real files: a generated city of a few
// real Tenerife parcels copied with random rotations, mirror images, offsets and noise must
// give exactly those shapes as words; on the real Bubeneč and Tenerife layers, the guarantee
// (every error within eps and equal to a fresh compare()), monotony in eps, one instance per
// structure, steering by lambda, a minimum IoU, and bit-identical reruns.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <set>

#include <nlohmann/json.hpp>
#include <ogrsf_frmts.h>

#include "core/progress.hpp"
#include "dictionary/discover.hpp"
#include "dictionary/merge.hpp"
#include "dictionary/sites.hpp"
#include "geom/geos.hpp"
#include "geom/metric_frame.hpp"
#include "reconstruct/placement.hpp"
#include "run/run.hpp"
#include "similarity/align.hpp"
#include "similarity/sampled_error.hpp"
#include "similarity/signature.hpp"
#include "support/engine_support.hpp"
#include "support/test_support.hpp"
#include "support/ray_check.hpp"
#include "support/tiled_city.hpp"

namespace urbandict {
namespace {

using test::expect_errors_confirmed_on_rays;
using test::tiled_bubenec;

using nlohmann::json;

json build(json parameters) {
  parameters["overwrite"] = true;
  return json::parse(run::execute(json({{"algorithm", "build"}, {"parameters", parameters}}).dump(), progress()));
}

using row = urbandict::test::layer_row;

std::vector<row> read_layer(const std::string& path, const std::string& layer_name) {
  return urbandict::test::read_layer_rows(path, layer_name);
}

// A city of `copies` rotated (and, for odd copies, mirrored) copies of each of `shapes`, with
// vertex noise of `noise_m`, on a grid 400 m apart (UTM 28N, metres). Returns the path; fills
// shape_of[fid] with the shape each parcel copies and angle_of[fid] its rotation (degrees).
std::string generated_city(const std::string& dir, const std::vector<std::int64_t>& shapes, int copies, double noise_m,
                           std::map<std::int64_t, std::size_t>& shape_of, std::map<std::int64_t, double>& angle_of,
                           std::map<std::int64_t, bool>& mirrored_of) {
  GDALDataset* src = GDALDataset::Open(test::sample_data("tenerife.gpkg").c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  OGRLayer* parcels = src->GetLayerByName("parcels");
  const std::string path = dir + "/city.gpkg";
  GDALDataset* out = GetGDALDriverManager()->GetDriverByName("GPKG")->Create(path.c_str(), 0, 0, 0, GDT_Unknown, nullptr);
  OGRLayer* layer = out->CreateLayer("parcels", parcels->GetSpatialRef(), wkbMultiPolygon, nullptr);
  std::mt19937 random(7u);
  std::uniform_real_distribution<double> turn(0.0, 360.0), jitter(-noise_m, noise_m);
  if (layer->StartTransaction() != OGRERR_NONE) throw std::runtime_error("cannot write " + path);
  std::int64_t fid = 0;
  for (int c = 0; c < copies; ++c) {
    for (std::size_t s = 0; s < shapes.size(); ++s) {
      std::unique_ptr<OGRFeature> f(parcels->GetFeature(shapes[s]));
      std::unique_ptr<OGRGeometry> g(f->GetGeometryRef()->clone());
      OGREnvelope e;
      g->getEnvelope(&e);
      const double cx = 0.5 * (e.MinX + e.MaxX), cy = 0.5 * (e.MinY + e.MaxY);
      const double angle = turn(random);
      const bool mirror = c % 2 == 1;
      const double dx = 400.0 * c - cx + 350000.0, dy = 400.0 * static_cast<double>(s) - cy + 3100000.0;
      test::move_rings(g.get(), angle * M_PI / 180.0, cx, cy, dx, dy, mirror);
      // Noise on every vertex but the closing one (kept equal to the first).
      OGRMultiPolygon* mp = g->toMultiPolygon();
      for (auto* polygon : *mp)
        for (auto* ring : *polygon) {
          const int n = ring->getNumPoints();
          for (int i = 0; i + 1 < n; ++i) ring->setPoint(i, ring->getX(i) + jitter(random), ring->getY(i) + jitter(random));
          ring->setPoint(n - 1, ring->getX(0), ring->getY(0));
        }
      OGRFeature nf(layer->GetLayerDefn());
      nf.SetGeometry(g.get());
      if (layer->CreateFeature(&nf) != OGRERR_NONE) throw std::runtime_error("cannot write " + path);
      ++fid;
      shape_of[nf.GetFID()] = s;
      angle_of[nf.GetFID()] = angle;
      mirrored_of[nf.GetFID()] = mirror;
    }
  }
  if (layer->CommitTransaction() != OGRERR_NONE) throw std::runtime_error("cannot write " + path);
  GDALClose(out);
  GDALClose(src);
  return path;
}

double angle_difference(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d < 0) d += 360.0;
  return std::min(d, 360.0 - d);
}

TEST(Dictionary, GeneratedCityGivesExactlyItsShapesAsWords) {
  const std::string dir = test::scratch_dir("dictionary-truth");
  // Four real parcels of clearly different sizes (FIDs of sample_gpkg/tenerife.gpkg).
  const std::vector<std::int64_t> shapes = {98, 60, 196, 226};
  std::map<std::int64_t, std::size_t> shape_of;
  std::map<std::int64_t, double> angle_of;
  std::map<std::int64_t, bool> mirrored_of;
  const std::string city = generated_city(dir, shapes, 12, 0.01, shape_of, angle_of, mirrored_of);
  const std::string output = dir + "/out.gpkg";
  const json report = build({{"parcels", city}, {"eps", 0.3}, {"mirror", true}, {"output", output}});
  const auto words = read_layer(output, "dictionary");
  const auto instances = read_layer(output, "instances");
  ASSERT_EQ(instances.size(), shapes.size() * 12);
  EXPECT_EQ(report["dictionary"]["words"], shapes.size());
  ASSERT_EQ(words.size(), shapes.size());
  // Each word is one of the shapes, each shape has one word, and every copy uses its shape's word.
  std::map<std::int64_t, std::size_t> word_shape;
  for (const auto& w : words) word_shape[static_cast<std::int64_t>(w.number.at("word_id"))] = shape_of.at(static_cast<std::int64_t>(w.number.at("source_fid")));
  std::set<std::size_t> distinct;
  for (const auto& [id, s] : word_shape) distinct.insert(s);
  EXPECT_EQ(distinct.size(), shapes.size());
  std::map<std::int64_t, std::int64_t> word_source;
  for (const auto& w : words) word_source[static_cast<std::int64_t>(w.number.at("word_id"))] = static_cast<std::int64_t>(w.number.at("source_fid"));
  for (const auto& inst : instances) {
    const auto fid = static_cast<std::int64_t>(inst.number.at("parcel_fid"));
    const auto word = static_cast<std::int64_t>(inst.number.at("word_id"));
    EXPECT_EQ(word_shape.at(word), shape_of.at(fid)) << "parcel " << fid;
    EXPECT_LE(inst.number.at("error_m"), 0.3);
    EXPECT_GT(inst.number.at("iou"), 0.97) << "parcel " << fid;
    // The rotation recovered, within one of the K = 64 steps: the copy's angle relative to its
    // word's (a mirrored pair turns the other way: R(a) M = M R(-a)).
    const std::int64_t source = word_source.at(word);
    const bool mirrored = mirrored_of.at(fid) != mirrored_of.at(source);
    EXPECT_EQ(inst.number.at("mirrored") != 0, mirrored) << "parcel " << fid;
    const double expected = mirrored ? angle_of.at(fid) + angle_of.at(source) : angle_of.at(fid) - angle_of.at(source);
    EXPECT_LT(angle_difference(inst.number.at("rotation_deg"), expected), 360.0 / 64) << "parcel " << fid;
  }
}

// Structures and prepared signatures of a real layer, as the build run makes them.
struct signed_layer {
  test::built_structures built;
  std::vector<similarity::signature> sigs;
  std::vector<similarity::prepared> prepared;
  std::map<std::int64_t, std::size_t> by_fid;
};

void sign(signed_layer& s, const test::layer_ref& parcels, const test::layer_ref& buildings = {}) {
  test::build_structures(s.built, parcels, buildings);
  for (const auto& st : s.built.result.structures) s.sigs.push_back(similarity::boundary_signature(st, 64));
  for (const auto& sig : s.sigs) s.prepared.push_back(similarity::prepare(sig));
  for (std::size_t i = 0; i < s.built.result.structures.size(); ++i) s.by_fid[s.built.result.structures[i].source_fid] = i;
}

TEST(Dictionary, EveryInstanceIsWithinEpsAndItsErrorIsTheAlignedDistance) {
  const std::string dir = test::scratch_dir("dictionary-guarantee");
  const std::string plots = test::sample_data("bubenec.gpkg");
  const std::string output = dir + "/out.gpkg";
  const double eps = 1.0;
  build({{"parcels", plots}, {"parcels_layer", "plots"}, {"buildings", plots}, {"buildings_layer", "buildings"}, {"eps", eps}, {"output", output}});
  signed_layer layer;
  sign(layer, {plots, "plots"}, {plots, "buildings"});
  const auto words = read_layer(output, "dictionary");
  const auto instances = read_layer(output, "instances");
  ASSERT_EQ(instances.size(), layer.built.result.structures.size());
  std::map<std::int64_t, std::int64_t> word_fid;
  for (const auto& w : words) word_fid[static_cast<std::int64_t>(w.number.at("word_id"))] = static_cast<std::int64_t>(w.number.at("source_fid"));
  std::set<std::int64_t> seen;
  double iou_sum = 0, worst_discrepancy = 0;
  std::size_t turned = 0, shape_above = 0;
  for (const auto& inst : instances) {
    const auto fid = static_cast<std::int64_t>(inst.number.at("parcel_fid"));
    EXPECT_TRUE(seen.insert(fid).second) << "parcel " << fid << " has two instances";
    const double error = inst.number.at("error_m");
    EXPECT_LE(error, eps);
    // Recomputed independently of the run: compare() of the word and the structure afresh.
    const auto& w = layer.prepared[layer.by_fid.at(word_fid.at(static_cast<std::int64_t>(inst.number.at("word_id"))))];
    const auto& s = layer.prepared[layer.by_fid.at(fid)];
    // (A word's own instance is exact: 0.) The error held to eps is the error on the shapes,
    // at the rotation written (compare()'s, or the vertices' or a turned one where the shapes
    // need it), recomputed here from the structures and the row alone.
    const auto c = similarity::compare(w, s, {});
    if (&w == &s) {
      EXPECT_EQ(error, 0.0) << "parcel " << fid;
    } else {
      similarity::comparison written = c;
      written.rotation_deg = inst.number.at("rotation_deg");
      if (std::abs(std::remainder(written.rotation_deg - c.rotation_deg, 360.0)) > 1e-9) ++turned;
      const std::size_t wi = layer.by_fid.at(word_fid.at(static_cast<std::int64_t>(inst.number.at("word_id")))), si = layer.by_fid.at(fid);
      const auto& member = layer.built.result.structures[si];
      const double turn = geom::layer_axis_turn(*layer.built.frame, member.origin_lonlat.x, member.origin_lonlat.y);
      const double sampled = similarity::sampled_error(w, s, written, {});
      const double on_shapes = reconstruct::shape_error(layer.built.result.structures[wi], w, member, s, written, {}, turn);
      EXPECT_NEAR(on_shapes, error, 1e-9) << "parcel " << fid;
      shape_above += on_shapes > sampled ? 1 : 0;
    }
    // The geometry written is the alignment measured: the instance's own rays, cast from the
    // structure's centroid in its local frame at zero rotation, differ from the structure's
    // by the parcel term (rays of the rotated word fall between the word's own, hence the
    // tolerance), and a word within eps of its structure overlaps it.
    const auto& st = layer.built.result.structures[layer.by_fid.at(fid)];
    const auto& sig = layer.sigs[layer.by_fid.at(fid)];
    std::vector<unsigned char> wkb(static_cast<std::size_t>(inst.geometry->WkbSize()));
    inst.geometry->exportToWkb(wkbNDR, wkb.data(), wkbVariantIso);
    const auto g = geom::from_wkb(layer.built.geos, wkb.data(), wkb.size());
    std::vector<geom::lonlat_ring> rings;
    ASSERT_TRUE(layer.built.frame->rings_lonlat(layer.built.geos, g.get(), rings));
    const auto local = geom::to_local(*layer.built.frame, rings, st.origin_lonlat.x, st.origin_lonlat.y);
    double sum = 0;
    for (int j = 0; j < sig.samples; ++j) {
      const double r = similarity::farthest_crossing(local, sig.centroid, 2 * M_PI * j / sig.samples);
      const double d = r - sig.parcel_radius[static_cast<std::size_t>(j)];
      sum += d * d;
    }
    const double placed = std::sqrt(sum / sig.samples);
    // The placed geometry's N rays, as a check casting N rays would cast them, are within the error.
    EXPECT_LE(placed, error + 0.01) << "parcel " << fid;
    worst_discrepancy = std::max(worst_discrepancy, std::abs(placed - inst.number.at("parcel_error_m")));
    EXPECT_NEAR(placed, inst.number.at("parcel_error_m"), 0.02 + 0.05 * inst.number.at("parcel_error_m")) << "parcel " << fid;
    EXPECT_GT(inst.number.at("iou"), 0.3) << "parcel " << fid;
    iou_sum += inst.number.at("iou");
  }
  std::cout << "placed radial RMS against parcel_error_m: largest difference " << worst_discrepancy << " m; " << shape_above
            << " errors on the shapes above the spectra's, " << turned << " rotations turned for them\n";
  EXPECT_GT(iou_sum / static_cast<double>(instances.size()), 0.9);
}

// The error written is confirmed on the shapes, as an independent check casts its rays
// (expect_errors_confirmed_on_rays). The spectra alone understate a few of these copies by
// metres: a ray along a radial edge of the word, turned, jumps from the edge's near end to its
// far end.
TEST(Dictionary, TurnedCopiesAreHeldToTheirShapesAsAnIndependentCheckCastsThemAndAddNoWords) {
  const std::string dir = test::scratch_dir("dictionary-shapes");
  const std::string city = tiled_bubenec(dir, 10);
  const std::string output = dir + "/out.gpkg";
  const double eps = 1.0;
  const json report = build({{"parcels", city}, {"parcels_layer", "plots"}, {"eps", eps}, {"output", output}});
  double worst_excess = -1;
  const std::size_t checked = expect_errors_confirmed_on_rays(city, output, eps, worst_excess);
  EXPECT_EQ(checked, 4060u);  // 10 x 407 plots, one of them below min_area_m2 in each copy
  const auto& q = report["dictionary"]["queue"];
  std::cout << report["dictionary"]["words"] << " words; " << q["shape_moved"] << " instances moved and " << q["shape_words"]
            << " words made by the shape check; largest RMS above the error " << worst_excess << " m\n";
  // Copies add no shape, so the city needs hardly more words than one copy of the block. (Held
  // to the larger of the spectra's error and the shapes', with the words' cover measured on the
  // spectra alone, it took 300 where the block took 215.)
  const std::string block_dir = test::scratch_dir("dictionary-shapes-block");
  const json alone = build({{"parcels", tiled_bubenec(block_dir, 1)}, {"parcels_layer", "plots"}, {"eps", eps}, {"output", block_dir + "/out.gpkg"}});
  const int words = report["dictionary"]["words"].get<int>(), block_words = alone["dictionary"]["words"].get<int>();
  std::cout << "one copy of the block: " << block_words << " words\n";
  EXPECT_LE(words, 1.06 * block_words) << "ten copies of the block against one";
}

// A diverse city: 11 copies of the Bubenec block, each stretched and sheared, so no two copies
// of a shape are alike and the class tree has few families. Its 4 466 structures are past
// full_graph_limit, so this is the large layers' path. The words must be no more than a greedy
// set cover finds over every pair within eps at the error instances are held to, computed here
// from the structures alone (every pair whose compare() distance is within 1.25 eps measured on
// the shapes, both ways); and every error is confirmed on the rays as an independent check
// casts them. (Held to each 64-ray grid, with the queue's words alone as candidates above 4 096
// structures and the spectra's cover pairs, the dictionary took 1 342 words on this city; the
// greedy cover takes 1 108.)
TEST(Dictionary, DiverseCityTakesNoMoreWordsThanAGreedyCoverOfEveryPair) {
  const std::string dir = test::scratch_dir("dictionary-diverse");
  const std::string city = tiled_bubenec(dir, 11, 0.15);
  const std::string output = dir + "/out.gpkg";
  const double eps = 1.0;
  const json report = build({{"parcels", city}, {"parcels_layer", "plots"}, {"eps", eps}, {"output", output}});
  double worst_excess = -1;
  const std::size_t checked = expect_errors_confirmed_on_rays(city, output, eps, worst_excess);
  ASSERT_GT(checked, 4096u);  // past full_graph_limit

  signed_layer layer;
  sign(layer, {city, "plots"});
  const auto& structures = layer.built.result.structures;
  const std::size_t n = structures.size();
  const std::vector<double> layer_turn = geom::layer_axis_turns(*layer.built.frame, structures, progress());
  const similarity::compare_options o;
  const double reach = 1.25 * eps;
  std::vector<std::vector<std::size_t>> covers(n);  // per word, the structures within eps of it
  for (std::size_t i = 0; i < n; ++i) covers[i].push_back(i);
  auto within = [&](std::size_t word, std::size_t member) {
    const auto found = similarity::compare(layer.prepared[word], layer.prepared[member], o);
    if (!(found.distance <= reach)) return false;
    const auto held = reconstruct::held_alignment(structures[word], layer.prepared[word], structures[member], layer.prepared[member], found, o,
                                                  layer_turn[member], eps);
    return held.distance <= eps;
  };
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      if (similarity::spectral_lower_bound(layer.prepared[i], layer.prepared[j], o) * (1 - 1e-6) > reach) continue;
      if (within(i, j)) covers[i].push_back(j);
      if (within(j, i)) covers[j].push_back(i);
    }
  // Greedy: the word covering most of what is left, ties to the lower index.
  std::vector<bool> covered(n, false);
  std::size_t left = n, greedy_words = 0;
  while (left > 0) {
    std::size_t best = 0, best_gain = 0;
    for (std::size_t w = 0; w < n; ++w) {
      std::size_t gain = 0;
      for (const std::size_t m : covers[w]) gain += covered[m] ? 0 : 1;
      if (gain > best_gain) { best = w; best_gain = gain; }
    }
    for (const std::size_t m : covers[best])
      if (!covered[m]) { covered[m] = true; --left; }
    ++greedy_words;
  }
  const std::size_t words = report["dictionary"]["words"].get<std::size_t>();
  std::cout << n << " structures: " << words << " words; a greedy cover of every pair " << greedy_words
            << "; largest RMS above the error " << worst_excess << " m\n";
  EXPECT_LE(words, greedy_words);
}

// The clusters grown from the sites and the adjacency alone (what a build in partitions does
// across its borders) are the queue's, whatever it merged meanwhile: the same structures in
// the same clusters, numbered alike, with the same centres and radii, at a tight radius limit
// and the default, with site-steering on and off.
TEST(Dictionary, ClustersGrownAloneAreTheQueues) {
  const std::string dir = test::scratch_dir("dictionary-clusters");
  const std::string city = tiled_bubenec(dir, 3, 0.15);
  signed_layer layer;
  sign(layer, {city, "plots"});
  const auto& structures = layer.built.result.structures;
  const auto sites = dictionary::layer_sites(*layer.built.frame, structures, layer.sigs);
  const auto adjacency = dictionary::adjacency(layer.built.geos, structures, 1.0);
  for (const double radius : {40.0, 150.0})
    for (const double lambda : {0.0, 0.5}) {
      dictionary::options o;
      o.cluster_radius_max_m = radius;
      o.lambda = lambda;
      const dictionary::discovery d = dictionary::discover(layer.prepared, sites, adjacency, o, progress());
      const dictionary::grown_clusters grown = dictionary::grow_clusters(sites, adjacency, radius);
      EXPECT_EQ(grown.joins, d.stats.joins) << "radius " << radius << ", lambda " << lambda;
      EXPECT_GT(grown.joins, structures.size() / 4);
      ASSERT_EQ(grown.cluster_of, d.cluster_of) << "radius " << radius << ", lambda " << lambda;
      for (const auto& site : d.sites) {
        const auto& c = grown.clusters.at(static_cast<std::size_t>(site.id - 1));
        EXPECT_EQ(c.structures, site.structures.size());
        EXPECT_EQ(c.radius_m, site.radius_m);
        EXPECT_EQ(c.x, site.x);
        EXPECT_EQ(c.y, site.y);
      }
    }
}

// What a build in partitions merges once: on copies of one block turned at random angles, most
// structures of the later copies are duplicates (at 2 % of eps) of a lower structure, one that
// is itself no duplicate (not all: the rays of a turned copy fall elsewhere on its boundary);
// on a diverse city (each copy stretched and sheared) almost none is.
TEST(Dictionary, DuplicateWordsAreTheCopiesOfAShapeAndOnlyThem) {
  const dictionary::options o;
  for (const double distort : {0.0, 0.15}) {
    const std::string dir = test::scratch_dir(distort > 0 ? "dictionary-duplicates-diverse" : "dictionary-duplicates");
    signed_layer layer;
    sign(layer, {tiled_bubenec(dir, 3, distort), "plots"});
    const std::size_t n = layer.prepared.size();
    const std::vector<std::uint32_t> copy_of = dictionary::duplicate_of(layer.prepared, 0.02 * o.eps, o, progress());
    ASSERT_EQ(copy_of.size(), n);
    std::size_t copies = 0;
    for (std::size_t c = 0; c < n; ++c) {
      EXPECT_LE(copy_of[c], c);
      EXPECT_EQ(copy_of[copy_of[c]], copy_of[c]) << "structure " << c << " is a copy of a copy";
      if (copy_of[c] == c) continue;
      ++copies;
      const auto found = similarity::compare(layer.prepared[copy_of[c]], layer.prepared[c], o.compare);
      EXPECT_LE(similarity::sampled_error(layer.prepared[copy_of[c]], layer.prepared[c], found, o.compare), 0.02 * o.eps);
    }
    std::cout << "distort " << distort << ": " << copies << " of " << n << " structures are duplicates\n";
    if (distort == 0) EXPECT_GE(copies, n / 3);  // half the second and third copies at least
    else EXPECT_LE(copies, n / 50);
  }
}

// A build in partitions measures a partition's structures against the candidate words a block
// of them at a time (its spectra beside the block's alone): the pairs must be those of every
// candidate at once, held on the shapes alike, on copies of one block turned at random and on a
// diverse city, for blocks of several sizes.
TEST(Dictionary, MergePairsTakenInBlocksAreThoseOfAllCandidatesAtOnce) {
  // At 8 m most structures have more candidates within reach than the merge takes: the later
  // blocks then measure only those nearer than the ones already reached.
  for (const auto& [distort, eps] : {std::pair{0.0, 1.0}, std::pair{0.15, 1.0}, std::pair{0.15, 8.0}}) {
    const std::string dir = test::scratch_dir(distort > 0 ? "dictionary-merge-blocks-diverse" : "dictionary-merge-blocks");
    signed_layer layer;
    sign(layer, {tiled_bubenec(dir, 3, distort), "plots"});
    const auto& structures = layer.built.result.structures;
    const std::vector<double> layer_turn = geom::layer_axis_turns(*layer.built.frame, structures, progress());
    // Every third structure a candidate, the others the partition's members, each with an own
    // word (a candidate, at an error) as its partition would give it.
    std::vector<std::size_t> candidates, members;
    for (std::size_t i = 0; i < structures.size(); ++i) (i % 3 == 0 ? candidates : members).push_back(i);
    std::vector<dictionary::own_word> own;
    for (std::size_t m = 0; m < members.size(); ++m) own.push_back({static_cast<std::uint32_t>((7 * m) % candidates.size()), 0.75 * eps});
    // The pairs of candidates [from, to) and every member, the shapes holding them as a build's
    // do: the blocks reached in candidate order, then measured (from the last, as measure()
    // takes them in any order).
    const auto blocks_of = [&](std::size_t size) {
      dictionary::merge_pairing pairing(own);
      std::vector<std::pair<std::size_t, std::size_t>> spans;
      for (std::size_t from = 0; from < candidates.size(); from += size) spans.push_back({from, std::min(candidates.size(), from + size)});
      for (const bool measuring : {false, true})
        for (std::size_t k = 0; k < spans.size(); ++k) {
          const auto [from, to] = spans[measuring ? spans.size() - 1 - k : k];
          std::vector<std::size_t> at;  // a structure's index, per entry of `all`
          for (std::size_t c = from; c < to; ++c) at.push_back(candidates[c]);
          at.insert(at.end(), members.begin(), members.end());
          std::vector<similarity::prepared> all;
          for (const std::size_t i : at) all.push_back(layer.prepared[i]);
          dictionary::options o;
          o.eps = eps;
          o.held_alignment = [&](std::size_t word, std::size_t member, const similarity::comparison& found, bool turns) {
            const std::size_t w = at[word], s = at[member];
            return reconstruct::held_alignment(structures[w], layer.prepared[w], structures[s], layer.prepared[s], found, o.compare, layer_turn[s], o.eps,
                                               turns);
          };
          if (measuring) pairing.measure(all, to - from, static_cast<std::uint32_t>(from), o, progress());
          else pairing.reach(all, to - from, static_cast<std::uint32_t>(from), o, progress());
        }
      return pairing.finish();
    };
    const std::vector<std::vector<dictionary::cover_entry>> expected = blocks_of(candidates.size());
    std::size_t pairs = 0, few = 0, most = 0;
    for (const auto& m : expected) {
      pairs += m.size();
      few += m.size() < 16 ? 1 : 0;
      most = std::max(most, m.size());
    }
    std::cout << "distort " << distort << ", eps " << eps << ": " << candidates.size() << " candidates, " << members.size() << " members, " << pairs
              << " pairs (at most " << most << " a member), " << few << " members with fewer than 16\n";
    EXPECT_GT(pairs, 2 * members.size());
    if (eps == 1.0) EXPECT_GT(few, 0u);
    else EXPECT_GT(most, 100u);
    for (const std::size_t size : {1, 7, 64}) {
      const std::vector<std::vector<dictionary::cover_entry>> got = blocks_of(size);
      ASSERT_EQ(got.size(), expected.size());
      for (std::size_t m = 0; m < got.size(); ++m) {
        ASSERT_EQ(got[m].size(), expected[m].size()) << "distort " << distort << ", eps " << eps << ", blocks of " << size << ", member " << m;
        for (std::size_t k = 0; k < got[m].size(); ++k) {
          EXPECT_EQ(got[m][k].candidate, expected[m][k].candidate) << "member " << m;
          EXPECT_EQ(got[m][k].distance, expected[m][k].distance) << "member " << m;
          EXPECT_EQ(got[m][k].held, expected[m][k].held) << "member " << m;
        }
      }
    }
  }
}

TEST(Dictionary, WordsNeverIncreaseWithEps) {
  const std::string dir = test::scratch_dir("dictionary-monotone");
  const std::string plots = test::sample_data("bubenec.gpkg");
  std::int64_t previous = std::numeric_limits<std::int64_t>::max();
  for (const double eps : {0.25, 0.5, 1.0, 2.0, 4.0}) {
    const std::string output = dir + "/out-" + std::to_string(eps) + ".gpkg";
    const json report = build({{"parcels", plots}, {"parcels_layer", "plots"}, {"eps", eps}, {"output", output}});
    const std::int64_t words = report["dictionary"]["words"];
    EXPECT_LE(words, previous) << "eps " << eps;
    EXPECT_LE(report["dictionary"]["error"]["max"].get<double>(), eps);
    EXPECT_EQ(read_layer(output, "instances").size(), report["dictionary"]["structures"].get<std::size_t>());
    previous = words;
  }
  EXPECT_LT(previous, 100);
}

TEST(Dictionary, LambdaGivesCompactWordSitesAtAFewMoreWords) {
  const std::string dir = test::scratch_dir("dictionary-lambda");
  const std::string tenerife = test::sample_data("tenerife.gpkg");
  const json none = build({{"parcels", tenerife}, {"parcels_layer", "parcels"}, {"eps", 1.0}, {"lambda", 0.0}, {"cluster_radius_max_m", 40.0}, {"output", dir + "/a.gpkg"}});
  const json some = build({{"parcels", tenerife}, {"parcels_layer", "parcels"}, {"eps", 1.0}, {"lambda", 0.7}, {"cluster_radius_max_m", 40.0}, {"output", dir + "/b.gpkg"}});
  const auto& a = none["dictionary"];
  const auto& b = some["dictionary"];
  std::cout << "lambda 0: " << a["words"] << " words, " << a["word_sites"].dump() << "\nlambda 0.7: " << b["words"] << " words, "
            << b["word_sites"].dump() << "\n";
  EXPECT_LE(b["word_sites"]["count"].get<double>(), a["word_sites"]["count"].get<double>());
  EXPECT_LE(b["words"].get<double>(), 1.1 * a["words"].get<double>());
  EXPECT_LE(b["error"]["max"].get<double>(), 1.0);
}

TEST(Dictionary, MinimumIouIsHonoured) {
  const std::string dir = test::scratch_dir("dictionary-iou");
  const std::string plots = test::sample_data("bubenec.gpkg");
  const json report = build({{"parcels", plots}, {"parcels_layer", "plots"}, {"eps", 2.0}, {"min_iou", 0.9}, {"output", dir + "/out.gpkg"}});
  for (const auto& inst : read_layer(dir + "/out.gpkg", "instances")) EXPECT_GE(inst.number.at("iou"), 0.9 - 1e-9);
  const json free = build({{"parcels", plots}, {"parcels_layer", "plots"}, {"eps", 2.0}, {"output", dir + "/free.gpkg"}});
  EXPECT_GE(report["dictionary"]["words"].get<int>(), free["dictionary"]["words"].get<int>());
  EXPECT_LT(free["dictionary"]["iou"]["min"].get<double>(), 0.9);  // else the condition would not be tested
}

TEST(Dictionary, TwoRunsWriteTheSameBytes) {
  const std::string dir = test::scratch_dir("dictionary-determinism");
  const std::string plots = test::sample_data("bubenec.gpkg");
  // The same request twice (the output path is part of the request the run table records).
  std::string first;
  for (int run = 0; run < 2; ++run) {
    build({{"parcels", plots}, {"parcels_layer", "plots"}, {"buildings", plots}, {"buildings_layer", "buildings"}, {"eps", 1.0},
           {"lambda", 0.5}, {"mirror", true}, {"output", dir + "/out.gpkg"}});
    if (run == 0) first = test::digest(dir + "/out.gpkg");
  }
  EXPECT_EQ(first, test::digest(dir + "/out.gpkg"));
}

}  // namespace
}  // namespace urbandict
