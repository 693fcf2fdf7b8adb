#include "pipeline/static_detector.hpp"

#include <algorithm>
#include <cmath>

#include "pipeline/scan_kernel.hpp"

namespace uvdar::pipeline {

std::string validate(const StaticDetectorParams& p) {
  if (p.threshold < 0 || p.threshold > 254) return "threshold must be in 0..254";
  if (p.threshold_diff < 1 || p.threshold_diff > 255) return "threshold_diff must be in 1..255";
  if (p.threshold_sun < 0 || p.threshold_sun > 254) return "threshold_sun must be in 0..254";
  if (p.sun_veto_radius < 0) return "sun_veto_radius must be >= 0";
  if (p.max_points < 1 || p.max_points > kMaxPointsPerFrame)
    return "max_points must be in 1.." + std::to_string(kMaxPointsPerFrame);
  return {};
}

void scan_reference(const FrameView& f, const std::uint8_t* mask, ScanThresholds th,
                    HitList& markers, HitList& sun) {
  HitSink sink{markers.hits.data(), markers.hits.size(), &markers.count, &markers.overflow,
               sun.hits.data(), sun.hits.size(), &sun.count, &sun.overflow};
  for (int y = 3; y < f.height - 3; ++y)
    for (int x = 3; x < f.width - 3; ++x) classify_pixel(f, mask, th, x, y, sink);
}

namespace {

// UVDAR's suppression neighbourhood of a marker hit: the pixels closer than 4 px that the
// row-major scan has not reached yet (this row from the hit's column on, the rows below),
// in row-major order, which is also the order that settles ties for the peak.
constexpr std::size_t kHalfDiscSize = StaticDetector::kHalfDiscPixels;
constexpr std::array<std::array<int, 2>, kHalfDiscSize> make_half_disc() {
  std::array<std::array<int, 2>, kHalfDiscSize> out{};
  std::size_t n = 0;
  for (int dy = 0; dy < 4; ++dy)
    for (int dx = -3; dx <= 3; ++dx)
      if (dx * dx + dy * dy < 16 && (dy > 0 || dx >= 0)) out[n++] = {dx, dy};
  return out;
}
constexpr auto kHalfDisc = make_half_disc();
static_assert(kHalfDisc[kHalfDiscSize - 1][0] == 2 && kHalfDisc[kHalfDiscSize - 1][1] == 3,
              "the half-disc holds exactly kHalfDiscSize offsets");

// Half-width of the centroid window: 5x5, so a neighbour 4 px away barely pulls the centroid.
constexpr int kCentroidHalf = 2;
constexpr int kSunMergeRadius = 20;  // px: UVDAR merges sun hits closer than this to a mean
constexpr std::size_t kMaxSpots = 16384;  // spots (< 65535: marks_ stores index + 1)
constexpr std::size_t kMaxSunClusters = 4096;  // 20 px apart: > 1000 need a > 1 Mpx frame

// The centroid's sums over the window around a peak: weights w = (I - mean of the radius-4
// ring) * ring pixels, clipped at 0 (integers, so the per-pixel loop has no float
// conversion), and w times the offset from the peak.
struct WindowSums {
  std::int64_t w = 0, wx = 0, wy = 0;
};

// Nearly every spot: ring and window inside the frame, every pixel at a fixed offset from the
// peak, unrolled, no bounds tests.
WindowSums window_sums_inside(const std::uint8_t* centre, std::ptrdiff_t stride,
                              const std::array<std::ptrdiff_t, kRing4.size()>& ring_offset) {
  int ring_sum = 0;
#pragma GCC unroll 24
  for (std::size_t k = 0; k < kRing4.size(); ++k) ring_sum += centre[ring_offset[k]];
  constexpr int ring_n = int(kRing4.size());
  int w = 0, wx = 0, wy = 0;  // at most 25 * 255 * 24 * 2: no overflow
#pragma GCC unroll 5
  for (int dy = -kCentroidHalf; dy <= kCentroidHalf; ++dy) {
    const std::uint8_t* row = centre + dy * stride;
#pragma GCC unroll 5
    for (int dx = -kCentroidHalf; dx <= kCentroidHalf; ++dx) {
      const int v = std::max(0, int(row[dx]) * ring_n - ring_sum);
      w += v;
      wx += v * dx;
      wy += v * dy;
    }
  }
  return {w, wx, wy};
}

// A peak near the border: the ring's and the window's pixels outside the frame are left out.
WindowSums window_sums_clipped(const FrameView& f, int px, int py) {
  int ring_sum = 0, ring_n = 0;
  for (const auto& o : kRing4) {
    const int x = px + o[0], y = py + o[1];
    if (x < 0 || y < 0 || x >= f.width || y >= f.height) continue;
    ring_sum += f.row(y)[x];
    ++ring_n;
  }
  WindowSums s;
  for (int y = std::max(0, py - kCentroidHalf); y <= std::min(f.height - 1, py + kCentroidHalf); ++y)
    for (int x = std::max(0, px - kCentroidHalf); x <= std::min(f.width - 1, px + kCentroidHalf); ++x) {
      const int v = std::max(0, int(f.row(y)[x]) * ring_n - ring_sum);
      s.w += v;
      s.wx += v * (x - px);
      s.wy += v * (y - py);
    }
  return s;
}

}  // namespace

StaticDetector::StaticDetector(StaticDetectorParams params, int width, int height,
                               std::vector<std::uint8_t> mask)
    : params_(params),
      width_(width),
      height_(height),
      mask_(std::move(mask)),
      markers_(kMaxSpots),
      // Every pixel may be sun: a capped list would move the clusters' means.
      sun_(std::size_t(std::max(width, 1)) * std::size_t(std::max(height, 1))),
      spots_(kMaxSpots),
      sun_clusters_(kMaxSunClusters),
      marks_(std::size_t(std::max(width, 1)) * std::size_t(std::max(height, 1)), 0),
      th_{std::uint8_t(params.threshold), std::uint8_t(params.threshold_diff),
          std::uint8_t(params.threshold_sun)} {
  for (std::size_t k = 0; k < kHalfDiscSize; ++k)
    mark_offset_[k] = std::ptrdiff_t(kHalfDisc[k][1]) * width_ + kHalfDisc[k][0];
}

void StaticDetector::detect(const FrameView& frame, DetectedFrame& out) {
  markers_.clear();
  sun_.clear();
  if (frame.width == width_ && frame.height == height_)
    scan_simd(frame, mask_.empty() ? nullptr : mask_.data(), th_, markers_, sun_);
  finish(frame, out);
}

void StaticDetector::detect_reference(const FrameView& frame, DetectedFrame& out) {
  markers_.clear();
  sun_.clear();
  if (frame.width == width_ && frame.height == height_)
    scan_reference(frame, mask_.empty() ? nullptr : mask_.data(), th_, markers_, sun_);
  finish(frame, out);
}

// UVDAR's non-maximum suppression, replayed over the hit list (row-major, as UVDAR visits
// pixels): a hit already marked joins the spot that marked it; any other hit marks its
// half-disc's unmarked pixels and becomes a spot at the brightest of them. A mark only ever
// lands after the hit that sets it, so replaying is the same as UVDAR's single pass.
// Both scans test only pixels in [3, width-4] x [3, height-4], so a hit's half-disc
// (dx -3..3, dy 0..3) always lies inside the frame: the loop takes its 23 pixels and marks at
// fixed offsets, with no bounds test (this and the centroid were a third of the detector's
// time on a dark frame when they tested every pixel's bounds).
std::size_t StaticDetector::suppress(const FrameView& f) {
  std::array<std::ptrdiff_t, kHalfDiscSize> pixel_offset{};
  for (std::size_t k = 0; k < kHalfDiscSize; ++k)
    pixel_offset[k] = std::ptrdiff_t(kHalfDisc[k][1]) * f.stride + kHalfDisc[k][0];
  std::size_t n = 0;
  for (std::size_t i = 0; i < markers_.count; ++i) {
    const Hit h = markers_.hits[i];
    std::uint16_t* const mark0 = marks_.data() + std::size_t(h.y) * std::size_t(width_) + h.x;
    if (*mark0 != 0) {
      Spot& s = spots_[*mark0 - 1u];
      if (s.pixels < 0xffff) ++s.pixels;
      continue;
    }
    if (n == spots_.size()) break;  // more spots than any frame UVDAR would publish
    const std::uint8_t* const pixel0 = f.row(h.y) + h.x;
    const auto mark = std::uint16_t(n + 1);
    std::uint8_t peak = 0;
    std::size_t best = 0;
    // Branch-free: whether a pixel is already marked, and whether it is the brightest so
    // far, follow no pattern a predictor could learn.
#pragma GCC unroll 23
    for (std::size_t k = 0; k < kHalfDiscSize; ++k) {
      std::uint16_t& m = mark0[mark_offset_[k]];
      const bool unmarked = m == 0;
      const std::uint8_t v = unmarked ? pixel0[pixel_offset[k]] : std::uint8_t{0};
      best = v > peak ? k : best;
      peak = std::max(peak, v);
      m = unmarked ? mark : m;
    }
    // The hit itself (offset 0, never marked before) is brighter than T, so a peak exists.
    spots_[n++] = {h.x, h.y, h.x + kHalfDisc[best][0], h.y + kHalfDisc[best][1], peak, 1};
  }
  return n;
}

// UVDAR's sun clusters: each unmarked sun hit, in row-major order, joins the first cluster
// (in order of creation) whose integer mean is closer than 20 px, else starts one.
std::size_t StaticDetector::cluster_sun() {
  constexpr int r2 = kSunMergeRadius * kSunMergeRadius;
  std::size_t n = 0, first_live = 0;
  for (std::size_t i = 0; i < sun_.count; ++i) {
    const Hit h = sun_.hits[i];
    if (marks_[std::size_t(h.y) * std::size_t(width_) + h.x] != 0) continue;
    // Hits come row by row and an unmatched cluster does not move, so a leading cluster
    // whose mean is 20 rows up can match no later hit; skipping it changes no choice.
    while (first_live < n && sun_clusters_[first_live].mean_y() + kSunMergeRadius <= h.y) ++first_live;
    std::size_t j = first_live;
    for (; j < n; ++j) {
      const int dx = h.x - sun_clusters_[j].mean_x(), dy = h.y - sun_clusters_[j].mean_y();
      if (dx * dx + dy * dy < r2) break;
    }
    if (j < n) {
      SunCluster& c = sun_clusters_[j];
      c.sum_x += h.x;
      c.sum_y += h.y;
      ++c.n;
    } else if (n < sun_clusters_.size()) {
      sun_clusters_[n++] = {h.x, h.y, 1};
    }
  }
  return n;
}

void StaticDetector::clear_marks(std::size_t n_spots) {
  for (std::size_t i = 0; i < n_spots; ++i) {
    std::uint16_t* const mark0 =
        marks_.data() + std::size_t(spots_[i].oy) * std::size_t(width_) + std::size_t(spots_[i].ox);
#pragma GCC unroll 23
    for (std::size_t k = 0; k < kHalfDiscSize; ++k) mark0[mark_offset_[k]] = 0;
  }
}

void StaticDetector::finish(const FrameView& f, DetectedFrame& out) {
  std::size_t n_markers = suppress(f);
  const std::size_t n_sun = cluster_sun();
  clear_marks(n_markers);
  out.sun_clusters = std::uint32_t(n_sun);
  out.vetoed = 0;

  // Sun veto (UVDAR: distance < 25 px from a cluster's final integer mean), in place, order
  // kept.
  if (n_sun > 0) {
    const double v2 = double(params_.sun_veto_radius) * double(params_.sun_veto_radius);
    std::size_t kept = 0;
    for (std::size_t i = 0; i < n_markers; ++i) {
      const Spot& m = spots_[i];
      bool near = false;
      for (std::size_t s = 0; s < n_sun && !near; ++s) {
        const int dx = m.px - sun_clusters_[s].mean_x(), dy = m.py - sun_clusters_[s].mean_y();
        near = double(dx * dx + dy * dy) < v2;
      }
      if (near) ++out.vetoed;
      else spots_[kept++] = m;
    }
    n_markers = kept;
  }

  // Keep the strongest max_points; ties broken by position so the result is deterministic
  // (std::sort, unlike stable_sort, never allocates).
  out.truncated = 0;
  if (n_markers > params_.max_points) {
    std::sort(spots_.begin(), spots_.begin() + long(n_markers),
              [](const Spot& a, const Spot& b) {
                if (a.peak != b.peak) return a.peak > b.peak;
                return a.py != b.py ? a.py < b.py : a.px < b.px;
              });
    out.truncated = std::uint32_t(n_markers - params_.max_points);
    n_markers = params_.max_points;
  }

  // Intensity-weighted centroid over a 5x5 window, above the mean of the radius-4 ring.
  std::array<std::ptrdiff_t, kRing4.size()> ring_offset{};
  for (std::size_t k = 0; k < kRing4.size(); ++k)
    ring_offset[k] = std::ptrdiff_t(kRing4[k][1]) * f.stride + kRing4[k][0];
  out.count = 0;
  for (std::size_t i = 0; i < n_markers; ++i) {
    const Spot& c = spots_[i];
    DetectedPoint& p = out.points[out.count++];
    p.peak = c.peak;
    p.pixels = c.pixels;
    p.x = float(c.px);
    p.y = float(c.py);
    if (!params_.sub_pixel) continue;
    const bool ring_inside = c.px >= 4 && c.py >= 4 && c.px < f.width - 4 && c.py < f.height - 4;
    const WindowSums s = ring_inside ? window_sums_inside(f.row(c.py) + c.px, f.stride, ring_offset)
                                     : window_sums_clipped(f, c.px, c.py);
    if (s.w > 0) {
      // The same integers (and so the same floats) as summing w * x over the window.
      p.x = float(double(std::int64_t(s.w) * c.px + s.wx) / double(s.w));
      p.y = float(double(std::int64_t(s.w) * c.py + s.wy) / double(s.w));
    }
  }
}

}  // namespace uvdar::pipeline
