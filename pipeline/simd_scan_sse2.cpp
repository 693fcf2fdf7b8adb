// SSE2 instance of the vectorised scan (baseline of every x86-64 CPU).
#if defined(__x86_64__)
#include <emmintrin.h>

#include "pipeline/scan_kernel.hpp"

namespace uvdar::pipeline {
namespace {
struct Sse2Ops {
  using V = __m128i;
  static constexpr int kLanes = 16;
  static V load(const std::uint8_t* p) { return _mm_loadu_si128(reinterpret_cast<const V*>(p)); }
  static V splat(std::uint8_t v) { return _mm_set1_epi8(static_cast<char>(v)); }
  static V max_u8(V a, V b) { return _mm_max_epu8(a, b); }
  static V subs_u8(V a, V b) { return _mm_subs_epu8(a, b); }
  static V eq(V a, V b) { return _mm_cmpeq_epi8(a, b); }
  static V band(V a, V b) { return _mm_and_si128(a, b); }
  static V bor(V a, V b) { return _mm_or_si128(a, b); }
  static V andnot(V a, V b) { return _mm_andnot_si128(a, b); }  // ~a & b
  static bool any_nonzero(V a) { return _mm_movemask_epi8(_mm_cmpeq_epi8(a, _mm_setzero_si128())) != 0xffff; }
  static std::uint32_t movemask(V a) { return std::uint32_t(_mm_movemask_epi8(a)); }
};
}  // namespace

void scan_sse2(const FrameView& f, const std::uint8_t* mask, ScanThresholds th, HitList& markers,
               HitList& sun) {
  const HitSink sink{markers.hits.data(), markers.hits.size(), &markers.count, &markers.overflow,
                     sun.hits.data(), sun.hits.size(), &sun.count, &sun.overflow};
  scan_vectorised<Sse2Ops>(f, mask, th, sink);
}
}  // namespace uvdar::pipeline
#endif
