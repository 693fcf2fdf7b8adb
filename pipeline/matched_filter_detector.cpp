#include "pipeline/matched_filter_detector.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace uvdar::pipeline {

namespace {
constexpr float kMinSigma = 0.5f;         // below the 8-bit quantisation's own noise, never trusted
constexpr float kNoiseAverage = 0.25f;    // share of a new frame in the tiles' noise averages
constexpr float kPreMargin = 1.0f;        // the pre-filter passes pixels this many sigmas below the threshold
constexpr float kSqrtPiHalf = 0.886226925f;
constexpr int kRingPixels = 56;           // Chebyshev distance 3 (24 px) and 4 (32 px)
constexpr int kRingTrim = 14;             // interquartile mean: 14 dropped at each end
constexpr std::size_t kMaxCandidates = 1u << 15;
constexpr int kSaturated = 250;         // a pixel this bright may be clipped
}  // namespace

float MatchedFilterDetector::noise_gain() {
  static const float k = std::sqrt(36.0f + 256.0f * 1.2f / float(kRingPixels));
  return k;
}

MatchedFilterDetector::MatchedFilterDetector(MatchedFilterParams params, int width, int height)
    : p_(params),
      width_(width),
      height_(height),
      tiles_x_((width + kTileW - 1) / kTileW),
      tiles_y_((height + kTileH - 1) / kTileH),
      clip_(std::size_t(tiles_x_) * std::size_t(tiles_y_)),
      sums_(clip_.size()),
      tiles_(clip_.size()),
      sigma_(clip_.size(), 1.0f),
      level_(clip_.size(), 0.0f),
      near_(clip_.size(), 0),
      candidates_(kMaxCandidates),
      stamp_(std::size_t(width) * std::size_t(height), 0) {}

void MatchedFilterDetector::update_noise(const FrameView& f) {
  tile_sums_simd(f, clip_.data(), tiles_x_, sums_.data());
  for (std::size_t i = 0; i < sums_.size(); ++i) {
    const TileSums& s = sums_[i];
    if (s.diff_n == 0 || s.level_n == 0) continue;  // no sampled row (a frame's partial last tile)
    // E|d| = 2 sigma / sqrt(pi) for the difference of two white-noise pixels (sigma_d = sqrt 2 sigma).
    const float sigma = std::max(kMinSigma, float(s.diff_sum) / float(s.diff_n) * kSqrtPiHalf);
    const float level = float(s.level_sum) / float(s.level_n);
    if (primed_) {
      sigma_[i] += kNoiseAverage * (sigma - sigma_[i]);
      level_[i] += kNoiseAverage * (level - level_[i]);
    } else {
      sigma_[i] = sigma;
      level_[i] = level;
    }
    // Next frame counts a difference at most 4 of its sigmas, a level at most 4 sigma up.
    clip_[i].diff_clip = std::uint8_t(std::min(255.0f, std::ceil(4 * 1.41421356f * sigma_[i] + 1)));
    clip_[i].level_clip = std::uint8_t(std::min(255.0f, std::ceil(level_[i] + 4 * sigma_[i] + 1)));
  }
  primed_ = true;
}

void MatchedFilterDetector::set_thresholds(const Predictions& pred) {
  std::fill(near_.begin(), near_.end(), std::uint8_t(0));
  const float r = p_.track_radius_px + 2;
  for (std::uint32_t i = 0; i < pred.count; ++i) {
    const PredictedPoint& q = pred.points[i];
    if (!(q.x > -r && q.y > -r && q.x < float(width_) + r && q.y < float(height_) + r)) continue;
    const int tx0 = std::clamp(int(std::floor((q.x - r) / kTileW)), 0, tiles_x_ - 1);
    const int tx1 = std::clamp(int(std::floor((q.x + r) / kTileW)), 0, tiles_x_ - 1);
    const int ty0 = std::clamp(int(std::floor((q.y - r) / kTileH)), 0, tiles_y_ - 1);
    const int ty1 = std::clamp(int(std::floor((q.y + r) / kTileH)), 0, tiles_y_ - 1);
    for (int ty = ty0; ty <= ty1; ++ty)
      for (int tx = tx0; tx <= tx1; ++tx) near_[std::size_t(ty * tiles_x_ + tx)] = 1;
  }
  const float k16 = noise_gain() / 16;  // the statistic's noise per sigma, as a 3x3 mean
  for (std::size_t i = 0; i < tiles_.size(); ++i) {
    const float sigma = sigma_[i], level = level_[i];
    const float z = (near_[i] ? std::min(p_.track_snr, p_.birth_snr) : p_.birth_snr) - kPreMargin;
    PrefilterTile t;
    t.offset = std::uint8_t(std::clamp(std::floor(level - 3 * sigma - 1), 0.0f, 255.0f));
    // Rounding: the two horizontal averages add 0.375 DN on average, the vertical ones
    // 0.375 steps; their rms (~0.25 DN) is added to the noise.
    const float noise_mean = std::sqrt(k16 * k16 * sigma * sigma + 0.06f);
    for (int shift = 2; shift >= 0; --shift) {
      const float scale = float(1 << shift);
      const float thr = scale * (level - float(t.offset) + 0.375f + z * noise_mean) + 0.375f;
      if (thr < 254.5f) {
        t.shift = std::uint8_t(shift);
        t.threshold = std::uint8_t(std::max(0.0f, std::floor(thr)));
        break;
      }
    }
    tiles_[i] = t;
  }
}

