// SSE2 instance of local mode's full-frame passes (baseline of every x86-64 CPU).
#if defined(__x86_64__)
#include <emmintrin.h>

#include "pipeline/prefilter_kernel.hpp"

namespace uvdar::pipeline {
namespace {
struct Sse2Ops {
  using V = __m128i;
  using Acc = __m128i;
  static constexpr int kLanes = 16;
  static V load(const std::uint8_t* p) { return _mm_loadu_si128(reinterpret_cast<const V*>(p)); }
  static V splat(std::uint8_t v) { return _mm_set1_epi8(static_cast<char>(v)); }
  static V avg_u8(V a, V b) { return _mm_avg_epu8(a, b); }
  static V subs_u8(V a, V b) { return _mm_subs_epu8(a, b); }
  static V adds_u8(V a, V b) { return _mm_adds_epu8(a, b); }
  static V min_u8(V a, V b) { return _mm_min_epu8(a, b); }
  static V or_(V a, V b) { return _mm_or_si128(a, b); }
  static bool any_nonzero(V a) { return _mm_movemask_epi8(_mm_cmpeq_epi8(a, _mm_setzero_si128())) != 0xffff; }
  static std::uint32_t movemask_nonzero(V a) {
    return ~std::uint32_t(_mm_movemask_epi8(_mm_cmpeq_epi8(a, _mm_setzero_si128()))) & 0xffffu;
  }
  static Acc acc_zero() { return _mm_setzero_si128(); }
  static Acc sad_sum(Acc acc, V a) { return _mm_add_epi64(acc, _mm_sad_epu8(a, _mm_setzero_si128())); }
  static std::uint64_t sad_total(Acc a) {
    return std::uint64_t(_mm_cvtsi128_si64(a)) + std::uint64_t(_mm_cvtsi128_si64(_mm_unpackhi_epi64(a, a)));
  }
};
}  // namespace

void tile_sums_sse2(const FrameView& f, const TileClip* clip, int tiles_x, TileSums* sums) {
  tile_sums<Sse2Ops>(f, clip, tiles_x, sums);
}
void prefilter_sse2(const FrameView& f, const PrefilterTile* tiles, int tiles_x, CandidateList& out) {
  prefilter<Sse2Ops>(f, tiles, tiles_x, out);
}
}  // namespace uvdar::pipeline
#endif
