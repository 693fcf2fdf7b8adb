#include "pipeline/adaptive_detector.hpp"

#include <algorithm>
#include <Eigen/Dense>
#include <bit>
#include <cmath>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace uvdar::pipeline {

namespace {
// The first i in [from, to) with row[i] > t, or `to`. Hand-written because it is the
// per-pixel loop of local mode's ROI scan: nearly every pixel is background below the
// candidate level, and testing 16 at a time (SSE2, the x86-64 baseline) skips them; there is
// no library primitive for "first pixel above" on a sub-row that does not copy it.
int next_above(const std::uint8_t* row, int from, int to, std::uint8_t t) {
  int i = from;
#if defined(__SSE2__)
  const __m128i tv = _mm_set1_epi8(static_cast<char>(t));
  for (; i + 16 <= to; i += 16) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + i));
    // v <= t exactly where max(v, t) == t.
    const auto at_most = unsigned(_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, tv), tv)));
    if (at_most != 0xffffu) return i + std::countr_zero(~at_most & 0xffffu);
  }
#endif
  for (; i < to; ++i)
    if (row[i] > t) return i;
  return to;
}
}  // namespace

const char* to_string(DetectorMode m) {
  switch (m) {
    case DetectorMode::kStatic: return "static";
    case DetectorMode::kOtsu: return "otsu";
    case DetectorMode::kKl: return "kl";
    case DetectorMode::kLocal: return "local";
  }
  return "?";
}

bool parse_detector_mode(const std::string& s, DetectorMode& out) {
  for (DetectorMode m : {DetectorMode::kStatic, DetectorMode::kOtsu, DetectorMode::kKl, DetectorMode::kLocal})
    if (s == to_string(m)) {
      out = m;
      return true;
    }
  return false;
}

AdaptiveDetector::AdaptiveDetector(DetectorMode mode, AdaptiveParams params, int width, int height)
    : mode_(mode), p_(params), width_(width), height_(height) {
  const int r = std::max(1, int(std::ceil(3 * p_.unsharp_sigma)));
  kernel_.resize(std::size_t(2 * r + 1));
  double sum = 0;
  for (int i = -r; i <= r; ++i) sum += kernel_[std::size_t(i + r)] = float(std::exp(-i * i / (2 * p_.unsharp_sigma * p_.unsharp_sigma)));
  for (float& k : kernel_) k = float(k / sum);
  const std::size_t n = std::size_t(p_.max_roi_side) * std::size_t(p_.max_roi_side);
  tmp_.resize(n);
  blurred_.resize(n);
  enhanced_.resize(n);
  labels_.resize(n);
  stack_.resize(n);
  components_.resize(n / 2 + 1);
}

std::size_t AdaptiveDetector::build_rois(const Predictions& pr, std::array<Roi, kMaxTracks>& rois) const {
  if (pr.count == 0 || int(pr.count) >= p_.max_rois) return 0;  // Algorithm 1, line 3
  std::size_t n = 0;
  for (std::uint32_t i = 0; i < pr.count && n < rois.size(); ++i) {
    const int cx = int(std::lround(pr.points[i].x)), cy = int(std::lround(pr.points[i].y));
    Roi r{std::max(0, cx - p_.roi_half), std::max(0, cy - p_.roi_half), std::min(width_, cx + p_.roi_half),
          std::min(height_, cy + p_.roi_half)};
    if (r.x1 - r.x0 < 3 || r.y1 - r.y0 < 3) continue;
    rois[n++] = r;
  }
  // Algorithm 2: an ROI absorbs every ROI it overlaps, until none overlap.
  bool merged = true;
  while (merged) {
    merged = false;
    for (std::size_t i = 0; i < n && !merged; ++i)
      for (std::size_t j = i + 1; j < n; ++j) {
        Roi& a = rois[i];
        const Roi& b = rois[j];
        if (a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1) {
          a = {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1), std::max(a.y1, b.y1)};
          rois[j] = rois[--n];
          merged = true;
          break;
        }
      }
  }
  // Keep the work bounded: a merged ROI is clipped around its centre.
  for (std::size_t i = 0; i < n; ++i) {
    Roi& r = rois[i];
    if (r.x1 - r.x0 > p_.max_roi_side) {
      const int c = (r.x0 + r.x1) / 2;
      r.x0 = c - p_.max_roi_side / 2;
      r.x1 = r.x0 + p_.max_roi_side;
    }
    if (r.y1 - r.y0 > p_.max_roi_side) {
      const int c = (r.y0 + r.y1) / 2;
      r.y0 = c - p_.max_roi_side / 2;
      r.y1 = r.y0 + p_.max_roi_side;
    }
  }
  return n;
}