int MatchedFilterDetector::sum3x3(const FrameView& f, int x, int y) const {
  const std::uint8_t* a = f.row(y - 1) + x;
  const std::uint8_t* b = f.row(y) + x;
  const std::uint8_t* c = f.row(y + 1) + x;
  const int ha = a[-1] + 2 * a[0] + a[1], hb = b[-1] + 2 * b[0] + b[1], hc = c[-1] + 2 * c[0] + c[1];
  return ha + 2 * hb + hc;
}

float MatchedFilterDetector::ring_background(const FrameView& f, int x, int y) const {
  std::array<std::uint8_t, kRingPixels> v;
  std::size_t n = 0;
  for (int d = 3; d <= 4; ++d) {
    const std::uint8_t* top = f.row(y - d);
    const std::uint8_t* bottom = f.row(y + d);
    for (int dx = -d; dx <= d; ++dx) {
      v[n++] = top[x + dx];
      v[n++] = bottom[x + dx];
    }
    for (int dy = -d + 1; dy <= d - 1; ++dy) {
      const std::uint8_t* r = f.row(y + dy);
      v[n++] = r[x - d];
      v[n++] = r[x + d];
    }
  }
  // Ranks kRingTrim .. kRingPixels - kRingTrim - 1.
  std::nth_element(v.begin(), v.begin() + kRingTrim, v.end());
  std::nth_element(v.begin() + kRingTrim + 1, v.begin() + (kRingPixels - kRingTrim), v.end());
  int sum = 0;
  for (int i = kRingTrim; i < kRingPixels - kRingTrim; ++i) sum += v[std::size_t(i)];
  return float(sum) / float(kRingPixels - 2 * kRingTrim);
}

// The statistic's SNR at the best of four kernel phases: [1 2 1] centred on the pixel or
// [1 3 3 1] centred on its edge towards the brighter neighbour, in x and in y. An LED on a
// pixel corner keeps 93-99 % of the ideal SNR instead of 80 %; the look-elsewhere cost of
// four correlated tries is in the measured false-alarm rate.
float MatchedFilterDetector::best_phase_snr(const FrameView& f, int x, int y, float bg, float sigma) const {
  const int sx = sum3x3(f, x + 1, y) >= sum3x3(f, x - 1, y) ? x - 1 : x - 2;
  const int sy = sum3x3(f, x, y + 1) >= sum3x3(f, x, y - 1) ? y - 1 : y - 2;
  std::array<int, 6> h3{}, h4{};  // rows y-2 .. y+3
  for (int r = 0; r < 6; ++r) {
    const std::uint8_t* row = f.row(y - 2 + r);
    h3[std::size_t(r)] = row[x - 1] + 2 * row[x] + row[x + 1];
    h4[std::size_t(r)] = row[sx] + 3 * (row[sx + 1] + row[sx + 2]) + row[sx + 3];
  }
  const int oy = sy - (y - 2);  // first row of the y half-phase in h3/h4
  const auto v3 = [&](const std::array<int, 6>& h) { return h[1] + 2 * h[2] + h[3]; };
  const auto v4 = [&](const std::array<int, 6>& h) {
    return h[std::size_t(oy)] + 3 * (h[std::size_t(oy + 1)] + h[std::size_t(oy + 2)]) + h[std::size_t(oy + 3)];
  };
  struct Phase {
    int sum;
    float weight, norm;  // sum of the kernel, K of the statistic
  };
  static const auto gain = [](float norm2, float weight) { return std::sqrt(norm2 + weight * weight * 1.2f / float(kRingPixels)); };
  static const float k33 = gain(36, 16), k43 = gain(120, 32), k44 = gain(400, 64);
  const std::array<Phase, 4> phases{{{v3(h3), 16, k33}, {v3(h4), 32, k43}, {v4(h3), 32, k43}, {v4(h4), 64, k44}}};
  float best = -1e30f;
  for (const Phase& ph : phases) best = std::max(best, (float(ph.sum) - ph.weight * bg) / (sigma * ph.norm));
  return best;
}

