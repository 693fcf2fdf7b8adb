#include "pipeline/blink_discovery.hpp"

#include "pipeline/blink_discovery_simd.hpp"

#include <algorithm>
#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace uvdar::pipeline {
namespace {

constexpr int kMarginBins = 2;   // windows this close to the border are not tested
constexpr int kLocalHalf = 6;    // the neighbourhood of a window: +-6 bins (+-12 px)
constexpr float kMinSigma = 0.5f;
constexpr int kNoPair = -(1 << 20);  // a block's pair maximum before any pair: sums stay in range
using blink_simd::kRowClamp;

#if defined(__SSE2__)
int hmax_epi16(__m128i x) {
  x = _mm_max_epi16(x, _mm_shuffle_epi32(x, _MM_SHUFFLE(1, 0, 3, 2)));
  x = _mm_max_epi16(x, _mm_shuffle_epi32(x, _MM_SHUFFLE(2, 3, 0, 1)));
  x = _mm_max_epi16(x, _mm_shufflelo_epi16(x, _MM_SHUFFLE(2, 3, 0, 1)));
  return std::int16_t(_mm_extract_epi16(x, 0));
}
#endif

// The 2x2 bins [c, bins) of one pair of rows: stores them in `prev` and their rise since the
// values there in `rise`, and into pair_max[i / kBoundBlock] (max with what is there) the
// largest rise[i] + rise[i + 1] of the pairs from i = c - 1 on (bin c - 1 was done before).
// Returns the sum of those rises, each clamped to +-kRowClamp.
int bin_row(const std::uint8_t* p0, const std::uint8_t* p1, std::uint16_t* prev, std::int16_t* rise, int* pair_max,
            int c, int bins) {
  using blink_simd::kBoundBlock;
  const int start = c;
  int sum = 0;
#if defined(__SSE2__)
  // Sixteen pixels of each row make eight bins: a pixel pair read as one 16-bit lane holds
  // the left pixel in its low byte and the right one in its high byte.
  const __m128i low = _mm_set1_epi16(0x00ff), hi = _mm_set1_epi16(kRowClamp), lo = _mm_set1_epi16(-kRowClamp),
                ones = _mm_set1_epi16(1), none = _mm_set1_epi16(-32768);
  __m128i acc = _mm_setzero_si128(), pairs = none, last = none;
  // Each bin's pair with its right neighbour (see bin_row_avx2).
  auto add_pairs = [&](__m128i next) {
    const __m128i shifted = _mm_or_si128(_mm_srli_si128(last, 2), _mm_slli_si128(next, 14));
    pairs = _mm_max_epi16(pairs, _mm_adds_epi16(last, shifted));
  };
  for (; c + 8 <= bins; c += 8) {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p0 + 2 * c));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p1 + 2 * c));
    const __m128i s = _mm_add_epi16(_mm_add_epi16(_mm_and_si128(a, low), _mm_srli_epi16(a, 8)),
                                    _mm_add_epi16(_mm_and_si128(b, low), _mm_srli_epi16(b, 8)));
    const __m128i d = _mm_sub_epi16(s, _mm_loadu_si128(reinterpret_cast<const __m128i*>(prev + c)));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(prev + c), s);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(rise + c), d);
    acc = _mm_add_epi32(acc, _mm_madd_epi16(_mm_min_epi16(_mm_max_epi16(d, lo), hi), ones));
    if (c > start) {
      add_pairs(d);
      if (c % kBoundBlock == 0) {
        pair_max[(c - 8) / kBoundBlock] = std::max(pair_max[(c - 8) / kBoundBlock], hmax_epi16(pairs));
        pairs = none;
      }
    }
    last = d;
  }
  if (c > start) {
    add_pairs(none);
    pair_max[(c - 8) / kBoundBlock] = std::max(pair_max[(c - 8) / kBoundBlock], hmax_epi16(pairs));
  }
  alignas(16) std::int32_t lanes[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(lanes), acc);
  sum = lanes[0] + lanes[1] + lanes[2] + lanes[3];
  // The pair across the vector stages' boundary and the scalar loop's pairs, below.
  const int vector_end = c;
  if (start > 0 && vector_end > start)
    pair_max[(start - 1) / kBoundBlock] = std::max(pair_max[(start - 1) / kBoundBlock], rise[start - 1] + rise[start]);
