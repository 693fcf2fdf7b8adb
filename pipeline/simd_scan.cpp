// Run-time choice of the vectorised scan: AVX2 where the CPU has it, else SSE2, else the
// scalar reference (non-x86 builds). Chosen once; the answer is cached.
#include "pipeline/static_detector.hpp"

namespace uvdar::pipeline {

#if defined(__x86_64__)

namespace {
enum class Level { kScalar, kSse2, kAvx2 };
Level detect_level() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2")) return Level::kAvx2;
  return Level::kSse2;
}
Level level() {
  static const Level l = detect_level();
  return l;
}
}  // namespace

void scan_simd(const FrameView& f, const std::uint8_t* mask, ScanThresholds th, HitList& markers,
               HitList& sun) {
  if (level() == Level::kAvx2) scan_avx2(f, mask, th, markers, sun);
  else scan_sse2(f, mask, th, markers, sun);
}
const char* simd_level() { return level() == Level::kAvx2 ? "avx2" : "sse2"; }
#else
void scan_simd(const FrameView& f, const std::uint8_t* mask, ScanThresholds th, HitList& markers,
               HitList& sun) {
  scan_reference(f, mask, th, markers, sun);
}
const char* simd_level() { return "scalar"; }
#endif

}  // namespace uvdar::pipeline