bool MatchedFilterDetector::near_prediction(const Predictions& pred, float x, float y) const {
  const float r2 = p_.track_radius_px * p_.track_radius_px;
  for (std::uint32_t i = 0; i < pred.count; ++i) {
    const float dx = pred.points[i].x - x, dy = pred.points[i].y - y;
    if (dx * dx + dy * dy <= r2) return true;
  }
  return false;
}

float MatchedFilterDetector::threshold_at(const Predictions& pred, float x, float y) const {
  if (p_.track_snr < p_.birth_snr && near_prediction(pred, x, y)) return p_.track_snr;
  return p_.birth_snr;
}

void MatchedFilterDetector::visit(int x, int y, int r) {
  for (int yy = std::max(0, y - r); yy <= std::min(height_ - 1, y + r); ++yy)
    for (int xx = std::max(0, x - r); xx <= std::min(width_ - 1, x + r); ++xx)
      stamp_[std::size_t(yy) * std::size_t(width_) + std::size_t(xx)] = generation_;
}

float MatchedFilterDetector::sigma_at(int x, int y) const {
  const int tx = std::clamp(x / kTileW, 0, tiles_x_ - 1), ty = std::clamp(y / kTileH, 0, tiles_y_ - 1);
  return sigma_[std::size_t(ty * tiles_x_ + tx)];
}

float MatchedFilterDetector::snr_at(const FrameView& f, int x, int y) const {
  const float t = float(sum3x3(f, x, y)) - 16 * ring_background(f, x, y);
  return t / (sigma_at(x, y) * noise_gain());
}

