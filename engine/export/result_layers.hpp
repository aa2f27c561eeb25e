#pragma once
// Opening a build's result GeoPackage read-only, for the exports.
#include <memory>
#include <string>

class GDALDataset;

namespace urbandict::exporting {

struct dataset_closer {
  void operator()(GDALDataset* ds) const noexcept;
};
using dataset_ptr = std::unique_ptr<GDALDataset, dataset_closer>;

// The result, read-only, checked to hold a dictionary layer (what every export needs).
// Throws urbandict::error(status::input_open / input_invalid) naming the file.
dataset_ptr open_result(const std::string& path);

}  // namespace urbandict::exporting