#else
  const int vector_end = start;
#endif
  for (; c < bins; ++c) {
    const auto s = std::uint16_t(p0[2 * c] + p0[2 * c + 1] + p1[2 * c] + p1[2 * c + 1]);
    rise[c] = std::int16_t(int(s) - int(prev[c]));
    sum += std::clamp(int(rise[c]), -kRowClamp, kRowClamp);
    prev[c] = s;
  }
  for (int i = std::max(vector_end - 1, 0); i + 1 < bins; ++i)
    pair_max[i / kBoundBlock] = std::max(pair_max[i / kBoundBlock], rise[i] + rise[i + 1]);
  return sum;
}

}  // namespace

BlinkDiscovery::BlinkDiscovery(double snr, int width, int height, const std::vector<std::uint8_t>& mask)
    : snr_(snr), width_(width), height_(height), bw_(width / 2), bh_(height / 2) {
  if (!enabled()) return;
  hits_.assign(std::size_t(std::max(bw_, 1)), 0);
  bound_blocks_ = (bw_ + blink_simd::kBoundBlock - 1) / blink_simd::kBoundBlock;
  row_offset_.assign(std::size_t(bh_), 0);
  pair_max_.assign(std::size_t(bh_) * std::size_t(bound_blocks_), 0);
  previous_.assign(std::size_t(bw_) * std::size_t(bh_), 0);
  rise_.assign(previous_.size(), 0);
  bin_masked_.assign(previous_.size(), 0);
  if (mask.size() == std::size_t(width) * std::size_t(height))
    for (int y = 0; y < 2 * bh_; ++y)
      for (int x = 0; x < 2 * bw_; ++x)
        if (mask[std::size_t(y) * std::size_t(width) + std::size_t(x)] == 0)
          bin_masked_[std::size_t(y / 2) * std::size_t(bw_) + std::size_t(x / 2)] = 1;
}

