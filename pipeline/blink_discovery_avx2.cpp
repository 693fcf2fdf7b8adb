// AVX2 kernels of the blink discovery (see blink_discovery_simd.hpp): this file alone is
// compiled with -mavx2 and is only called after a run-time CPU check.
#include "pipeline/blink_discovery_simd.hpp"

#include <algorithm>
#include <atomic>

namespace uvdar::pipeline::blink_simd {
namespace {
std::atomic<bool> avx2_allowed{true};
}
void allow_avx2(bool allowed) { avx2_allowed.store(allowed, std::memory_order_relaxed); }
}  // namespace uvdar::pipeline::blink_simd

#if defined(__x86_64__)
#include <immintrin.h>

namespace uvdar::pipeline::blink_simd {

bool use_avx2() {
  static const bool cpu = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
  }();
  return cpu && avx2_allowed.load(std::memory_order_relaxed);
}

namespace {
int hmax_epi16(__m256i m) {
  __m128i x = _mm_max_epi16(_mm256_castsi256_si128(m), _mm256_extracti128_si256(m, 1));
  x = _mm_max_epi16(x, _mm_shuffle_epi32(x, _MM_SHUFFLE(1, 0, 3, 2)));
  x = _mm_max_epi16(x, _mm_shuffle_epi32(x, _MM_SHUFFLE(2, 3, 0, 1)));
  x = _mm_max_epi16(x, _mm_shufflelo_epi16(x, _MM_SHUFFLE(2, 3, 0, 1)));
  return std::int16_t(_mm_extract_epi16(x, 0));
}
}  // namespace

int bin_row_avx2(const std::uint8_t* p0, const std::uint8_t* p1, std::uint16_t* prev, std::int16_t* rise,
                 int* pair_max, int bins, int& done) {
  // Thirty-two pixels of each row make sixteen bins: maddubs adds each pixel pair.
  const __m256i ones8 = _mm256_set1_epi8(1), ones16 = _mm256_set1_epi16(1);
  const __m256i hi = _mm256_set1_epi16(kRowClamp), lo = _mm256_set1_epi16(-kRowClamp);
  const __m256i none = _mm256_set1_epi16(-32768);
  __m256i acc32 = _mm256_setzero_si256(), acc16 = _mm256_setzero_si256(), pairs = none, last = none;
  int c = 0, in_acc16 = 0;
  // Each bin's pair with its right neighbour, the lanes of `last` shifted by one (the next
  // group's first entering at the top); adds saturate, so the sentinel stays the lowest.
  auto add_pairs = [&](__m256i next) {
    const __m256i shifted = _mm256_alignr_epi8(_mm256_permute2x128_si256(last, next, 0x21), last, 2);
    pairs = _mm256_max_epi16(pairs, _mm256_adds_epi16(last, shifted));
  };
  for (; c + 16 <= bins; c += 16) {
    const __m256i a = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p0 + 2 * c));
    const __m256i b = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p1 + 2 * c));
    const __m256i s = _mm256_add_epi16(_mm256_maddubs_epi16(a, ones8), _mm256_maddubs_epi16(b, ones8));
    const __m256i d = _mm256_sub_epi16(s, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(prev + c)));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(prev + c), s);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(rise + c), d);
    // Clamped rises add up in 16-bit lanes: 512 groups of at most 48 stay under 32767.
    acc16 = _mm256_add_epi16(acc16, _mm256_min_epi16(_mm256_max_epi16(d, lo), hi));
    if (++in_acc16 == 512) {
      acc32 = _mm256_add_epi32(acc32, _mm256_madd_epi16(acc16, ones16));
      acc16 = _mm256_setzero_si256();
      in_acc16 = 0;
    }
    if (c > 0) {  // the last group's pairs are complete: bins [c - 16, c)
      add_pairs(d);
      if (c % kBoundBlock == 0) {
        pair_max[(c - 16) / kBoundBlock] = std::max(pair_max[(c - 16) / kBoundBlock], hmax_epi16(pairs));
        pairs = none;
      }
    }
    last = d;
  }
  if (c > 0) {  // the last group's pairs but its top one (its neighbour is not binned here)
    add_pairs(none);
    pair_max[(c - 16) / kBoundBlock] = std::max(pair_max[(c - 16) / kBoundBlock], hmax_epi16(pairs));
  }
  acc32 = _mm256_add_epi32(acc32, _mm256_madd_epi16(acc16, ones16));
  __m128i s4 = _mm_add_epi32(_mm256_castsi256_si128(acc32), _mm256_extracti128_si256(acc32, 1));
  s4 = _mm_add_epi32(s4, _mm_shuffle_epi32(s4, _MM_SHUFFLE(1, 0, 3, 2)));
  s4 = _mm_add_epi32(s4, _mm_shuffle_epi32(s4, _MM_SHUFFLE(2, 3, 0, 1)));
  done = c;
  return _mm_cvtsi128_si32(s4);
}

int scan_row_avx2(const std::int16_t* a, const std::int16_t* b, int c, int last, std::int16_t threshold, int* hits,
                  int& done) {
  const __m256i thr = _mm256_set1_epi16(threshold);
  int n = 0;
  for (; c + 16 <= last; c += 16) {
    const __m256i w = _mm256_add_epi16(
        _mm256_add_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(a + c)),
                         _mm256_loadu_si256(reinterpret_cast<const __m256i*>(a + c + 1))),
        _mm256_add_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(b + c)),
                         _mm256_loadu_si256(reinterpret_cast<const __m256i*>(b + c + 1))));
    // Two mask bits a window; nearly every group ends here.
    auto m = std::uint32_t(_mm256_movemask_epi8(_mm256_cmpgt_epi16(w, thr))) & 0x55555555u;
    for (; m != 0; m &= m - 1) hits[n++] = c + __builtin_ctz(m) / 2;
  }
  done = c;
  return n;
}

}  // namespace uvdar::pipeline::blink_simd

#else

namespace uvdar::pipeline::blink_simd {
bool use_avx2() { return false; }
int bin_row_avx2(const std::uint8_t*, const std::uint8_t*, std::uint16_t*, std::int16_t*, int*, int, int& done) {
  done = 0;
  return 0;
}
int scan_row_avx2(const std::int16_t*, const std::int16_t*, int c, int, std::int16_t, int*, int& done) {
  done = c;
  return 0;
}
}  // namespace uvdar::pipeline::blink_simd

#endif