std::uint8_t AdaptiveDetector::otsu_threshold(const std::array<std::uint32_t, 256>& hist) {
  // eq. 4.2-4.7: maximise omega_b * omega_f * (mu_b - mu_f)^2 over t.
  double total = 0, sum_all = 0;
  for (int i = 0; i < 256; ++i) {
    total += hist[std::size_t(i)];
    sum_all += double(i) * hist[std::size_t(i)];
  }
  if (total == 0) return 255;
  double wb = 0, sum_b = 0, best = -1;
  int best_t = 0;
  for (int t = 0; t < 255; ++t) {
    wb += hist[std::size_t(t)];
    sum_b += double(t) * hist[std::size_t(t)];
    const double wf = total - wb;
    if (wb == 0 || wf == 0) continue;
    const double mb = sum_b / wb, mf = (sum_all - sum_b) / wf;
    const double between = (wb / total) * (wf / total) * (mb - mf) * (mb - mf);
    if (between > best) {
      best = between;
      best_t = t;
    }
  }
  return std::uint8_t(best_t);
}

std::uint8_t AdaptiveDetector::kl_threshold(const std::array<std::uint32_t, 256>& hist) {
  // eq. 4.8-4.13 with the estimate distribution of the binarised ROI: each pixel replaced by
  // the mean of its segment (background below t, foreground above). D(t) is the divergence
  // between the ROI's intensity mass and that estimate; the t that loses least wins.
  // Computed from the equations, indices aligned: the fork's loop read past its arrays.
  double total = 0;
  for (auto h : hist) total += h;
  if (total == 0) return 255;
  std::array<double, 257> m0{}, m1{}, m1log{};
  for (int i = 0; i < 256; ++i) {
    const double p = hist[std::size_t(i)] / total;
    m0[std::size_t(i + 1)] = m0[std::size_t(i)] + p;
    m1[std::size_t(i + 1)] = m1[std::size_t(i)] + i * p;
    m1log[std::size_t(i + 1)] = m1log[std::size_t(i)] + (i > 0 ? i * p * std::log(double(i)) : 0.0);
  }
  double best = 1e300;
  int best_t = 0;
  for (int t = 0; t < 255; ++t) {
    const double wb = m0[std::size_t(t + 1)], wf = 1 - wb;
    const double sb = m1[std::size_t(t + 1)], sf = m1[256] - sb;
    if (wb <= 0 || wf <= 0 || sb <= 0 || sf <= 0) continue;
    const double mu_b = sb / wb, mu_f = sf / wf;
    // sum_i i P(i) log(i / mu) over each segment
    const double d = (m1log[std::size_t(t + 1)] - sb * std::log(mu_b)) + (m1log[256] - m1log[std::size_t(t + 1)] - sf * std::log(mu_f));
    if (d < best) {
      best = d;
      best_t = t;
    }
  }
  return std::uint8_t(best_t);
}

void AdaptiveDetector::add_point(float x, float y, std::uint16_t peak, std::uint16_t pixels) {
  for (std::size_t i = 0; i < adaptive_count_; ++i) {
    const float dx = adaptive_[i].x - x, dy = adaptive_[i].y - y;
    if (dx * dx + dy * dy < 1.0f) return;  // the same spot from two ROIs
  }
  if (adaptive_count_ < adaptive_.size()) adaptive_[adaptive_count_++] = {x, y, peak, pixels};
}

