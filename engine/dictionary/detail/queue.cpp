#include "dictionary/detail/queue.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <iterator>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "core/stage_clock.hpp"
#include "dictionary/detail/word_cover.hpp"
#include "similarity/neighbours.hpp"
#include "similarity/sampled_error.hpp"

namespace urbandict::dictionary::detail {
namespace {

// Neighbour slots as their live classes or clusters (`find`), ascending, once each, without
// `self`.
template <class Find>
void resolve_neighbours(std::vector<std::uint32_t>& slots, std::uint32_t self, const Find& find) {
  for (auto& nb : slots) nb = find(nb);
  std::sort(slots.begin(), slots.end());
  slots.erase(std::unique(slots.begin(), slots.end()), slots.end());
  slots.erase(std::remove(slots.begin(), slots.end(), self), slots.end());
}

}  // namespace

discovery queue_run::run(const std::vector<adjacency_edge>& adjacency) {
  const std::size_t n = m_all.size();
  discovery out;
  if (n == 0) return out;
  if (!(m_o.eps > 0)) throw std::invalid_argument("eps must be greater than 0");
  stage_clock clock;
  auto lap = [&](double& into) { into = clock.lap(); };
  initialise(out);
  offer_merges(out);
  lap(out.stats.neighbours_s);
  m_p.report(searched_neighbours, "queue");
  offer_joins(adjacency);
  drain(out);
  // The heap and the queue's pair caches are done with; what comes next reuses their memory.
  m_queue.release();
  std::vector<std::vector<measured_entry>>().swap(m_measured);
  std::vector<std::vector<aligned_entry>>().swap(m_aligned);
  lap(out.stats.queue_s);
  out.stats.words_after_queue = live_classes();
  m_p.report(queue_drained, "retiring words");
  finish(out);
  lap(out.stats.search_s);
  out.stats.compares = m_compares;
  m_p.report(1.0, "dictionary");
  return out;
}

discovery queue_run::replay(const std::vector<adjacency_edge>& adjacency, const std::vector<tree_node>& tree, const std::vector<step_record>& steps) {
  const std::size_t n = m_all.size();
  discovery out;
  if (n == 0) return out;
  if (tree.size() < n) throw std::invalid_argument("the class tree has fewer leaves than there are structures");
  const std::vector<double> levels = tree_levels(tree);
  std::unordered_map<std::int64_t, std::size_t> merge_at_step;
  std::vector<std::array<std::int64_t, 2>> children(tree.size() + 1, {0, 0});
  for (std::size_t i = 0; i < tree.size(); ++i) {
    const tree_node& t = tree[i];
    if (t.node != static_cast<std::int64_t>(i) + 1 || t.representative >= n) throw std::invalid_argument("the class tree's nodes are not 1..N in order");
    if (i >= n) merge_at_step[t.step] = i;
    if (t.parent > 0) {
      if (t.parent <= t.node || t.parent > static_cast<std::int64_t>(tree.size())) throw std::invalid_argument("a class tree node has a parent before it");
      auto& c = children[static_cast<std::size_t>(t.parent)];
      (c[0] == 0 ? c[0] : c[1]) = t.node;
    }
  }
  initialise(out);
  offer_joins(adjacency);
  std::vector<std::uint32_t> slot_of_node(tree.size() + 1, none);
  for (std::uint32_t i = 0; i < n; ++i) slot_of_node[i + 1] = i;
  std::size_t done = 0;
  for (const step_record& s : steps) {
    if (++done % check_every == 0) m_p.report(0.8 * static_cast<double>(done) / static_cast<double>(steps.size()), "cutting the class tree");
    // The joins are a function of the sites and the adjacency alone, never of the merges: a
    // recorded join takes the next join these structures make, if any is left. A partitioned
    // build's steps hold each partition's joins, not the city's, so its cut grows the city's
    // clusters, across the partitions' borders, and takes what is left after the last merge.
    if (s.kind == step_kind::join) {
      replay_next_join(out);
      continue;
    }
    if (s.kind != step_kind::merge) continue;
    const auto found = merge_at_step.find(s.step);
    if (found == merge_at_step.end()) throw std::invalid_argument("merge step " + std::to_string(s.step) + " has no class tree node");
    const tree_node& t = tree[found->second];
    if (!(levels[found->second] <= m_o.eps)) continue;
    const auto& c = children[static_cast<std::size_t>(t.node)];
    if (c[0] == 0 || c[1] == 0) throw std::invalid_argument("class tree node " + std::to_string(t.node) + " does not have two children");
    std::uint32_t a = find_class(slot_of_node[static_cast<std::size_t>(c[0])]), b = find_class(slot_of_node[static_cast<std::size_t>(c[1])]);
    if (a > b) std::swap(a, b);
    choice merged;
    merged.rep = static_cast<std::uint32_t>(t.representative);
    merged.max_error = t.formed_at_error;
    // Not measured: a stand-in within the recorded bound; finish() measures each member once.
    merged.errors_a.assign(m_classes[a].members.size(), t.formed_at_error);
    merged.errors_b.assign(m_classes[b].members.size(), t.formed_at_error);
    execute_merge(out, a, b, std::move(merged), s.key);
    slot_of_node[static_cast<std::size_t>(t.node)] = a;
  }
  while (replay_next_join(out)) {
  }
  out.stats.words_after_queue = live_classes();
  m_p.report(0.8, "instances");
  finish(out);
  out.stats.compares = m_compares;
  m_p.report(1.0, "dictionary");
  return out;
}

bool queue_run::replay_next_join(discovery& out) {
  while (!m_queue.empty()) {
    const operation op = m_queue.top();
    m_queue.pop();
    if (stale(op)) continue;
    execute_join(out, op.a, op.b, op.key);
    return true;
  }
  return false;
}

void queue_run::finish(discovery& out) {
  word_cover search(*this, m_all, m_o, m_p, out);
  search.run();
}

void queue_run::initialise(discovery& out) {
  const std::size_t n = m_all.size();
  m_classes.resize(n);
  m_clusters.resize(n);
  m_class_parent.resize(n);
  m_cluster_parent.resize(n);
  m_cluster_of.resize(n);
  m_class_stamp.assign(n, 0);
  m_cluster_stamp.assign(n, 0);
  out.tree.resize(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    m_classes[i].rep = i;
    m_classes[i].members = {i};
    m_classes[i].errors = {0.0};
    m_classes[i].node = i + 1;
    m_class_parent[i] = i;
    m_cluster_parent[i] = i;
    m_cluster_of[i] = i;
    m_clusters[i].members = {i};
    m_clusters[i].sx = m_sites[i].x;
    m_clusters[i].sy = m_sites[i].y;
    m_clusters[i].radius = m_sites[i].reach_m;
    m_clusters[i].words = 1;
    out.tree[i] = {static_cast<std::int64_t>(i) + 1, 0, i, 1, 0.0, 0};
  }
  m_live_classes = n;
  m_live_clusters = n;
  m_word_sites = static_cast<std::int64_t>(n);
  m_site_radius_sum = 0;
  for (std::size_t i = 0; i < n; ++i) m_site_radius_sum += m_clusters[i].radius;
}

void queue_run::offer_merges(discovery& out) {
  similarity::knn_options knn;
  knn.k = m_o.candidates;
  knn.compare = m_o.compare;
  knn.threads = m_o.threads;
  similarity::knn_statistics stats;
  auto found = similarity::nearest_neighbours(m_all, knn, m_p.sub(0.0, searched_neighbours), &stats);
  out.stats.neighbour_compares = stats.compares;
  // One entry per pair within eps, from whichever list holds it (a pair may be in one list
  // only: the relation is not symmetric); both ends hold the same distance, compare being
  // symmetric. Each list is released once read: at city scale the lists (k neighbours of
  // 32 bytes per structure) and the entries made from them were the build's peak together.
  for (std::uint32_t i = 0; i < found.size(); ++i) {
    for (const auto& nb : found[i]) {
      if (!(nb.distance <= m_o.eps)) continue;
      const auto j = static_cast<std::uint32_t>(nb.index);
      m_initial.push_back({(1 - m_o.lambda) * nb.distance / m_o.eps, false, std::min(i, j), std::max(i, j), 0, 0, false});
    }
    std::vector<similarity::neighbour>().swap(found[i]);
  }
  std::vector<std::vector<similarity::neighbour>>().swap(found);
  std::sort(m_initial.begin(), m_initial.end(), [](const operation& x, const operation& y) { return x.a < y.a || (x.a == y.a && x.b < y.b); });
  m_initial.erase(std::unique(m_initial.begin(), m_initial.end(), [](const operation& x, const operation& y) { return x.a == y.a && x.b == y.b; }),
                  m_initial.end());
  m_initial.shrink_to_fit();
  out.stats.candidate_pairs = m_initial.size();
  for (const operation& op : m_initial) {
    m_classes[op.a].neighbours.push_back(op.b);
    m_classes[op.b].neighbours.push_back(op.a);
  }
}

void queue_run::offer_joins(const std::vector<adjacency_edge>& adjacency) {
  for (const auto& e : adjacency) {
    if (e.a >= m_clusters.size() || e.b >= m_clusters.size() || e.a == e.b) continue;
    m_clusters[e.a].neighbours.push_back(e.b);
    m_clusters[e.b].neighbours.push_back(e.a);
    offer_join(e.a, e.b);
  }
}

double queue_run::site_term(std::uint32_t structure, std::uint32_t skip_a, std::uint32_t skip_b) {
  const std::uint32_t c = find_cluster(m_cluster_of[structure]);
  std::int64_t words = m_clusters[c].words;
  if (find_cluster(m_cluster_of[skip_a]) == c) --words;
  if (skip_b != skip_a && find_cluster(m_cluster_of[skip_b]) == c) --words;
  return 1.0 / (1.0 + static_cast<double>(std::max<std::int64_t>(words, 0)));
}

std::optional<queue_run::choice> queue_run::evaluate_merge(std::uint32_t a, std::uint32_t b) {
  const klass& A = m_classes[a];
  const klass& B = m_classes[b];
  const std::size_t size = A.members.size() + B.members.size();
  std::vector<std::uint32_t> candidates;
  if (size <= static_cast<std::size_t>(std::max(m_o.medoid_limit, 2))) {
    candidates = A.members;
    candidates.insert(candidates.end(), B.members.begin(), B.members.end());
  } else {
    // The larger class's representative first (ties: the lower slot's); the other's only if
    // it fails. Trying both would cost the larger class's size in comparisons for a choice
    // the local search revisits anyway.
    const bool a_first = A.members.size() >= B.members.size();
    candidates = a_first ? std::vector<std::uint32_t>{A.rep, B.rep} : std::vector<std::uint32_t>{B.rep, A.rep};
  }
  const bool first_legal_wins = size > static_cast<std::size_t>(std::max(m_o.medoid_limit, 2));
  if (!first_legal_wins) std::sort(candidates.begin(), candidates.end());
  std::optional<choice> best;
  for (const std::uint32_t r : candidates) {
    if (best && first_legal_wins) break;
    choice c;
    c.rep = r;
    c.key = m_o.lambda > 0 ? m_o.lambda * site_term(r, A.rep, B.rep) : 0.0;
    bool legal = true;
    auto fill = [&](const klass& K, std::vector<double>& errors) {
      errors.resize(K.members.size());
      for (std::size_t i = 0; i < K.members.size() && legal; ++i) {
        if (r == K.rep) {
          errors[i] = K.errors[i];
        } else {
          const auto e = error_under(r, K.members[i]);
          if (!e) { legal = false; break; }
          errors[i] = *e;
        }
        c.max_error = std::max(c.max_error, errors[i]);
        c.sum_error += errors[i];
        // Cannot beat the best found so far: stop measuring this candidate.
        if (best && (1 - m_o.lambda) * c.max_error / m_o.eps + c.key > best->key) { legal = false; break; }
      }
    };
    fill(A, c.errors_a);
    if (legal) fill(B, c.errors_b);
    if (!legal) continue;
    c.key += (1 - m_o.lambda) * c.max_error / m_o.eps;
    if (!best || c.key < best->key || (c.key == best->key && c.sum_error < best->sum_error)) best = std::move(c);
  }
  return best;
}

void queue_run::offer_merge(std::uint32_t a, std::uint32_t b) {
  if (a == b) return;
  if (a > b) std::swap(a, b);
  const klass& A = m_classes[a];
  const klass& B = m_classes[b];
  const std::size_t size = A.members.size() + B.members.size();
  // With the representatives as the only candidates, each must be within eps of the other.
  // The spectral lower bound decides that without a comparison, and keys the entry: the
  // comparisons wait until the entry reaches the top (most never do: one of the two classes
  // merges elsewhere first).
  const measured_entry* cached = measured_before(A.rep, B.rep);
  const double distance = cached != nullptr ? cached->distance
                                            : similarity::spectral_lower_bound(m_all[A.rep], m_all[B.rep], m_o.compare) * (1 - bound_slack);
  if (!(distance <= m_o.eps) && size > static_cast<std::size_t>(std::max(m_o.medoid_limit, 2))) return;
  const double lower = (1 - m_o.lambda) * std::min(distance, m_o.eps) / m_o.eps;
  m_queue.push({lower, false, a, b, m_class_stamp[a], m_class_stamp[b], false});
}

double queue_run::union_radius(const cluster& x, const cluster& y) const {
  const double count = static_cast<double>(x.members.size() + y.members.size());
  const double cx = (x.sx + y.sx) / count, cy = (x.sy + y.sy) / count;
  double radius = 0;
  for (const cluster* k : {&x, &y})
    for (const std::uint32_t m : k->members)
      radius = std::max(radius, std::hypot(m_sites[m].x - cx, m_sites[m].y - cy) + m_sites[m].reach_m);
  return radius;
}

void queue_run::offer_join(std::uint32_t a, std::uint32_t b) {
  a = find_cluster(a);
  b = find_cluster(b);
  if (a == b) return;
  if (a > b) std::swap(a, b);
  const double radius = union_radius(m_clusters[a], m_clusters[b]);
  if (!(radius <= m_o.cluster_radius_max_m)) return;
  m_queue.push({radius / m_o.cluster_radius_max_m, true, a, b, m_cluster_stamp[a], m_cluster_stamp[b], true});
}

void queue_run::site_words_change(std::uint32_t cluster_slot, std::int64_t delta) {
  cluster& k = m_clusters[cluster_slot];
  const bool before = k.words > 0;
  k.words += delta;
  const bool after = k.words > 0;
  if (before && !after) { --m_word_sites; m_site_radius_sum -= k.radius; }
  if (!before && after) { ++m_word_sites; m_site_radius_sum += k.radius; }
}

void queue_run::record(discovery& out, step_kind kind, double cost, double key) {
  step_record s;
  s.step = static_cast<std::int64_t>(out.steps.size()) + 1;
  s.kind = kind;
  s.cost = cost;
  s.key = key;
  s.words = static_cast<std::int64_t>(m_live_classes);
  s.clusters = static_cast<std::int64_t>(m_live_clusters);
  s.word_sites = m_word_sites;
  s.mean_site_radius_m = m_word_sites > 0 ? m_site_radius_sum / static_cast<double>(m_word_sites) : 0.0;
  out.steps.push_back(s);
}

void queue_run::restate(step_record& s) const {
  s.words = static_cast<std::int64_t>(m_live_classes);
  s.word_sites = m_word_sites;
  s.mean_site_radius_m = m_word_sites > 0 ? m_site_radius_sum / static_cast<double>(m_word_sites) : 0.0;
}

void queue_run::execute_merge(discovery& out, std::uint32_t a, std::uint32_t b, choice&& c, double key) {
  klass& A = m_classes[a];
  klass& B = m_classes[b];
  const bool same_rep = c.rep == A.rep;
  site_words_change(find_cluster(m_cluster_of[A.rep]), -1);
  site_words_change(find_cluster(m_cluster_of[B.rep]), -1);
  site_words_change(find_cluster(m_cluster_of[c.rep]), +1);
  // The union, members ascending, with their errors to the new representative.
  std::vector<std::uint32_t> members;
  std::vector<double> errors;
  members.reserve(A.members.size() + B.members.size());
  errors.reserve(members.capacity());
  std::size_t i = 0, j = 0;
  while (i < A.members.size() || j < B.members.size()) {
    if (j == B.members.size() || (i < A.members.size() && A.members[i] < B.members[j])) {
      members.push_back(A.members[i]);
      errors.push_back(c.errors_a[i++]);
    } else {
      members.push_back(B.members[j]);
      errors.push_back(c.errors_b[j++]);
    }
  }
  const std::int64_t node = static_cast<std::int64_t>(out.tree.size()) + 1;
  out.tree[static_cast<std::size_t>(A.node - 1)].parent = node;
  out.tree[static_cast<std::size_t>(B.node - 1)].parent = node;
  out.tree.push_back({node, 0, c.rep, members.size(), c.max_error, static_cast<std::int64_t>(out.steps.size()) + 1});
  A.members = std::move(members);
  A.errors = std::move(errors);
  A.rep = c.rep;
  A.max_error = c.max_error;
  A.sum_error = c.sum_error;
  A.node = node;
  if (!same_rep) ++m_class_stamp[a];
  // A's entries stay good while its representative does; then only B's neighbours that A did
  // not have are offered (A's own are still queued). While A's next union can still be small
  // enough to try every member as the representative, each is offered again, as it is after
  // any change of it. (With a limit of 2 that is never: a pair keeping its representative
  // re-offered all its neighbours, 460 000 entries at 100 000 structures, each a duplicate.)
  const bool offer_new_only = same_rep && A.members.size() + 1 > static_cast<std::size_t>(std::max(m_o.medoid_limit, 2));
  std::vector<std::uint32_t> gained = std::move(B.neighbours);
  m_class_stamp[b] = dead;
  B.members.clear();
  B.members.shrink_to_fit();
  B.errors.clear();
  B.errors.shrink_to_fit();
  B.neighbours = {};
  m_class_parent[b] = a;
  --m_live_classes;
  ++out.stats.merges;
  record(out, step_kind::merge, c.max_error, key);
  // The merged class's neighbours, resolved and deduplicated: A's and B's, each offered again
  // (or, with the representative kept, only B's that A did not have).
  const auto find = [this](std::uint32_t s) { return find_class(s); };
  resolve_neighbours(A.neighbours, a, find);
  resolve_neighbours(gained, a, find);
  std::vector<std::uint32_t> offered, merged;
  if (offer_new_only) std::set_difference(gained.begin(), gained.end(), A.neighbours.begin(), A.neighbours.end(), std::back_inserter(offered));
  std::set_union(A.neighbours.begin(), A.neighbours.end(), gained.begin(), gained.end(), std::back_inserter(merged));
  A.neighbours = std::move(merged);
  const std::vector<std::uint32_t>& offers = offer_new_only ? offered : A.neighbours;
  prefetch_offers(offers);
  for (const std::uint32_t nb : offers) offer_merge(a, nb);
}

void queue_run::prefetch_offers(const std::vector<std::uint32_t>& slots) {
  for (const std::uint32_t s : slots) __builtin_prefetch(&m_classes[s]);
  m_prefetch.clear();
  for (const std::uint32_t s : slots) m_prefetch.push_back(m_classes[s].rep);
  for (const std::uint32_t r : m_prefetch) {
    __builtin_prefetch(&m_all[r]);
    __builtin_prefetch(&m_measured[r]);
  }
  for (const std::uint32_t r : m_prefetch) {
    const similarity::prepared& p = m_all[r];
    __builtin_prefetch(p.sig);
    __builtin_prefetch(m_measured[r].data());
    // The first lines of the spectrum; the hardware prefetcher follows the rest.
    const char* m = reinterpret_cast<const char*>(p.parcel_spectrum.data());
    for (std::size_t line = 0; line < 4; ++line) __builtin_prefetch(m + 64 * line);
  }
}

void queue_run::execute_join(discovery& out, std::uint32_t a, std::uint32_t b, double key) {
  cluster& A = m_clusters[a];
  cluster& B = m_clusters[b];
  const double radius = union_radius(A, B);
  const std::int64_t words = A.words + B.words;
  site_words_change(a, -A.words);
  site_words_change(b, -B.words);
  for (const std::uint32_t m : B.members) m_cluster_of[m] = a;
  A.members.insert(A.members.end(), B.members.begin(), B.members.end());
  std::sort(A.members.begin(), A.members.end());
  A.sx += B.sx;
  A.sy += B.sy;
  A.radius = radius;
  site_words_change(a, words);
  ++m_cluster_stamp[a];
  A.neighbours.insert(A.neighbours.end(), B.neighbours.begin(), B.neighbours.end());
  m_cluster_stamp[b] = dead;
  B.members.clear();
  B.members.shrink_to_fit();
  B.neighbours.clear();
  B.neighbours.shrink_to_fit();
  B.words = 0;
  m_cluster_parent[b] = a;
  --m_live_clusters;
  ++out.stats.joins;
  record(out, step_kind::join, radius, key);
  resolve_neighbours(A.neighbours, a, [this](std::uint32_t s) { return find_cluster(s); });
  for (const std::uint32_t nb : A.neighbours) offer_join(a, nb);
}

void queue_run::drain(discovery& out) {
  m_queue.push_all(m_initial);
  m_initial.clear();
  m_initial.shrink_to_fit();
  const double start = static_cast<double>(m_live_classes);
  std::size_t popped = 0;
  // Each merge or join leaves the entries of its two old slots in the queue, to be skipped
  // when they come up; at city scale they are most of it. When the queue has doubled since
  // it was last cleared, they go at once (linear in its size, so no more than a constant per
  // push overall), which keeps it small enough for its top levels to stay in the cache.
  std::size_t clear_at = std::max<std::size_t>(2 * m_queue.size(), std::size_t{1} << 20);
  while (!m_queue.empty()) {
    if (m_queue.size() > clear_at) {
      m_queue.remove_if([&](const operation& x) { return stale(x); });
      clear_at = std::max<std::size_t>(2 * m_queue.size(), std::size_t{1} << 20);
    }
    operation op = m_queue.top();
    m_queue.pop();
    if (++popped % check_every == 0) {
      m_p.check();
      m_p.report(searched_neighbours + (queue_drained - searched_neighbours) * (1.0 - static_cast<double>(m_live_classes) / start), "queue");
    }
    if (stale(op)) continue;
    if (op.join) {
      execute_join(out, op.a, op.b, op.key);
      continue;
    }
    // A large union's cost is at least its representatives' error one under the other: that
    // one comparison first, and the entry goes back if it no longer leads, before the
    // union's comparisons are made.
    if (!op.evaluated && m_classes[op.a].members.size() + m_classes[op.b].members.size() > static_cast<std::size_t>(std::max(m_o.medoid_limit, 2)) &&
        !still_leads(op))
      continue;
    auto c = evaluate_merge(op.a, op.b);
    if (!c) continue;
    // Measured when the classes were smaller (an entry outlives growth that keeps the
    // representatives): what it holds is no longer the merge's key, so it is looked at again.
    if (op.evaluated && c->key != op.key) op.evaluated = false;
    // Lazy: the entry held a lower bound; taken only if its true key still leads the queue.
    if (!op.evaluated && !m_queue.empty() && later()(operation{c->key, false, op.a, op.b, 0, 0, false}, m_queue.top())) {
      op.key = c->key;
      op.evaluated = true;
      m_queue.push(op);
      continue;
    }
    execute_merge(out, op.a, op.b, std::move(*c), c->key);
  }
}

bool queue_run::still_leads(operation& op) {
  const klass& A = m_classes[op.a];
  const klass& B = m_classes[op.b];
  // The union's representative is one of the two: its cost is at least the other
  // representative's error under it. The one evaluate_merge() tries first (the larger
  // class's) is measured first, and the other only if the first's bound does not lead.
  const bool a_first = A.members.size() >= B.members.size();
  const std::uint32_t first = a_first ? A.rep : B.rep, second = a_first ? B.rep : A.rep;
  const auto leads = [&](double bound) {
    return !(bound > op.key && !m_queue.empty() && later()(operation{bound, false, op.a, op.b, 0, 0, false}, m_queue.top()));
  };
  const measured one = pair(first, second);
  // With a single structure on the smaller side, the first candidate is legal exactly
  // when that structure is within eps of it, and the union's cost is then known.
  const bool smaller_single = std::min(A.members.size(), B.members.size()) == 1;
  const double larger_max = a_first ? A.max_error : B.max_error;
  double bound = (1 - m_o.lambda) * (one.within ? (smaller_single ? std::max(larger_max, one.error) : one.error) : m_o.eps) / m_o.eps;
  bool within = one.within;
  if (!within || (!smaller_single && !leads(bound))) {
    const measured other = pair(second, first);
    if (other.within) bound = std::min(bound, (1 - m_o.lambda) * other.error / m_o.eps);
    within = within || other.within;
  }
  if (!within) return false;
  if (!leads(bound)) {
    op.key = bound;
    m_queue.push(op);
    return false;
  }
  return true;
}

}  // namespace urbandict::dictionary::detail
