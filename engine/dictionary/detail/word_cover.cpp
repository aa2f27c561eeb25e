#include "dictionary/detail/word_cover.hpp"

namespace urbandict::dictionary::detail {

// The stages in their order; each lap of the clock is one of the search's timings.
void word_cover::run() {
  gather_queue_words();
  choose_candidates();
  scan();
  m_out.stats.scan_s = m_clock.lap();
  m_p.report(candidates_scanned, "covering");
  keep_queue_answers();
  choose_cover();
  m_out.stats.cover_s = m_clock.lap();
  mend();
  m_out.stats.mend_s = m_clock.lap();
  retire_words();
  assign();
  number_sites();
}

}  // namespace urbandict::dictionary::detail