void AdaptiveDetector::process_thesis(const FrameView& f, const Roi& r) {
  const int w = r.x1 - r.x0, h = r.y1 - r.y0;
  const int kr = int(kernel_.size() / 2);
  // eq. 4.1: E = alpha * R + beta * (R - G_sigma(R)); the blur clamps at the ROI's border.
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* row = f.row(r.y0 + y) + r.x0;
    for (int x = 0; x < w; ++x) {
      float s = 0;
      for (int k = -kr; k <= kr; ++k) s += kernel_[std::size_t(k + kr)] * row[std::clamp(x + k, 0, w - 1)];
      tmp_[std::size_t(y) * w + x] = s;
    }
  }
  std::array<std::uint32_t, 256> hist{};
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* row = f.row(r.y0 + y) + r.x0;
    for (int x = 0; x < w; ++x) {
      float s = 0;
      for (int k = -kr; k <= kr; ++k) s += kernel_[std::size_t(k + kr)] * tmp_[std::size_t(std::clamp(y + k, 0, h - 1)) * w + x];
      const float e = float(p_.unsharp_alpha) * row[x] + float(p_.unsharp_beta) * (row[x] - s);
      const std::uint8_t v = std::uint8_t(std::clamp(std::lround(e), 0L, 255L));
      enhanced_[std::size_t(y) * w + x] = v;
      ++hist[v];
    }
  }
  const std::uint8_t t = mode_ == DetectorMode::kOtsu ? otsu_threshold(hist) : kl_threshold(hist);
  // Contours of the binary ROI (8-connected components), then the area filter.
  std::fill(labels_.begin(), labels_.begin() + long(w) * h, -1);
  std::size_t n_comp = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i0 = std::size_t(y) * w + x;
      if (enhanced_[i0] <= t || labels_[i0] >= 0) continue;
      if (n_comp == components_.size()) return;  // cannot happen: at most half the pixels
      Component& c = components_[n_comp];
      c = {0, 0, 0, 0, 0};
      std::size_t top = 0;
      stack_[top++] = std::int32_t(i0);
      labels_[i0] = std::int32_t(n_comp);
      while (top) {
        const std::int32_t i = stack_[--top];
        const int px = i % w, py = i / w;
        const std::uint8_t v = f.row(r.y0 + py)[r.x0 + px];
        ++c.area;
        c.sw += v;
        c.sx += double(v) * (r.x0 + px);
        c.sy += double(v) * (r.y0 + py);
        c.peak = std::max<std::uint16_t>(c.peak, v);
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int nx = px + dx, ny = py + dy;
            if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
            const std::size_t j = std::size_t(ny) * w + nx;
            if (enhanced_[j] > t && labels_[j] < 0) {
              labels_[j] = std::int32_t(n_comp);
              stack_[top++] = std::int32_t(j);
            }
          }
      }
      ++n_comp;
    }
  if (int(n_comp) >= p_.max_contours) return;  // a noisy ROI yields nothing
  int kept = 0;
  for (std::size_t k = 0; k < n_comp; ++k) kept += components_[k].area < p_.max_area;
  if (kept > p_.max_points) return;
  for (std::size_t k = 0; k < n_comp; ++k) {
    const Component& c = components_[k];
    if (c.area >= p_.max_area || c.sw <= 0) continue;
    add_point(float(c.sx / c.sw), float(c.sy / c.sw), c.peak, std::uint16_t(c.area));
  }
}