std::size_t MatchedFilterDetector::detect(const FrameView& f, const Predictions& pred, DetectedPoint* out,
                                          std::size_t capacity) {
  if (f.width != width_ || f.height != height_ || width_ < 2 * kBorder + 1 || height_ < 2 * kBorder + 1) return 0;
  if (++generation_ == 0) {  // wrapped: forget every stamp once (every 18 minutes at 60 Hz)
    std::fill(stamp_.begin(), stamp_.end(), std::uint16_t(0));
    generation_ = 1;
  }
  update_noise(f);
  set_thresholds(pred);
  candidates_.clear();
  prefilter_simd(f, tiles_.data(), tiles_x_, candidates_);

  const float k = noise_gain();
  std::size_t n = 0;
  for (std::size_t c = 0; c < candidates_.count && n < capacity; ++c) {
    int x = candidates_.pixels[c].x, y = candidates_.pixels[c].y;
    if (visited(x, y)) continue;
    // Climb to the local maximum of the 3x3 sum (ties stay): that is where the filter peaks.
    // The climb from a pixel is unique, so a climb that meets a pixel of an earlier path (or
    // a point's neighbourhood) ends where that one did: it stops there. Every path is
    // stamped, so the 20-50 candidate pixels of one bright spot cost one climb.
    std::array<std::uint32_t, 10> path;
    std::size_t path_n = 0;
    path[path_n++] = std::uint32_t(y) * std::uint32_t(width_) + std::uint32_t(x);
    bool known = false;
    int best = sum3x3(f, x, y);
    for (int step = 0; step < 8 && !known; ++step) {
      int bx = x, by = y;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if ((!dx && !dy) || nx < kBorder || ny < kBorder || nx >= width_ - kBorder || ny >= height_ - kBorder) continue;
          const int s = sum3x3(f, nx, ny);
          if (s > best) {
            best = s;
            bx = nx;
            by = ny;
          }
        }
      if (bx == x && by == y) break;
      x = bx;
      y = by;
      known = visited(x, y);
      path[path_n++] = std::uint32_t(y) * std::uint32_t(width_) + std::uint32_t(x);
    }
    for (std::size_t i = 0; i < path_n; ++i) stamp_[path[i]] = generation_;
    if (known) continue;
    const float bg = ring_background(f, x, y);
    const float sigma = sigma_at(x, y);
    const float t = float(best) - 16 * bg;
    if (t < std::min(p_.track_snr, p_.birth_snr) * sigma * k * 0.8f) continue;  // no phase can reach it
    if (best_phase_snr(f, x, y, bg, sigma) < threshold_at(pred, float(x), float(y))) continue;
    // A point: its position is the centroid of the light above the background in its 3x3.
    int peak = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) peak = std::max(peak, int(f.row(y + dy)[x + dx]));
    const bool saturated = peak >= kSaturated;
    float sw = 0, sx = 0, sy = 0;
    int pixels = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int v = f.row(y + dy)[x + dx];
        pixels += float(v) - bg > 2 * sigma;
        const float w = std::max(0.0f, float(v) - bg);
        sw += w;
        sx += w * float(x + dx);
        sy += w * float(y + dy);
      }
    float cx = sw > 0 ? sx / sw : float(x), cy = sw > 0 ? sy / sw : float(y);
    // A saturated spot's 3x3 sums are a plateau the climb stops anywhere on: its position is
    // the centre of its saturated core (found twice, the second time around the first),
    // which a dimmer neighbour's light cannot pull.
    for (int pass = 0; saturated && pass < 2; ++pass) {
      const int ox = std::clamp(int(std::lround(cx)), 3, width_ - 4), oy = std::clamp(int(std::lround(cy)), 3, height_ - 4);
      int n_core = 0, sum_x = 0, sum_y = 0;
      for (int dy = -3; dy <= 3; ++dy)
        for (int dx = -3; dx <= 3; ++dx)
          if (f.row(oy + dy)[ox + dx] >= kSaturated) {
            ++n_core;
            sum_x += ox + dx;
            sum_y += oy + dy;
          }
      if (n_core == 0) break;
      cx = float(sum_x) / float(n_core);
      cy = float(sum_y) / float(n_core);
      pixels = std::max(pixels, n_core);
    }
    const int r = saturated ? 3 : 1;
    out[n++] = {cx, cy, std::uint16_t(peak), std::uint16_t(std::max(1, pixels))};
    // One point per spot: a plateau or a second maximum beside it is the same LED.
    visit(int(std::lround(cx)), int(std::lround(cy)), r + 1);
    visit(x, y, r + 1);
    if (!saturated) find_fainter_neighbours(f, pred, x, y, bg, sigma, t, cx, cy, out, n, capacity);
  }
  return n;
}