void BlinkDiscovery::process(const FrameView& f, const Predictions* predictions, DetectedFrame& out) {
  // A frame under 2 pixels wide has no bin (and a row's mean rise would divide by zero).
  if (!enabled() || f.width != width_ || f.height != height_ || bw_ == 0) return;
  const bool avx2 = blink_simd::use_avx2();
  // The rise of every bin since the last frame.
  for (int r = 0; r < bh_; ++r) {
    std::int16_t* rise = rise_.data() + std::size_t(r) * std::size_t(bw_);
    std::uint16_t* prev = previous_.data() + std::size_t(r) * std::size_t(bw_);
    const std::uint8_t *p0 = f.row(2 * r), *p1 = f.row(2 * r + 1);
    int* pair_max = pair_max_.data() + std::size_t(r) * std::size_t(bound_blocks_);
    std::fill(pair_max, pair_max + bound_blocks_, kNoPair);
    int c = 0, row_sum = 0;
    if (avx2) row_sum = blink_simd::bin_row_avx2(p0, p1, prev, rise, pair_max, bw_, c);
    row_sum += bin_row(p0, p1, prev, rise, pair_max, c, bw_);
    // A sensor's row banding changes every frame: a whole row rises or falls. That offset is
    // the row's mean rise, each bin's clamped so that an LED switching (+-1000) moves it by
    // a fraction of a grey level; it is taken out (not from rise_, which keeps the rise
    // before it: from what is read of it, below and in locally_significant()).
    row_offset_[std::size_t(r)] = std::int16_t(row_sum / bw_);
  }
  if (!have_previous_) {
    have_previous_ = true;
    return;
  }
  // The frame's noise: median and interquartile range of the rises over a sample of bins (a
  // histogram: no sort). The stride is odd so that the sample covers every column.
  constexpr int kOffset = 1024;
  constexpr std::size_t kStride = 61;  // ~3,000 samples at 752x480: quartiles to a few percent
  histogram_.fill(0);
  std::uint32_t samples = 0;
  int lowest = int(histogram_.size());
  std::size_t row = 0, column = 0;  // of sample i (no division a sample)
  for (std::size_t i = 0; i < rise_.size(); i += kStride, ++samples) {
    const int rise = int(rise_[i]) - int(row_offset_[row]);
    for (column += kStride; column >= std::size_t(bw_); column -= std::size_t(bw_)) ++row;
    const int v = std::clamp(rise + kOffset, 0, int(histogram_.size()) - 1);
    lowest = std::min(lowest, v);
    ++histogram_[std::size_t(v)];
  }
  if (samples == 0) return;
  // Quartiles interpolated inside a histogram bin (each integer standing for the unit
  // interval around it): a bin's rise is an integer, and a median absolute deviation of
  // 2 or 3 grey levels read off as an integer is off by up to a quarter. One walk from the
  // lowest sample finds all three (counts are integers: exact in a double as well).
  const double targets[3] = {0.25 * double(samples), 0.5 * double(samples), 0.75 * double(samples)};
  double quartiles[3] = {double(histogram_.size()) - kOffset, double(histogram_.size()) - kOffset,
                         double(histogram_.size()) - kOffset};
  int found = 0;
  std::uint32_t below = 0;
  for (std::size_t v = std::size_t(lowest); v < histogram_.size() && found < 3; ++v) {
    const std::uint32_t n = histogram_[v];
    if (n == 0) continue;
    while (found < 3 && double(below) + double(n) >= targets[found]) {
      quartiles[found] = double(v) - 0.5 + (targets[found] - double(below)) / double(n) - kOffset;
      ++found;
    }
    below += n;
  }
  median_rise_ = int(std::lround(quartiles[1]));
  last_sigma_ = std::max(kMinSigma, float((quartiles[2] - quartiles[0]) / 1.349));
  // A window sums four bins: its noise is twice a bin's.
  const int threshold = 4 * median_rise_ + int(std::ceil(snr_ * 2.0 * double(last_sigma_)));

  // One candidate per spot: a window above the threshold whose rise is the largest of its
  // 8 neighbours' (ties go to the first in scan order, so a plateau gives one).
  auto window = [&](int r, int c) {
    const std::int16_t* a = rise_.data() + std::size_t(r) * std::size_t(bw_);
    return a[c] + a[c + 1] + a[c + bw_] + a[c + bw_ + 1] -
           2 * (int(row_offset_[std::size_t(r)]) + int(row_offset_[std::size_t(r) + 1]));
  };
  auto is_peak = [&](int r, int c, int v) {
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc) {
        if (dr == 0 && dc == 0) continue;
        const int n = window(r + dr, c + dc);
        if (n > v || (n == v && (dr < 0 || (dr == 0 && dc < 0)))) return false;
      }
    return true;
  };
  candidate_count_ = 0;
  auto consider = [&](int r, int c, int v) {
    if (v <= threshold || !is_peak(r, c, v)) return;
    const Candidate cand{r, c, v};
    if (candidate_count_ < candidates_.size()) {
      candidates_[candidate_count_++] = cand;
    } else {  // full (a flash, a moving scene): the weakest gives way
      auto weakest = std::min_element(candidates_.begin(), candidates_.end(),
                                      [](const Candidate& x, const Candidate& y) { return x.rise < y.rise; });
      if (weakest->rise < cand.rise) *weakest = cand;
    }
  };
  const int last = bw_ - kMarginBins - 1;  // windows start at columns [kMarginBins, last)
  // The windows [c, end) of row r, in column order, compared before their rows' offsets
  // (rise_ holds the rises before them) with the threshold plus those offsets.
  auto scan = [&](int r, int c, int end, int row_threshold) {
    const std::int16_t* a = rise_.data() + std::size_t(r) * std::size_t(bw_);
    const std::int16_t* b = a + bw_;
    if (avx2) {
      const int n = blink_simd::scan_row_avx2(a, b, c, end, std::int16_t(std::min(row_threshold, 32767)), hits_.data(), c);
      for (int i = 0; i < n; ++i) consider(r, hits_[std::size_t(i)], window(r, hits_[std::size_t(i)]));
    }
#if defined(__SSE2__)
    // Eight windows at a time; nearly every group ends at the compare.
    const __m128i thr = _mm_set1_epi16(std::int16_t(std::min(row_threshold, 32767)));
    for (; c + 8 <= end; c += 8) {
      const __m128i w = _mm_add_epi16(
          _mm_add_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(a + c)),
                        _mm_loadu_si128(reinterpret_cast<const __m128i*>(a + c + 1))),
          _mm_add_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(b + c)),
                        _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + c + 1))));
      const int hits = _mm_movemask_epi8(_mm_cmpgt_epi16(w, thr));
      if (hits == 0) continue;
      for (int j = 0; j < 8; ++j)
        if (hits & (1 << (2 * j))) consider(r, c + j, window(r, c + j));
    }
