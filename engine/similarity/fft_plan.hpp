#pragma once
// KISS FFT real-transform plans, one per size and direction and per thread: kiss_fftr and
// kiss_fftri keep their scratch buffers inside the plan, so a plan shared by two threads would
// let two transforms overwrite each other's work. Made on first use, kept for the thread's life.
#include <kissfft/kiss_fftr.h>

namespace urbandict::similarity {

// Throws std::invalid_argument when KISS FFT cannot transform n points (n odd).
kiss_fftr_cfg fft_plan(int n, bool inverse);

}  // namespace urbandict::similarity
