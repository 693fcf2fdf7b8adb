// AVX2 instance of the vectorised scan; this file alone is compiled with -mavx2 and is only
// called after a run-time CPU check.
#if defined(__x86_64__)
#include <immintrin.h>

#include "pipeline/scan_kernel.hpp"

namespace uvdar::pipeline {
namespace {
struct Avx2Ops {
  using V = __m256i;
  static constexpr int kLanes = 32;
  static V load(const std::uint8_t* p) { return _mm256_loadu_si256(reinterpret_cast<const V*>(p)); }
  static V splat(std::uint8_t v) { return _mm256_set1_epi8(static_cast<char>(v)); }
  static V max_u8(V a, V b) { return _mm256_max_epu8(a, b); }
  static V subs_u8(V a, V b) { return _mm256_subs_epu8(a, b); }
  static V eq(V a, V b) { return _mm256_cmpeq_epi8(a, b); }
  static V band(V a, V b) { return _mm256_and_si256(a, b); }
  static V bor(V a, V b) { return _mm256_or_si256(a, b); }
  static V andnot(V a, V b) { return _mm256_andnot_si256(a, b); }  // ~a & b
  static bool any_nonzero(V a) { return !_mm256_testz_si256(a, a); }
  static std::uint32_t movemask(V a) { return std::uint32_t(_mm256_movemask_epi8(a)); }
};
}  // namespace

void scan_avx2(const FrameView& f, const std::uint8_t* mask, ScanThresholds th, HitList& markers,
               HitList& sun) {
  const HitSink sink{markers.hits.data(), markers.hits.size(), &markers.count, &markers.overflow,
                     sun.hits.data(), sun.hits.size(), &sun.count, &sun.overflow};
  scan_vectorised<Avx2Ops>(f, mask, th, sink);
}
}  // namespace uvdar::pipeline
#endif