void AdaptiveDetector::process_local(const FrameView& f, const Roi& r) {
  const int w = r.x1 - r.x0, h = r.y1 - r.y0;
  // Background and noise of this ROI: median and 1.4826 * median absolute deviation, from
  // every other pixel of every other row (a quarter of the ROI is plenty for two quantiles).
  std::array<std::uint32_t, 256> hist{}, dev{};
  std::uint32_t samples = 0;
  for (int y = 0; y < h; y += 2) {
    const std::uint8_t* row = f.row(r.y0 + y) + r.x0;
    for (int x = 0; x < w; x += 2, ++samples) ++hist[row[x]];
  }
  const std::uint32_t half = samples / 2;
  int median = 0;
  for (std::uint32_t acc = 0; median < 255 && (acc += hist[std::size_t(median)]) <= half;) ++median;
  for (int v = 0; v < 256; ++v) dev[std::size_t(std::abs(v - median))] += hist[std::size_t(v)];
  int mad = 0;
  for (std::uint32_t acc = 0; mad < 255 && (acc += dev[std::size_t(mad)]) <= half;) ++mad;
  const double sigma = std::max(0.5, 1.4826 * mad);
  const int thr = median + std::max(p_.min_contrast, int(std::ceil(p_.noise_k * sigma)));
  if (thr >= 255) return;
  // Local maxima of the raw ROI above the threshold (ties go to the first in scan order);
  // a maximum needs min_peak_pixels above the threshold in its 3x3 so a lone noise pixel is
  // not a point. Raw maxima, not smoothed ones: a dim LED three pixels from a bright one is
  // still a maximum of its own.
  auto px = [&](int x, int y) { return int(f.row(r.y0 + y)[r.x0 + x]); };
  // A dimmer maximum (one pixel above thr, a far LED split across pixels) is kept when the
  // PSF-matched filter over its 3x3 says it is a point source well above the noise.
  const int candidate = median + std::max(p_.min_contrast / 2 + 1, int(std::ceil(p_.candidate_k * sigma)));
  constexpr float kW1 = 0.539f, kW2 = 0.291f;  // exp(-d^2 / (2 * 0.9^2)) at d = 1, sqrt(2)
  constexpr float kSumW2 = 1 + 4 * kW1 * kW1 + 4 * kW2 * kW2;
  const float mf_noise = float(sigma) / std::sqrt(kSumW2);
  if (candidate >= 255) return;
  int found = 0;
  for (int y = 1; y < h - 1; ++y) {
    const std::uint8_t* row = f.row(r.y0 + y) + r.x0;
    for (int x = next_above(row, 1, w - 1, std::uint8_t(candidate)); x < w - 1;
         x = next_above(row, x + 1, w - 1, std::uint8_t(candidate))) {
      const int c = row[x];
      bool is_max = true;
      for (int dy = -1; dy <= 1 && is_max; ++dy)
        for (int dx = -1; dx <= 1 && is_max; ++dx) {
          if (!dx && !dy) continue;
          const int o = px(x + dx, y + dy);
          is_max = (dy < 0 || (dy == 0 && dx < 0)) ? c > o : c >= o;
        }
      if (!is_max) continue;
      int above = 0;
      double sw = 0, sx = 0, sy = 0;
      int peak = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int v = px(x + dx, y + dy);
          above += v > thr;
          peak = std::max(peak, v);
          const double wgt = std::max(0, v - median);
          sw += wgt;
          sx += wgt * (r.x0 + x + dx);
          sy += wgt * (r.y0 + y + dy);
        }
      if (sw <= 0) continue;
      if (above < p_.min_peak_pixels || c <= thr) {
        const float edge = float(px(x - 1, y) + px(x + 1, y) + px(x, y - 1) + px(x, y + 1) - 4 * median);
        const float corner = float(px(x - 1, y - 1) + px(x + 1, y - 1) + px(x - 1, y + 1) + px(x + 1, y + 1) - 4 * median);
        const float amplitude = (float(c - median) + kW1 * edge + kW2 * corner) / kSumW2;
        if (amplitude < p_.point_snr * mf_noise) continue;
      }
      if (++found > 12) return;  // not point sources: leave this ROI to the static points
      add_point(float(sx / sw), float(sy / sw), std::uint16_t(peak), std::uint16_t(above));
    }
  }
}

