#pragma once
// What one thread needs to work on geometries beside others: a GEOS and a PROJ context of its
// own (neither library lets threads share one) and the run's metric frame cloned into the
// latter. parallel_for_with makes one per thread from a thread_contexts pool.
#include <memory>
#include <mutex>
#include <vector>

#include "geom/geos.hpp"
#include "geom/metric_frame.hpp"

namespace urbandict::geom {

struct thread_context {
  geos_context geos;
  proj_context proj;
  metric_frame frame;
  explicit thread_context(const metric_frame& same) : frame(proj, same) {}
};

// The contexts of one parallel stage. They outlive it, so geometries made on its threads can
// still be destroyed through their GEOS contexts, or handed over with adopt().
class thread_contexts {
public:
  explicit thread_contexts(const metric_frame& frame) : m_frame(frame) {}
  thread_context* make() {
    std::lock_guard<std::mutex> lock(m_guard);
    m_all.push_back(std::make_unique<thread_context>(m_frame));
    return m_all.back().get();
  }

private:
  const metric_frame& m_frame;
  std::mutex m_guard;
  std::vector<std::unique_ptr<thread_context>> m_all;
};

// A geometry made on another context, from now on destroyed through `geos` (a GEOS geometry
// belongs to no context: only its deleter names one).
inline geometry_ptr adopt(const geos_context& geos, geometry_ptr g) { return own(geos, g.release()); }

}  // namespace urbandict::geom
