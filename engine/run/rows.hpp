#pragma once
// Small conversions for output rows, shared by the run's layers.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "io/layer_writer.hpp"

namespace urbandict::run {

// FIDs as the layers store them: ascending as given, comma-separated.
inline std::string joined(const std::vector<std::int64_t>& ids) {
  std::string s;
  for (auto id : ids) s += (s.empty() ? "" : ",") + std::to_string(id);
  return s;
}

// One row of the run table: a key and its value.
inline io::output_row run_row(const std::string& key, const std::string& value) {
  io::row_builder row("run");
  return row.set("key", key).set("value", value).take();
}

// A value that may be missing, as a field: NULL when missing.
inline io::field_value optional_field(const std::optional<double>& v) {
  return v ? io::field_value(*v) : io::field_value(std::monostate{});
}

}  // namespace urbandict::run