namespace {
// One Gauss-Newton step of "background + sum of PSF spots" in amplitude and position for
// M spots (unknowns a_k, a_k dx_k, a_k dy_k), over a box of the frame.
struct PositionFit {
  const FrameView& f;
  int x0, y0, bw, bh;
  float bg, inv_s2;
  template <int M>
  void solve(const std::array<std::array<float, 16>, 4>& gx, const std::array<std::array<float, 16>, 4>& gy,
             const std::array<float, 4>& px, const std::array<float, 4>& py, std::array<float, 12>& out) const {
    constexpr int N = 3 * M;
    Eigen::Matrix<float, N, N> A = Eigen::Matrix<float, N, N>::Zero();
    Eigen::Matrix<float, N, 1> b = Eigen::Matrix<float, N, 1>::Zero();
    for (int y = 0; y < bh; ++y) {
      const std::uint8_t* row = f.row(y0 + y) + x0;
      for (int x = 0; x < bw; ++x) {
        Eigen::Matrix<float, N, 1> g;
        for (int k = 0; k < M; ++k) {
          const float gk = gx[std::size_t(k)][std::size_t(x)] * gy[std::size_t(k)][std::size_t(y)];
          g[3 * k] = gk;
          g[3 * k + 1] = gk * (float(x0 + x) - px[std::size_t(k)]) * inv_s2;
          g[3 * k + 2] = gk * (float(y0 + y) - py[std::size_t(k)]) * inv_s2;
        }
        A.noalias() += g * g.transpose();
        b += g * (float(row[x]) - bg);
      }
    }
    A.diagonal().array() += 1e-3f;  // keeps a dark spot's columns solvable
    const Eigen::Matrix<float, N, 1> sol = A.ldlt().solve(b);
    for (int i = 0; i < N; ++i) out[std::size_t(i)] = sol[i];
  }
};
}  // namespace