#endif
    for (; c < end; ++c)
      if (a[c] + a[c + 1] + b[c] + b[c + 1] > row_threshold) consider(r, c, window(r, c));
  };
  for (int r = kMarginBins; r + 1 < bh_ - kMarginBins; ++r) {
    // A window's rise is at most its two rows' largest pair rises, less their offsets: the
    // blocks where that does not pass the threshold have no candidate and are skipped (most
    // blocks of most rows: only where light came on do both rows have a large pair).
    const int* pa = pair_max_.data() + std::size_t(r) * std::size_t(bound_blocks_);
    const int* pb = pa + bound_blocks_;
    const int row_threshold = threshold + 2 * (int(row_offset_[std::size_t(r)]) + int(row_offset_[std::size_t(r) + 1]));
    auto may_pass = [&](int j) { return pa[j] + pb[j] > row_threshold; };
    using blink_simd::kBoundBlock;
    for (int c = kMarginBins; c < last;) {
      int j = c / kBoundBlock;
      if (!may_pass(j)) {
        c = (j + 1) * kBoundBlock;
        continue;
      }
      while ((j + 1) * kBoundBlock < last && may_pass(j + 1)) ++j;
      const int end = std::min(last, (j + 1) * kBoundBlock);
      scan(r, c, end, row_threshold);
      c = end;
    }
  }
  std::sort(candidates_.begin(), candidates_.begin() + long(candidate_count_),
            [](const Candidate& x, const Candidate& y) {
              return x.rise != y.rise ? x.rise > y.rise : (x.r != y.r ? x.r < y.r : x.c < y.c);
            });

  std::size_t added = 0;
  for (std::size_t i = 0; i < candidate_count_ && added < kMaxPerFrame && out.count < out.points.size(); ++i) {
    const Candidate& k = candidates_[i];
    const std::size_t b = std::size_t(k.r) * std::size_t(bw_) + std::size_t(k.c);
    if (bin_masked_[b] || bin_masked_[b + 1] || bin_masked_[b + std::size_t(bw_)] ||
        bin_masked_[b + std::size_t(bw_) + 1])
      continue;
    if (!locally_significant(k)) continue;
    DetectedPoint p;
    if (!to_point(f, k, p)) continue;
    auto near = [&](float x, float y) {
      const float dx = x - p.x, dy = y - p.y;
      return dx * dx + dy * dy < kClearPx * kClearPx;
    };
    bool clear = true;
    for (std::uint32_t j = 0; j < out.count && clear; ++j) clear = !near(out.points[j].x, out.points[j].y);
    if (predictions)
      for (std::uint32_t j = 0; j < predictions->count && clear; ++j)
        clear = !near(predictions->points[j].x, predictions->points[j].y);
    if (!clear) continue;
    out.points[out.count++] = p;
    ++added;
  }
}