// A fainter LED 2-4 px from a point is no maximum of the 3x3 sums, often not even of the raw
// pixels: it sits on the brighter one's slope. So the brighter LED's light is taken away,
// modelled as a Gaussian PSF (psf_sigma_px) at its centroid scaled to its statistic, and the
// residual's 3x3 sums are searched for maxima at Chebyshev distance 2-4 from it, each tested
// against the same thresholds. A saturated point is skipped: its core does not give its wings.
void MatchedFilterDetector::find_fainter_neighbours(const FrameView& f, const Predictions& pred, int mx, int my,
                                                    float bg, float sigma, float t_main, float cx, float cy,
                                                    DetectedPoint* out, std::size_t& n, std::size_t capacity) {
  constexpr int kR = 6;  // residual window: the 3x3 sums at distance <= 5 (candidates and their neighbours)
  if (mx - kR - 1 < 0 || my - kR - 1 < 0 || mx + kR + 1 >= width_ || my + kR + 1 >= height_) return;
  const float inv2s2 = 1.0f / (2 * p_.psf_sigma_px * p_.psf_sigma_px);
  std::array<float, 2 * kR + 1> gx{}, gy{};
  for (int d = -kR; d <= kR; ++d) {
    const float ex = float(mx + d) - cx, ey = float(my + d) - cy;
    gx[std::size_t(d + kR)] = std::exp(-ex * ex * inv2s2);
    gy[std::size_t(d + kR)] = std::exp(-ey * ey * inv2s2);
  }
  float unit = 0;  // the 3x3 sum of a unit-peak PSF at the point's own pixel
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx)
      unit += float((2 - std::abs(dx)) * (2 - std::abs(dy))) * gx[std::size_t(kR + dx)] * gy[std::size_t(kR + dy)];
  if (unit <= 0) return;
  const float amplitude = t_main / unit;
  std::array<std::array<float, 2 * kR + 1>, 2 * kR + 1> res;  // [y][x]: light above bg and the model
  for (int dy = -kR; dy <= kR; ++dy) {
    const std::uint8_t* row = f.row(my + dy);
    for (int dx = -kR; dx <= kR; ++dx)
      res[std::size_t(dy + kR)][std::size_t(dx + kR)] =
          float(row[mx + dx]) - bg - amplitude * gx[std::size_t(dx + kR)] * gy[std::size_t(dy + kR)];
  }
  constexpr int kS = kR - 1;
  // 3x3 binomial sums of the residual, separably: [1 2 1] along rows, then along columns.
  std::array<std::array<float, 2 * kS + 1>, 2 * kR + 1> hsum;
  for (int y = -kR; y <= kR; ++y)
    for (int x = -kS; x <= kS; ++x) {
      const auto& r = res[std::size_t(y + kR)];
      hsum[std::size_t(y + kR)][std::size_t(x + kS)] =
          r[std::size_t(x - 1 + kR)] + 2 * r[std::size_t(x + kR)] + r[std::size_t(x + 1 + kR)];
    }
  std::array<std::array<float, 2 * kS + 1>, 2 * kS + 1> sums;
  for (int y = -kS; y <= kS; ++y)
    for (int x = -kS; x <= kS; ++x)
      sums[std::size_t(y + kS)][std::size_t(x + kS)] = hsum[std::size_t(y - 1 + kR)][std::size_t(x + kS)] +
                                                       2 * hsum[std::size_t(y + kR)][std::size_t(x + kS)] +
                                                       hsum[std::size_t(y + 1 + kR)][std::size_t(x + kS)];
  const float k = noise_gain();
  for (int y = -kS; y <= kS; ++y)
    for (int x = -kS; x <= kS; ++x) {
      // Distance 2-4; the sums reach one further, so a slope rising beyond is no maximum.
      if (std::max(std::abs(x), std::abs(y)) < 2 || std::max(std::abs(x), std::abs(y)) > kS - 1 || n >= capacity) continue;
      const int ax = mx + x, ay = my + y;
      if (ax < kBorder || ay < kBorder || ax >= width_ - kBorder || ay >= height_ - kBorder) continue;
      const float c = sums[std::size_t(y + kS)][std::size_t(x + kS)];
      bool is_max = true;  // among the residual sums around it (ties go to the first in scan order)
      for (int dy = -1; dy <= 1 && is_max; ++dy)
        for (int dx = -1; dx <= 1 && is_max; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if ((!dx && !dy) || std::abs(nx) > kS || std::abs(ny) > kS) continue;
          const float o = sums[std::size_t(ny + kS)][std::size_t(nx + kS)];
          is_max = (dy < 0 || (dy == 0 && dx < 0)) ? c > o : c >= o;
        }
      if (!is_max || c < threshold_at(pred, float(ax), float(ay)) * sigma * k) continue;
      bool taken = false;
      for (std::size_t i = 0; i < n && !taken; ++i) {
        const float ddx = out[i].x - float(ax), ddy = out[i].y - float(ay);
        taken = ddx * ddx + ddy * ddy < 2.25f;
      }
      if (taken) continue;
      float sw = 0, sx = 0, sy = 0;
      int pixels = 0, peak = 0;
      bool clipped = false;  // a saturated LED's wing, not a fainter LED
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) clipped |= f.row(ay + dy)[ax + dx] >= kSaturated;
      if (clipped) continue;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const float v = res[std::size_t(y + dy + kR)][std::size_t(x + dx + kR)];
          peak = std::max(peak, int(f.row(ay + dy)[ax + dx]));
          pixels += v > 2 * sigma;
          const float w = std::max(0.0f, v);
          sw += w;
          sx += w * float(ax + dx);
          sy += w * float(ay + dy);
        }
      out[n++] = {sw > 0 ? sx / sw : float(ax), sw > 0 ? sy / sw : float(ay), std::uint16_t(peak),
                  std::uint16_t(std::max(1, pixels))};
      visit(ax, ay, 2);
    }
}

}  // namespace uvdar::pipeline