// Probes. Predictions closer than probe_link_px form a cluster (the LEDs of one far drone,
// two pixels apart); each cluster's pixels are fitted jointly as background + a sum of
// PSF-shaped spots at the predicted positions (linear least squares in the amplitudes), so
// a lit neighbour does not read as this LED's light. Noise of each amplitude from the
// background's robust sigma and the fit's covariance. Fixed-size arrays: no allocation.
void AdaptiveDetector::probe(const FrameView& f, const Predictions& predictions, DetectedFrame& out) const {
  out.probe_count = 0;
  if (mode_ != DetectorMode::kLocal || predictions.for_seq != out.meta.trigger_seq) return;
  constexpr int kMaxMembers = 4, kMargin = 7;
  const std::uint32_t n = std::min<std::uint32_t>(predictions.count, std::uint32_t(kMaxProbes));
  std::array<std::int16_t, kMaxProbes> cluster;
  std::array<float, kMaxProbes> amp{}, noise{}, px{}, py{};
  std::array<bool, kMaxProbes> valid{};
  for (std::uint32_t i = 0; i < n; ++i) {
    const PredictedPoint& pp = predictions.points[i];
    valid[i] = pp.x >= kMargin && pp.y >= kMargin && pp.x < float(f.width - kMargin) && pp.y < float(f.height - kMargin);
    cluster[i] = -1;
  }
  const float link2 = p_.probe_link_px * p_.probe_link_px;
  const float inv2s2 = 1.0f / (2.0f * p_.probe_sigma_px * p_.probe_sigma_px);
  std::int16_t clusters = 0;
  for (std::uint32_t seed = 0; seed < n; ++seed) {
    if (!valid[seed] || cluster[seed] >= 0) continue;
    std::array<std::uint32_t, kMaxMembers> members{};
    int m = 0;
    members[m++] = seed;
    cluster[seed] = clusters;
    // Predictions on top of a member (two tracks on one LED, about to be merged) are not
    // fitted as spots of their own, which would make the fit singular: they read the
    // member's amplitude.
    std::array<std::uint32_t, kMaxProbes> alias_of;
    std::size_t aliases = 0;
    std::array<std::uint32_t, kMaxProbes> aliased;
    for (int k = 0; k < m; ++k)  // grow by links to any member, up to kMaxMembers
      for (std::uint32_t j = 0; j < n; ++j) {
        if (!valid[j] || cluster[j] >= 0) continue;
        const float dx = predictions.points[j].x - predictions.points[members[std::size_t(k)]].x;
        const float dy = predictions.points[j].y - predictions.points[members[std::size_t(k)]].y;
        const float d2 = dx * dx + dy * dy;
        if (d2 > link2) continue;
        if (d2 < 1.0f) {
          cluster[j] = clusters;
          aliased[aliases] = j;
          alias_of[aliases++] = members[std::size_t(k)];
          continue;
        }
        if (m == kMaxMembers) continue;
        cluster[j] = clusters;
        members[std::size_t(m++)] = j;
      }
    ++clusters;
    // The window: 5x5 around each member's pixel, as one box.
    int x0 = f.width, y0 = f.height, x1 = 0, y1 = 0;
    for (int k = 0; k < m; ++k) {
      const PredictedPoint& pp = predictions.points[members[std::size_t(k)]];
      const int cx = int(std::lround(pp.x)), cy = int(std::lround(pp.y));
      x0 = std::min(x0, cx - 2);
      y0 = std::min(y0, cy - 2);
      x1 = std::max(x1, cx + 3);
      y1 = std::max(y1, cy + 3);
    }
    // Background: the ring two pixels outside the box.
    std::array<std::uint8_t, 128> ring{};
    std::size_t rn = 0;
    for (int x = x0 - 2; x < x1 + 2 && rn + 2 <= ring.size(); ++x) {
      ring[rn++] = f.row(y0 - 2)[x];
      ring[rn++] = f.row(y1 + 1)[x];
    }
    for (int y = y0 - 1; y < y1 + 1 && rn + 2 <= ring.size(); ++y) {
      ring[rn++] = f.row(y)[x0 - 2];
      ring[rn++] = f.row(y)[x1 + 1];
    }
    const auto mid = ring.begin() + long(rn / 2);
    std::nth_element(ring.begin(), mid, ring.begin() + long(rn));
    const float bg = float(*mid);
    for (std::size_t k = 0; k < rn; ++k) ring[k] = std::uint8_t(std::abs(int(ring[k]) - int(bg)));
    std::nth_element(ring.begin(), mid, ring.begin() + long(rn));
    const float sigma = std::max(0.7f, 1.4826f * float(*mid));
    // Normal equations of the amplitudes.
    Eigen::Matrix4f A = Eigen::Matrix4f::Zero();
    Eigen::Vector4f b = Eigen::Vector4f::Zero();
    std::array<std::array<float, 16>, kMaxMembers> gx{}, gy{};
    const int bw = std::min(x1 - x0, 16), bh = std::min(y1 - y0, 16);
    for (int k = 0; k < m; ++k) {
      const PredictedPoint& pp = predictions.points[members[std::size_t(k)]];
      for (int x = 0; x < bw; ++x) {
        const float d = float(x0 + x) - pp.x;
        gx[std::size_t(k)][std::size_t(x)] = std::exp(-d * d * inv2s2);
      }
      for (int y = 0; y < bh; ++y) {
        const float d = float(y0 + y) - pp.y;
        gy[std::size_t(k)][std::size_t(y)] = std::exp(-d * d * inv2s2);
      }
    }
    for (int y = 0; y < bh; ++y) {
      const std::uint8_t* row = f.row(y0 + y) + x0;
      for (int x = 0; x < bw; ++x) {
        std::array<float, kMaxMembers> g{};
        for (int k = 0; k < m; ++k) g[std::size_t(k)] = gx[std::size_t(k)][std::size_t(x)] * gy[std::size_t(k)][std::size_t(y)];
        const float v = float(row[x]) - bg;
        for (int k = 0; k < m; ++k) {
          b[k] += g[std::size_t(k)] * v;
          for (int l = 0; l < m; ++l) A(k, l) += g[std::size_t(k)] * g[std::size_t(l)];
        }
      }
    }
    for (int k = m; k < 4; ++k) A(k, k) = 1;  // unused slots
    const Eigen::Matrix4f inv = A.inverse();
    const Eigen::Vector4f a = inv * b;
    // Positions: one Gauss-Newton step of the same model in amplitude and position
    // (unknowns a_k, a_k dx_k, a_k dy_k), so a centroid pulled by a neighbour's light does
    // not steer the track. Only bright enough spots move, by at most a pixel.
    std::array<float, 12> sol{};
    const PositionFit fit{f, x0, y0, bw, bh, bg, 2.0f * inv2s2};
    std::array<std::array<float, 16>, kMaxMembers>* gxp = &gx;
    std::array<std::array<float, 16>, kMaxMembers>* gyp = &gy;
    std::array<float, kMaxMembers> mx{}, my{};
    for (int k = 0; k < m; ++k) {
      mx[std::size_t(k)] = predictions.points[members[std::size_t(k)]].x;
      my[std::size_t(k)] = predictions.points[members[std::size_t(k)]].y;
    }
    switch (m) {  // fixed sizes: no allocation, and a 3x3 solve for a lone LED
      case 1: fit.solve<1>(*gxp, *gyp, mx, my, sol); break;
      case 2: fit.solve<2>(*gxp, *gyp, mx, my, sol); break;
      case 3: fit.solve<3>(*gxp, *gyp, mx, my, sol); break;
      default: fit.solve<4>(*gxp, *gyp, mx, my, sol); break;
    }
    for (int k = 0; k < m; ++k) {
      const std::uint32_t i = members[std::size_t(k)];
      amp[i] = a[k];
      noise[i] = sigma * std::sqrt(std::max(inv(k, k), 1e-6f));
      px[i] = predictions.points[i].x;
      py[i] = predictions.points[i].y;
      const float ak = sol[3 * k];
      if (ak > 8 * noise[i]) {
        px[i] += std::clamp(sol[3 * k + 1] / ak, -1.0f, 1.0f);
        py[i] += std::clamp(sol[3 * k + 2] / ak, -1.0f, 1.0f);
      }
    }
    for (std::size_t k = 0; k < aliases; ++k) {
      amp[aliased[k]] = amp[alias_of[k]];
      noise[aliased[k]] = noise[alias_of[k]];
      px[aliased[k]] = px[alias_of[k]];
      py[aliased[k]] = py[alias_of[k]];
    }
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    if (!valid[i]) continue;
    Probe& pr = out.probes[out.probe_count++];
    pr.track_id = predictions.points[i].track_id;
    pr.amplitude = amp[i];
    pr.noise = noise[i];
    pr.x = px[i];
    pr.y = py[i];
  }
}

