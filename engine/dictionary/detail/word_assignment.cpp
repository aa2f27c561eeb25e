#include <algorithm>
#include <numeric>
#include <utility>

#include "dictionary/detail/word_cover.hpp"
#include "similarity/sampled_error.hpp"

namespace urbandict::dictionary::detail {

void word_cover::retire_words() {
  m_out.stats.retired = m_queue_words.size() > m_chosen.size() ? m_queue_words.size() - m_chosen.size() : 0;
  // The words the local search dropped, as one step of the curves; and the sites they leave.
  for (const std::uint32_t r : m_queue_rep)
    if (!m_alive[m_candidate_of[r]]) m_queue.site_words_change(m_queue.cluster_of(r), -1);
  for (const std::uint32_t c : m_chosen)
    if (m_node_of[m_candidate_rep[c]] == 0) m_queue.site_words_change(m_queue.cluster_of(m_candidate_rep[c]), +1);
  m_queue.set_live_classes(m_chosen.size());
  if (m_o.retire) m_queue.record(m_out, step_kind::retire, 0.0, 0.0);
}

void word_cover::assign() {
  const std::size_t n = m_all.size();
  // Final: every structure under the word that holds it; one the mending did not settle
  // (no chosen word within eps on its shapes) goes to settle_shape_failures.
  m_final_index.assign(m_candidates, none);
  for (std::uint32_t c = 0; c < m_candidates; ++c)
    if (m_alive[c]) {
      m_final_index[c] = static_cast<std::uint32_t>(m_out.words.size());
      word wd;
      wd.representative = m_candidate_rep[c];
      wd.node = m_node_of[m_candidate_rep[c]] != 0 ? m_node_of[m_candidate_rep[c]] : static_cast<std::int64_t>(m_candidate_rep[c]) + 1;
      m_out.words.push_back(std::move(wd));
    }
  m_out.instances.resize(n);
  m_failed.assign(n, 0);
  for (std::uint32_t s = 0; s < n; ++s) {
    std::uint32_t c = m_held_by[s];
    if (c == none || !m_alive[c]) {
      const cover_entry* e = best_other(s, none);
      // Its pairs all refused by the shapes: it keeps one of the chosen words for now.
      c = e != nullptr ? e->candidate : m_chosen.front();
      m_failed[s] = 1;
    }
    m_out.instances[s].word = m_final_index[c];
    m_out.instances[s].alignment = m_held[s];
    m_out.words[m_final_index[c]].members.push_back(s);
  }
  settle_shape_failures();
  for (auto& w : m_out.words) {
    double sum = 0;
    for (const std::size_t m : w.members) {
      const double e = m_out.instances[m].alignment.distance;
      w.max_error = std::max(w.max_error, e);
      sum += e;
    }
    w.mean_error = w.members.empty() ? 0.0 : sum / static_cast<double>(w.members.size());
  }
}

const cover_entry* word_cover::best_other(std::uint32_t s, std::uint32_t skip) const {
  for (const auto& e : m_cover[s])
    if (e.candidate != skip && m_alive[e.candidate]) return &e;
  return nullptr;
}

// The structures whose word failed the shape check, in index order: each moves to the
// nearest other word within eps (the local search's candidates, in the order of their sampled
// error, at their own angles, then turned; then the words this made) whose shapes pass too,
// or becomes a word itself.
void word_cover::settle_shape_failures() {
  const std::size_t n = m_all.size();
  std::vector<std::size_t> made;  // indices into out.words of the words made here
  for (std::size_t s = 0; s < n; ++s) {
    if (!m_failed[s]) continue;
    m_p.check();
    comparison alignment;
    const std::optional<std::size_t> moved_to = another_word(s, alignment);
    auto& old_members = m_out.words[m_out.instances[s].word].members;
    old_members.erase(std::find(old_members.begin(), old_members.end(), s));
    if (moved_to) {
      ++m_out.stats.shape_moved;
      m_out.instances[s].word = *moved_to;
      m_out.instances[s].alignment = alignment;
      auto& members = m_out.words[*moved_to].members;
      members.insert(std::upper_bound(members.begin(), members.end(), s), s);
      continue;
    }
    ++m_out.stats.shape_words;
    word wd;
    wd.representative = s;
    wd.node = static_cast<std::int64_t>(s) + 1;  // its leaf in the class tree
    wd.members = {s};
    m_out.instances[s].word = m_out.words.size();
    m_out.instances[s].alignment = comparison{};
    made.push_back(m_out.words.size());
    m_out.words.push_back(std::move(wd));
    m_queue.site_words_change(m_queue.cluster_of(s), +1);
  }
  if (made.empty()) return;
  m_queue.set_live_classes(m_queue.live_classes() + made.size());
  order_words();
  if (!m_out.steps.empty() && m_out.steps.back().kind == step_kind::retire) m_queue.restate(m_out.steps.back());
}

std::optional<std::size_t> word_cover::another_word(std::size_t s, comparison& alignment) {
  std::optional<std::size_t> moved_to;
  auto try_word = [&](std::size_t w, bool turns) {
    const std::size_t r = m_out.words[w].representative;
    if (w == m_out.instances[s].word) return false;
    const comparison c = instance_under(r, s, turns);
    m_queue.count_compares(1);
    if (!(c.distance <= m_o.eps) || (m_o.admissible && !m_o.admissible(r, s, c))) return false;
    moved_to = w;
    alignment = c;
    return true;
  };
  // The other words at their spectra's angles first (the turns cost 80 measurements a word).
  for (const bool turns : {false, true})
    for (const auto& e : m_cover[s])
      if (!moved_to && m_alive[e.candidate] && try_word(m_final_index[e.candidate], turns)) break;
  // Then any word of the dictionary (a cut's cover holds only the structure's own class),
  // nearest by the spectral lower bound first, as far as the shapes can accept a pair; the
  // words made here are among them.
  if (!moved_to) {
    std::vector<std::pair<double, std::size_t>> near;
    for (std::size_t w = 0; w < m_out.words.size(); ++w) {
      const double bound = similarity::spectral_lower_bound(m_all[m_out.words[w].representative], m_all[s], m_o.compare) * (1 - bound_slack);
      if (bound <= m_o.eps * (1 + shape_band)) near.emplace_back(bound, w);
    }
    std::sort(near.begin(), near.end());
    for (const auto& [bound, w] : near)
      if (try_word(w, true)) break;
  }
  return moved_to;
}

void word_cover::order_words() {
  // The words stay ordered by representative (what the layers number them by).
  std::vector<std::size_t> order(m_out.words.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return m_out.words[x].representative < m_out.words[y].representative; });
  std::vector<std::size_t> renumber(order.size());
  std::vector<word> sorted;
  sorted.reserve(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    renumber[order[i]] = i;
    sorted.push_back(std::move(m_out.words[order[i]]));
  }
  m_out.words = std::move(sorted);
  for (auto& inst : m_out.instances) inst.word = renumber[inst.word];

}

