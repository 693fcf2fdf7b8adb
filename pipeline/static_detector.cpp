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
constexpr std::size_t kHalfDiscSize = 23;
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
          std::uint8_t(params.threshold_sun)} {}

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
std::size_t StaticDetector::suppress(const FrameView& f) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < markers_.count; ++i) {
    const Hit h = markers_.hits[i];
    const std::uint16_t mark = marks_[std::size_t(h.y) * std::size_t(width_) + h.x];
    if (mark != 0) {
      Spot& s = spots_[mark - 1u];
      if (s.pixels < 0xffff) ++s.pixels;
      continue;
    }
    if (n == spots_.size()) break;  // more spots than any frame UVDAR would publish
    Spot s{h.x, h.y, h.x, h.y, 0, 1};
    for (const auto& o : kHalfDisc) {
      const int x = h.x + o[0], y = h.y + o[1];
      if (x < 0 || x >= f.width || y >= f.height) continue;
      std::uint16_t& m = marks_[std::size_t(y) * std::size_t(width_) + x];
      if (m != 0) continue;
      const std::uint8_t v = f.row(y)[x];
      if (v > s.peak) {
        s.peak = v;
        s.px = x;
        s.py = y;
      }
      m = std::uint16_t(n + 1);
    }
    spots_[n++] = s;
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
  for (std::size_t i = 0; i < n_spots; ++i)
    for (const auto& o : kHalfDisc) {
      const int x = spots_[i].ox + o[0], y = spots_[i].oy + o[1];
      if (x >= 0 && x < width_ && y < height_) marks_[std::size_t(y) * std::size_t(width_) + x] = 0;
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

  // Intensity-weighted centroid over a 7x7 window, above the mean of the radius-4 ring.
  out.count = 0;
  for (std::size_t i = 0; i < n_markers; ++i) {
    const Spot& c = spots_[i];
    if (!params_.sub_pixel) {
      out.points[out.count++] = {float(c.px), float(c.py), c.peak, c.pixels};
      continue;
    }
    int ring_sum = 0, ring_n = 0;
    for (const auto& o : kRing4) {
      const int x = c.px + o[0], y = c.py + o[1];
      if (x < 0 || y < 0 || x >= f.width || y >= f.height) continue;
      ring_sum += f.row(y)[x];
      ++ring_n;
    }
    // Integer weights (I - bg) * ring_n, so the per-pixel loop has no float conversion.
    std::int64_t sw = 0, sx = 0, sy = 0;
    for (int y = std::max(0, c.py - kCentroidHalf); y <= std::min(f.height - 1, c.py + kCentroidHalf); ++y) {
      const std::uint8_t* row = f.row(y);
      for (int x = std::max(0, c.px - kCentroidHalf); x <= std::min(f.width - 1, c.px + kCentroidHalf); ++x) {
        const int w = int(row[x]) * ring_n - ring_sum;
        if (w <= 0) continue;
        sw += w;
        sx += std::int64_t(w) * x;
        sy += std::int64_t(w) * y;
      }
    }
    DetectedPoint& p = out.points[out.count++];
    p.x = sw > 0 ? float(double(sx) / double(sw)) : float(c.px);
    p.y = sw > 0 ? float(double(sy) / double(sw)) : float(c.py);
    p.peak = c.peak;
    p.pixels = c.pixels;
  }
}

}  // namespace uvdar::pipeline