void AdaptiveDetector::process(const FrameView& frame, const Predictions& predictions, DetectedFrame& out) {
  last_rois_ = 0;
  if (mode_ == DetectorMode::kStatic) return;
  const std::size_t n = build_rois(predictions, rois_);
  last_rois_ = std::uint32_t(n);
  if (n == 0) return;  // no feedback: static alone
  adaptive_count_ = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (mode_ == DetectorMode::kLocal) process_local(frame, rois_[i]);
    else process_thesis(frame, rois_[i]);
  }
  // Merge. Thesis (Algorithm 1, line 15): every adaptive point, then each static point
  // farther than static_merge_px from all of them. Ours: a static point that stands for
  // exactly one adaptive point replaces it (its 7x7 centroid is the better one on a resolved
  // spot); one that covers two or more adaptive points was a merged blob and gives way.
  const float m2 = p_.static_merge_px * p_.static_merge_px;
  std::size_t kept = 0;
  std::array<DetectedPoint, kMaxPointsPerFrame> statics;
  std::array<bool, kMaxPointsPerFrame> replaced{};
  for (std::uint32_t s = 0; s < out.count; ++s) {
    int near = 0;
    std::size_t which = 0;
    for (std::size_t a = 0; a < adaptive_count_; ++a) {
      const float dx = out.points[s].x - adaptive_[a].x, dy = out.points[s].y - adaptive_[a].y;
      if (dx * dx + dy * dy <= m2) {
        ++near;
        which = a;
      }
    }
    if (near == 0) statics[kept++] = out.points[s];
    else if (near == 1 && mode_ == DetectorMode::kLocal) {
      statics[kept++] = out.points[s];
      replaced[which] = true;
    }
  }
  out.count = 0;
  for (std::size_t a = 0; a < adaptive_count_ && out.count < kMaxPointsPerFrame; ++a)
    if (!replaced[a]) out.points[out.count++] = adaptive_[a];
  for (std::size_t s = 0; s < kept; ++s) {
    if (out.count < kMaxPointsPerFrame) out.points[out.count++] = statics[s];
    else ++out.truncated;
  }
}

}  // namespace uvdar::pipeline
