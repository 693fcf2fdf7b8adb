// AVX2 instance of local mode's full-frame passes; this file alone is compiled with -mavx2
// and is only called after a run-time CPU check.
#if defined(__x86_64__)
#include <immintrin.h>

#include "pipeline/prefilter_kernel.hpp"

namespace uvdar::pipeline {
namespace {
struct Avx2Ops {
  using V = __m256i;
  using Acc = __m256i;
  static constexpr int kLanes = 32;
  static V load(const std::uint8_t* p) { return _mm256_loadu_si256(reinterpret_cast<const V*>(p)); }
  static V splat(std::uint8_t v) { return _mm256_set1_epi8(static_cast<char>(v)); }
  static V avg_u8(V a, V b) { return _mm256_avg_epu8(a, b); }
  static V subs_u8(V a, V b) { return _mm256_subs_epu8(a, b); }
  static V adds_u8(V a, V b) { return _mm256_adds_epu8(a, b); }
  static V min_u8(V a, V b) { return _mm256_min_epu8(a, b); }
  static V or_(V a, V b) { return _mm256_or_si256(a, b); }
  static bool any_nonzero(V a) { return !_mm256_testz_si256(a, a); }
  static std::uint32_t movemask_nonzero(V a) {
    return ~std::uint32_t(_mm256_movemask_epi8(_mm256_cmpeq_epi8(a, _mm256_setzero_si256())));
  }
  static Acc acc_zero() { return _mm256_setzero_si256(); }
  static Acc sad_sum(Acc acc, V a) { return _mm256_add_epi64(acc, _mm256_sad_epu8(a, _mm256_setzero_si256())); }
  static std::uint64_t sad_total(Acc a) {
    const __m128i s = _mm_add_epi64(_mm256_castsi256_si128(a), _mm256_extracti128_si256(a, 1));
    return std::uint64_t(_mm_cvtsi128_si64(s)) + std::uint64_t(_mm_cvtsi128_si64(_mm_unpackhi_epi64(s, s)));
  }
};
}  // namespace

void tile_sums_avx2(const FrameView& f, const TileClip* clip, int tiles_x, TileSums* sums) {
  tile_sums<Avx2Ops>(f, clip, tiles_x, sums);
}
void prefilter_avx2(const FrameView& f, const PrefilterTile* tiles, int tiles_x, CandidateList& out) {
  prefilter<Avx2Ops>(f, tiles, tiles_x, out);
}
}  // namespace uvdar::pipeline
#endif
