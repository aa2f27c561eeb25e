#pragma once
// Families: the class tree cut at a small share of eps, each family the structures within that
// of one representative (copies of one shape, near enough). The words' cover takes their
// representatives as candidates and covers them whole as a problem of its own (word_cover.hpp).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "dictionary/discover.hpp"

namespace urbandict::dictionary::detail {

// Families are cut from the class tree at this share of eps (word_cover::choose_candidates()).
constexpr double family_share = 0.1;

// The class tree cut at `within`: every structure under its highest node formed within it.
struct family_cut {
  std::vector<std::uint32_t> representatives;        // per family, its node's representative
  std::vector<std::vector<std::uint32_t>> members;   // per family, ascending
};

family_cut cut_families(const std::vector<dictionary::tree_node>& tree, std::size_t structures, double within);

}  // namespace urbandict::dictionary::detail