// The rise must also stand out from its own neighbourhood's (the frame's sigma is an
// average: a bright sky or a moving texture rises and falls more than the dark ground).
bool BlinkDiscovery::locally_significant(const Candidate& k) const {
  // Mean and RMS of the neighbourhood's rises, each clipped at 4 of the frame's sigmas (so a
  // neighbouring LED's edge does not inflate them): a few hundred bins, no sort.
  const float clip = 4.0f * last_sigma_;
  float sum = 0, sum2 = 0;
  int n = 0;
  for (int r = std::max(0, k.r - kLocalHalf); r < std::min(bh_, k.r + kLocalHalf + 2); ++r) {
    const std::int16_t* row = rise_.data() + std::size_t(r) * std::size_t(bw_);
    const int offset = row_offset_[std::size_t(r)];
    const bool spot_row = r >= k.r - 1 && r <= k.r + 2;
    for (int c = std::max(0, k.c - kLocalHalf); c < std::min(bw_, k.c + kLocalHalf + 2); ++c) {
      if (spot_row && c >= k.c - 1 && c <= k.c + 2) continue;  // the spot
      const float d = std::clamp(float(row[c] - offset - median_rise_), -clip, clip);
      sum += d;
      sum2 += d * d;
      ++n;
    }
  }
  if (n < 16) return false;
  const float mean = sum / float(n);
  const float sigma = std::max(kMinSigma, std::sqrt(std::max(0.0f, sum2 / float(n) - mean * mean)));
  return float(k.rise) - 4.0f * (float(median_rise_) + mean) > float(snr_) * 2.0f * sigma;
}

// The point: the intensity centroid of the 3x3 around the window's brightest pixel in this
// frame, above the background of the 7x7 box's border; none if the window's light is
// mostly old.
bool BlinkDiscovery::to_point(const FrameView& f, const Candidate& k, DetectedPoint& p) const {
  int bx = 2 * k.c, by = 2 * k.r, peak = -1;
  for (int y = 2 * k.r; y < 2 * k.r + 4; ++y)
    for (int x = 2 * k.c; x < 2 * k.c + 4; ++x)
      if (f.row(y)[x] > peak) {
        peak = f.row(y)[x];
        bx = x;
        by = y;
      }
  if (bx < 3 || by < 3 || bx + 3 >= f.width || by + 3 >= f.height) return false;
  std::array<int, 24> ring{};
  std::size_t n = 0;
  for (int d = -3; d <= 3; ++d) {
    ring[n++] = f.row(by - 3)[bx + d];
    ring[n++] = f.row(by + 3)[bx + d];
  }
  for (int d = -2; d <= 2; ++d) {
    ring[n++] = f.row(by + d)[bx - 3];
    ring[n++] = f.row(by + d)[bx + 3];
  }
  const auto mid = ring.begin() + long(n / 2);
  std::nth_element(ring.begin(), mid, ring.begin() + long(n));
  const int bg = *mid;
  if (peak <= bg) return false;
  // Most of the window's light must be new. A steady bright LED's flank rises and falls by
  // its shot noise, which the frame's sigma (set by the dark background) does not cover;
  // what lit up since the last frame rises by all of its light.
  int light = 0;
  for (int y = 2 * k.r; y < 2 * k.r + 4; ++y)
    for (int x = 2 * k.c; x < 2 * k.c + 4; ++x) light += int(f.row(y)[x]) - bg;
  if (2 * k.rise < light) return false;
  float sw = 0, sx = 0, sy = 0;
  int above_half = 0;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const int w = int(f.row(by + dy)[bx + dx]) - bg;
      if (w <= 0) continue;
      sw += float(w);
      sx += float(w) * float(bx + dx);
      sy += float(w) * float(by + dy);
      if (2 * w >= peak - bg) ++above_half;
    }
  if (sw <= 0) return false;
  p.x = sx / sw;
  p.y = sy / sw;
  p.peak = std::uint16_t(peak);
  p.pixels = std::uint16_t(above_half);
  return true;
}

}  // namespace uvdar::pipeline
