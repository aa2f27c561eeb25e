#include "run/build_progress.hpp"

#include <algorithm>
#include <cmath>

namespace urbandict::run {

stage_shares shares_for(std::size_t structures) {
  const double lo = std::log(static_cast<double>(sample_city_structures)), hi = std::log(static_cast<double>(large_city_structures));
  const double at = std::log(static_cast<double>(std::max<std::size_t>(structures, 1)));
  const double t = std::clamp((at - lo) / (hi - lo), 0.0, 1.0);
  stage_shares s{};
  double sum = 0;
  for (std::size_t i = 0; i < build_stage_count; ++i) sum += s[i] = (1 - t) * sample_city_shares[i] + t * large_city_shares[i];
  for (double& v : s) v /= sum;
  return s;
}

build_progress_plan::build_progress_plan() : m_shares(large_city_shares), m_read_end(large_city_shares[0]) {}

void build_progress_plan::set_structures(std::size_t structures) { m_shares = shares_for(structures); }

std::pair<double, double> build_progress_plan::span(build_stage stage) const {
  const std::size_t index = static_cast<std::size_t>(stage);
  if (stage == build_stage::read) return {0.0, m_read_end};
  double rest = 0, before = 0;
  for (std::size_t i = 1; i < build_stage_count; ++i) {
    rest += m_shares[i];
    if (i < index) before += m_shares[i];
  }
  const double scale = (1.0 - m_read_end) / rest;
  return {m_read_end + before * scale, m_read_end + (before + m_shares[index]) * scale};
}

progress build_progress_plan::of(const progress& whole, build_stage stage) const {
  const auto [from, to] = span(stage);
  return whole.sub(from, to);
}

std::pair<double, double> build_progress_plan::result_span(std::size_t k, std::size_t results) const {
  const double from = span(build_stage::structures).first, to = span(build_stage::write).second;
  const double each = (to - from) / static_cast<double>(std::max<std::size_t>(results, 1));
  return {from + each * static_cast<double>(k), from + each * static_cast<double>(k + 1)};
}

double build_progress_plan::within_result(build_stage last) const {
  double upto = 0, all = 0;
  for (std::size_t i = static_cast<std::size_t>(build_stage::structures); i < build_stage_count; ++i) {
    all += m_shares[i];
    if (i <= static_cast<std::size_t>(last)) upto += m_shares[i];
  }
  return upto / all;
}

double build_progress_plan::structures_end_within_result() const { return within_result(build_stage::structures); }
double build_progress_plan::search_end_within_result() const { return within_result(build_stage::dictionary); }
double build_progress_plan::instances_end_within_result() const { return within_result(build_stage::instances); }

}  // namespace urbandict::run