// Clusters: numbered 1.. by their lowest structure; the sites are those holding words.
cluster_site word_cover::site_of(std::size_t r) const {
  const cluster& k = m_queue.cluster_at(m_queue.cluster_of(r));
  cluster_site site;
  site.id = m_out.cluster_of[r];
  site.structures.assign(k.members.begin(), k.members.end());
  site.radius_m = k.radius;
  site.x = k.sx / static_cast<double>(k.members.size());
  site.y = k.sy / static_cast<double>(k.members.size());
  return site;
}

void word_cover::number_sites() {
  const std::size_t n = m_all.size();
  std::vector<std::int64_t> cluster_id(n, 0);
  std::int64_t next_id = 0;
  m_out.cluster_of.resize(n);
  for (std::uint32_t s = 0; s < n; ++s) {
    const std::uint32_t c = m_queue.cluster_of(s);
    if (cluster_id[c] == 0) cluster_id[c] = ++next_id;
    m_out.cluster_of[s] = cluster_id[c];
  }
  std::vector<std::int64_t> site_index(static_cast<std::size_t>(next_id) + 1, -1);
  for (std::size_t w = 0; w < m_out.words.size(); ++w) {
    const std::size_t r = m_out.words[w].representative;
    const std::int64_t id = m_out.cluster_of[r];
    m_out.words[w].cluster = id;
    if (site_index[static_cast<std::size_t>(id)] < 0) {
      site_index[static_cast<std::size_t>(id)] = static_cast<std::int64_t>(m_out.sites.size());
      m_out.sites.push_back(site_of(r));
    }
    auto& site = m_out.sites[static_cast<std::size_t>(site_index[static_cast<std::size_t>(id)])];
    site.words.push_back(w);
    site.served += m_out.words[w].members.size();
  }
  std::sort(m_out.sites.begin(), m_out.sites.end(), [](const cluster_site& x, const cluster_site& y) { return x.id < y.id; });
}

}  // namespace urbandict::dictionary::detail
