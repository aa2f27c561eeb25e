#include "support/tiled_city.hpp"

#include <cmath>
#include <filesystem>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

#include <ogrsf_frmts.h>

#include "support/test_support.hpp"

namespace urbandict::test {
namespace {

// Stretches by (sx, sy) and shears by k about (cx, cy): x' = cx + sx (x + k y), y' = cy + sy y.
void distort_polygon(OGRPolygon* polygon, double cx, double cy, double sx, double sy, double k) {
  for (auto* ring : *polygon)
    for (int i = 0; i < ring->getNumPoints(); ++i) {
      const double x = ring->getX(i) - cx, y = ring->getY(i) - cy;
      ring->setPoint(i, cx + sx * (x + k * y), cy + sy * y);
    }
}

struct dataset_closer {
  void operator()(GDALDataset* ds) const { GDALClose(ds); }
};
using dataset_ptr = std::unique_ptr<GDALDataset, dataset_closer>;

}  // namespace

std::map<std::int64_t, std::size_t> write_tiled_city(const std::string& path, const tiling& t) {
  GDALAllRegister();
  const dataset_ptr src(GDALDataset::Open(sample_data(t.sample).c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
  if (!src) throw std::runtime_error("cannot open the sample " + t.sample);
  OGRLayer* source = src->GetLayerByName(t.layer.c_str());
  if (source == nullptr) throw std::runtime_error("no layer " + t.layer + " in " + t.sample);
  OGRSpatialReference target;
  OGRSpatialReference* crs = source->GetSpatialRef();
  std::unique_ptr<OGRCoordinateTransformation> into;
  if (t.epsg != 0) {
    target.importFromEPSG(t.epsg);
    target.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    into.reset(OGRCreateCoordinateTransformation(crs, &target));
    if (!into) throw std::runtime_error("no transformation into EPSG:" + std::to_string(t.epsg));
    crs = &target;
  }

  std::vector<std::unique_ptr<OGRGeometry>> originals;
  OGREnvelope block;
  source->ResetReading();
  for (auto& f : *source) {
    originals.emplace_back(f->GetGeometryRef()->clone());
    if (into && originals.back()->transform(into.get()) != OGRERR_NONE)
      throw std::runtime_error("cannot take a shape of " + t.sample + " into EPSG:" + std::to_string(t.epsg));
    OGREnvelope e;
    originals.back()->getEnvelope(&e);
    block.Merge(e);
  }
  const double cx = 0.5 * (block.MinX + block.MaxX), cy = 0.5 * (block.MinY + block.MaxY);
  // The diagonal is more than twice any vertex's distance to the centre, so turned copies in
  // cells this wide never meet; a distorted copy grows by up to the factor 1 + D.
  const double cell = (std::hypot(block.MaxX - block.MinX, block.MaxY - block.MinY) + t.gap) * (1 + t.distort);
  const auto columns = static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(t.copies))));

  const std::string partial = path + ".partial.gpkg";
  std::filesystem::remove(partial);
  dataset_ptr out(GetGDALDriverManager()->GetDriverByName("GPKG")->Create(partial.c_str(), 0, 0, 0, GDT_Unknown, nullptr));
  if (!out) throw std::runtime_error("cannot create " + partial);
  OGRLayer* layer = out->CreateLayer(t.output_layer.c_str(), crs, wkbMultiPolygon, nullptr);
  if (layer == nullptr) throw std::runtime_error("cannot create the layer " + t.output_layer + " in " + partial);
  if (t.source_fields) {
    OGRFieldDefn source_field("src", OFTInteger), copy_field("copy", OFTInteger);
    if (layer->CreateField(&source_field) != OGRERR_NONE || layer->CreateField(&copy_field) != OGRERR_NONE)
      throw std::runtime_error("cannot add fields to " + partial);
  }
  std::mt19937 random(t.seed);
  std::uniform_real_distribution<double> turn(0.0, 2 * M_PI), stretch(1.0 - t.distort, 1.0 + t.distort), shear(-t.distort / 2, t.distort / 2);
  std::map<std::int64_t, std::size_t> source_of;
  if (layer->StartTransaction() != OGRERR_NONE) throw std::runtime_error("cannot write " + partial);
  for (std::size_t c = 0; c < t.copies && source_of.size() < t.max_features; ++c) {
    const double angle = turn(random);
    const bool distorted = t.distort > 0;
    const double sx = distorted ? stretch(random) : 1.0, sy = distorted ? stretch(random) : 1.0, k = distorted ? shear(random) : 0.0;
    const double dx = cell * static_cast<double>(c % columns), dy = -cell * static_cast<double>(c / columns);
    for (std::size_t i = 0; i < originals.size() && source_of.size() < t.max_features; ++i) {
      std::unique_ptr<OGRGeometry> g(originals[i]->clone());
      if (distorted) {
        if (wkbFlatten(g->getGeometryType()) == wkbPolygon) distort_polygon(g->toPolygon(), cx, cy, sx, sy, k);
        else for (auto* polygon : *g->toMultiPolygon()) distort_polygon(polygon, cx, cy, sx, sy, k);
      }
      move_rings(g.get(), angle, cx, cy, dx, dy);
      OGRFeature f(layer->GetLayerDefn());
      if (t.source_fields) {
        f.SetField("src", static_cast<int>(i));
        f.SetField("copy", static_cast<int>(c));
      }
      f.SetGeometry(g.get());
      if (layer->CreateFeature(&f) != OGRERR_NONE) throw std::runtime_error("cannot write " + partial);
      source_of[f.GetFID()] = i;
    }
  }
  if (layer->CommitTransaction() != OGRERR_NONE) throw std::runtime_error("cannot write " + partial);
  out.reset();
  std::filesystem::rename(partial, path);
  return source_of;
}

}  // namespace urbandict::test
