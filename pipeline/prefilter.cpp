// Run-time choice of local mode's full-frame passes: the same level as the static scan
// (simd_scan.cpp), AVX2 where the CPU has it, else SSE2; a portable instance elsewhere.
#include <cstring>

#include "pipeline/prefilter.hpp"
#include "pipeline/static_detector.hpp"

#if !defined(__x86_64__)
#include <array>

#include "pipeline/prefilter_kernel.hpp"
#endif

namespace uvdar::pipeline {

#if defined(__x86_64__)
namespace {
bool avx2() {
  static const bool yes = std::strcmp(simd_level(), "avx2") == 0;
  return yes;
}
}  // namespace
void tile_sums_simd(const FrameView& f, const TileClip* clip, int tiles_x, TileSums* sums) {
  if (avx2()) tile_sums_avx2(f, clip, tiles_x, sums);
  else tile_sums_sse2(f, clip, tiles_x, sums);
}
void prefilter_simd(const FrameView& f, const PrefilterTile* tiles, int tiles_x, CandidateList& out) {
  if (avx2()) prefilter_avx2(f, tiles, tiles_x, out);
  else prefilter_sse2(f, tiles, tiles_x, out);
}
#else
namespace {
// The kernel's vector operations on 16 bytes, one at a time (non-x86 builds).
struct PortableOps {
  using V = std::array<std::uint8_t, 16>;
  using Acc = std::uint64_t;
  static constexpr int kLanes = 16;
  template <typename F>
  static V map(V a, V b, F f) {
    V r;
    for (int i = 0; i < kLanes; ++i) r[i] = std::uint8_t(f(int(a[i]), int(b[i])));
    return r;
  }
  static V load(const std::uint8_t* p) {
    V v;
    std::memcpy(v.data(), p, kLanes);
    return v;
  }
  static V splat(std::uint8_t v) {
    V r;
    r.fill(v);
    return r;
  }
  static V avg_u8(V a, V b) { return map(a, b, [](int x, int y) { return (x + y + 1) >> 1; }); }
  static V subs_u8(V a, V b) { return map(a, b, [](int x, int y) { return x > y ? x - y : 0; }); }
  static V adds_u8(V a, V b) { return map(a, b, [](int x, int y) { return x + y > 255 ? 255 : x + y; }); }
  static V min_u8(V a, V b) { return map(a, b, [](int x, int y) { return x < y ? x : y; }); }
  static V or_(V a, V b) { return map(a, b, [](int x, int y) { return x | y; }); }
  static bool any_nonzero(V a) { return movemask_nonzero(a) != 0; }
  static std::uint32_t movemask_nonzero(V a) {
    std::uint32_t m = 0;
    for (int i = 0; i < kLanes; ++i) m |= std::uint32_t(a[i] != 0) << i;
    return m;
  }
  static Acc acc_zero() { return 0; }
  static Acc sad_sum(Acc acc, V a) {
    for (auto v : a) acc += v;
    return acc;
  }
  static std::uint64_t sad_total(Acc a) { return a; }
};
}  // namespace
void tile_sums_simd(const FrameView& f, const TileClip* clip, int tiles_x, TileSums* sums) {
  tile_sums<PortableOps>(f, clip, tiles_x, sums);
}
void prefilter_simd(const FrameView& f, const PrefilterTile* tiles, int tiles_x, CandidateList& out) {
  prefilter<PortableOps>(f, tiles, tiles_x, out);
}
#endif

}  // namespace uvdar::pipeline
