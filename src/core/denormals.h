// Flush-to-zero and denormals-are-zero for the render loop. Denormal floats take a slow
// microcode path on x86 (tens to hundreds of cycles per operation); Embree asks for both
// modes in every thread that traces rays ("severe performance impact" otherwise). Path
// throughput and GGX terms can reach the denormal range (below 1.2e-38) at grazing angles
// and deep bounces, where their contribution is far below any pixel's noise. Every render
// thread sets the same modes, so images stay bit-identical for any thread count.
#pragma once

#if defined(__SSE__) || defined(_M_X64)
#include <pmmintrin.h>
#include <xmmintrin.h>
#endif

namespace lr {

// Sets FTZ and DAZ for the current thread and restores the previous modes on scope exit
// (TBB worker threads run other work too, e.g. exit-pupil tables, which keep IEEE modes).
class FlushDenormalsScope {
 public:
  // flush = false: IEEE denormals in the scope (for code that must see both modes).
  explicit FlushDenormalsScope(bool flush = true) {
#if defined(__SSE__) || defined(_M_X64)
    m_saved = _mm_getcsr();
    const unsigned modes = _MM_FLUSH_ZERO_ON | _MM_DENORMALS_ZERO_ON;
    _mm_setcsr(flush ? m_saved | modes : m_saved & ~modes);
#else
    (void)flush;
#endif
  }
  ~FlushDenormalsScope() {
#if defined(__SSE__) || defined(_M_X64)
    _mm_setcsr(m_saved);
#endif
  }
  FlushDenormalsScope(const FlushDenormalsScope&) = delete;
  FlushDenormalsScope& operator=(const FlushDenormalsScope&) = delete;

 private:
  [[maybe_unused]] unsigned m_saved = 0;
};

}  // namespace lr
