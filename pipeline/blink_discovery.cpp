#include "pipeline/blink_discovery.hpp"

#include <algorithm>
#include <cmath>

namespace uvdar::pipeline {
namespace {

// Robust sigma (1.4826 x median absolute deviation) and median of a few values, in place.
template <std::size_t N>
void median_and_sigma(std::array<int, N>& v, std::size_t n, int& median, float& sigma) {
  const auto mid = v.begin() + long(n / 2);
  std::nth_element(v.begin(), mid, v.begin() + long(n));
  median = *mid;
  for (std::size_t i = 0; i < n; ++i) v[i] = std::abs(v[i] - median);
  std::nth_element(v.begin(), mid, v.begin() + long(n));
  sigma = 1.4826f * float(*mid);
}

constexpr int kChunk = 32;       // bins scanned for a maximum before looking at each one
constexpr int kMarginBins = 2;   // windows this close to the border are not tested
constexpr int kLocalHalf = 6;    // the neighbourhood of a window: +-6 bins (+-12 px)
constexpr float kMinSigma = 0.5f;
constexpr int kRowClamp = 48;    // a bin's rise counts at most this much towards its row's offset

}  // namespace

BlinkDiscovery::BlinkDiscovery(double snr, int width, int height, const std::vector<std::uint8_t>& mask)
    : snr_(snr), width_(width), height_(height), bw_(width / 2), bh_(height / 2) {
  if (!enabled()) return;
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
  if (!enabled() || f.width != width_ || f.height != height_) return;
  // The rise of every bin since the last frame.
  for (int r = 0; r < bh_; ++r) {
    const std::uint8_t* p0 = f.row(2 * r);
    const std::uint8_t* p1 = f.row(2 * r + 1);
    std::uint16_t* prev = previous_.data() + std::size_t(r) * std::size_t(bw_);
    std::int16_t* rise = rise_.data() + std::size_t(r) * std::size_t(bw_);
    int row_sum = 0;
    for (int c = 0; c < bw_; ++c) {
      const auto s = std::uint16_t(p0[2 * c] + p0[2 * c + 1] + p1[2 * c] + p1[2 * c + 1]);
      rise[c] = std::int16_t(int(s) - int(prev[c]));
      row_sum += std::clamp(int(rise[c]), -kRowClamp, kRowClamp);
      prev[c] = s;
    }
    // A sensor's row banding changes every frame: a whole row rises or falls. That offset is
    // the row's mean rise, each bin's clamped so that an LED switching (+-1000) moves it by
    // a fraction of a grey level; it is taken out.
    const auto offset = std::int16_t(row_sum / bw_);
    for (int c = 0; c < bw_; ++c) rise[c] = std::int16_t(rise[c] - offset);
  }
  if (!have_previous_) {
    have_previous_ = true;
    return;
  }
  // The frame's noise: median and MAD of the rises over a sample of bins (a histogram: no
  // sort). The stride is odd so that the sample covers every column.
  constexpr int kOffset = 1024;
  constexpr std::size_t kStride = 13;
  histogram_.fill(0);
  std::uint32_t samples = 0;
  for (std::size_t i = 0; i < rise_.size(); i += kStride, ++samples)
    ++histogram_[std::size_t(std::clamp(int(rise_[i]) + kOffset, 0, int(histogram_.size()) - 1))];
  if (samples == 0) return;
  // Quantiles interpolated inside a histogram bin (each integer standing for the unit
  // interval around it): a bin's rise is an integer, and a median absolute deviation of
  // 2 or 3 grey levels read off as an integer is off by up to a quarter.
  auto quantile = [&](double q) {
    const double target = q * double(samples);
    double acc = 0;
    for (std::size_t v = 0; v < histogram_.size(); ++v) {
      const double n = histogram_[v];
      if (n > 0 && acc + n >= target) return double(v) - 0.5 + (target - acc) / n - kOffset;
      acc += n;
    }
    return double(histogram_.size()) - kOffset;
  };
  median_rise_ = int(std::lround(quantile(0.5)));
  last_sigma_ = std::max(kMinSigma, float((quantile(0.75) - quantile(0.25)) / 1.349));
  // A window sums four bins: its noise is twice a bin's.
  const int threshold = 4 * median_rise_ + int(std::ceil(snr_ * 2.0 * double(last_sigma_)));

  // Windows above the threshold, scanned a chunk at a time (the maximum of a chunk is a
  // loop the compiler vectorises; nearly every chunk ends there).
  candidate_count_ = 0;
  std::array<int, kChunk> sums{};
  for (int r = kMarginBins; r + 1 < bh_ - kMarginBins; ++r) {
    const std::int16_t* a = rise_.data() + std::size_t(r) * std::size_t(bw_);
    const std::int16_t* b = a + bw_;
    for (int c0 = kMarginBins; c0 + 1 < bw_ - kMarginBins; c0 += kChunk) {
      const int n = std::min(kChunk, bw_ - kMarginBins - 1 - c0);
      int best = -32768;
      for (int k = 0; k < n; ++k) {
        const int c = c0 + k;
        sums[std::size_t(k)] = a[c] + a[c + 1] + b[c] + b[c + 1];
        best = std::max(best, sums[std::size_t(k)]);
      }
      if (best <= threshold) continue;
      for (int k = 0; k < n; ++k) {
        if (sums[std::size_t(k)] <= threshold) continue;
        const Candidate cand{r, c0 + k, sums[std::size_t(k)]};
        if (candidate_count_ < candidates_.size()) {
          candidates_[candidate_count_++] = cand;
        } else {  // full: the weakest gives way
          auto weakest = std::min_element(candidates_.begin(), candidates_.end(),
                                          [](const Candidate& x, const Candidate& y) { return x.rise < y.rise; });
          if (weakest->rise < cand.rise) *weakest = cand;
        }
      }
    }
  }
  // One candidate per spot: the window whose rise is the largest of its 8 neighbours.
  auto window = [&](int r, int c) {
    const std::int16_t* a = rise_.data() + std::size_t(r) * std::size_t(bw_);
    return a[c] + a[c + 1] + a[c + bw_] + a[c + bw_ + 1];
  };
  std::size_t kept = 0;
  for (std::size_t i = 0; i < candidate_count_; ++i) {
    const Candidate& k = candidates_[i];
    bool peak = true;
    for (int dr = -1; dr <= 1 && peak; ++dr)
      for (int dc = -1; dc <= 1 && peak; ++dc) {
        if (dr == 0 && dc == 0) continue;
        const int v = window(k.r + dr, k.c + dc);
        // Ties go to the first window in scan order, so a plateau gives one candidate.
        peak = v < k.rise || (v == k.rise && (dr > 0 || (dr == 0 && dc > 0)));
      }
    if (peak) candidates_[kept++] = k;
  }
  candidate_count_ = kept;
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
  std::array<int, (2 * kLocalHalf + 2) * (2 * kLocalHalf + 2)> v{};
  std::size_t n = 0;
  for (int r = std::max(0, k.r - kLocalHalf); r < std::min(bh_, k.r + kLocalHalf + 2); ++r)
    for (int c = std::max(0, k.c - kLocalHalf); c < std::min(bw_, k.c + kLocalHalf + 2); ++c) {
      if (r >= k.r - 1 && r <= k.r + 2 && c >= k.c - 1 && c <= k.c + 2) continue;  // the spot
      v[n++] = rise_[std::size_t(r) * std::size_t(bw_) + std::size_t(c)];
    }
  if (n < 16) return false;
  int median = 0;
  float sigma = 0;
  median_and_sigma(v, n, median, sigma);
  sigma = std::max(sigma, kMinSigma);
  return float(k.rise - 4 * median) > float(snr_) * 2.0f * sigma;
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
