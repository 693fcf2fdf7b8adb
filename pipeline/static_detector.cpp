#include "pipeline/static_detector.hpp"

#include <algorithm>
#include <cmath>

#include "pipeline/scan_kernel.hpp"

namespace uvdar::pipeline {

// Bresenham circle of radius 3, cardinal points first (the SIMD scan exits early after them).
const std::array<std::array<int, 2>, 16> kRing3 = {{
    {0, -3}, {3, 0}, {0, 3}, {-3, 0}, {1, -3}, {2, -2}, {3, -1}, {3, 1},
    {2, 2}, {1, 3}, {-1, 3}, {-2, 2}, {-3, 1}, {-3, -1}, {-2, -2}, {-1, -3},
}};
const std::array<std::array<int, 2>, 24> kRing4 = {{
    {0, -4}, {0, 4}, {-4, 0}, {4, 0}, {3, 3}, {3, -3}, {-3, 3}, {-3, -3},
    {1, 4}, {1, -4}, {-1, 4}, {-1, -4}, {4, 1}, {4, -1}, {-4, 1}, {-4, -1},
    {2, 4}, {2, -4}, {-2, 4}, {-2, -4}, {4, 2}, {4, -2}, {-4, 2}, {-4, -2},
}};

std::string validate(const StaticDetectorParams& p) {
  if (p.threshold < 0 || p.threshold > 254) return "threshold must be in 0..254";
  if (p.threshold_diff < 1 || p.threshold_diff > 255) return "threshold_diff must be in 1..255";
  if (p.threshold_sun < 0 || p.threshold_sun > 254) return "threshold_sun must be in 0..254";
  if (p.sun_veto_radius < 0) return "sun_veto_radius must be >= 0";
  if (p.cluster_radius < 1) return "cluster_radius must be >= 1";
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

StaticDetector::StaticDetector(StaticDetectorParams params, int width, int height,
                               std::vector<std::uint8_t> mask)
    : params_(params),
      width_(width),
      height_(height),
      mask_(std::move(mask)),
      markers_(16384),
      sun_(65536),
      marker_clusters_(4096),
      sun_clusters_(4096),
      th_{std::uint8_t(params.threshold), std::uint8_t(params.threshold_diff),
          std::uint8_t(params.threshold_sun)} {}

void StaticDetector::detect(const FrameView& frame, DetectedFrame& out) {
  markers_.clear();
  sun_.clear();
  scan_simd(frame, mask_.empty() ? nullptr : mask_.data(), th_, markers_, sun_);
  finish(frame, out);
}

void StaticDetector::detect_reference(const FrameView& frame, DetectedFrame& out) {
  markers_.clear();
  sun_.clear();
  scan_reference(frame, mask_.empty() ? nullptr : mask_.data(), th_, markers_, sun_);
  finish(frame, out);
}

std::size_t StaticDetector::cluster(const FrameView& f, const HitList& hits,
                                    std::vector<Cluster>& out, std::size_t capacity) const {
  const int r2 = int(params_.cluster_radius * params_.cluster_radius);
  std::size_t n = 0;
  for (std::size_t i = 0; i < hits.count; ++i) {
    const Hit h = hits.hits[i];
    const std::uint16_t v = f.row(h.y)[h.x];
    std::size_t j = 0;
    // Hits arrive row-major, so the matching cluster is almost always among the newest.
    for (j = n; j-- > 0;) {
      const int dx = out[j].px - h.x, dy = out[j].py - h.y;
      if (dx * dx + dy * dy <= r2) break;
    }
    if (j < n) {
      Cluster& c = out[j];
      ++c.pixels;
      if (v > c.peak) { c.peak = v; c.px = h.x; c.py = h.y; }
    } else if (n < capacity) {
      out[n++] = {h.x, h.y, v, 1};
    }
  }
  return n;
}

void StaticDetector::finish(const FrameView& f, DetectedFrame& out) {
  std::size_t n_markers = cluster(f, markers_, marker_clusters_, marker_clusters_.size());
  const std::size_t n_sun = cluster(f, sun_, sun_clusters_, sun_clusters_.size());
  out.sun_clusters = std::uint32_t(n_sun);
  out.vetoed = 0;

  // Sun veto: drop markers near any sun cluster (in place, order kept).
  if (n_sun > 0) {
    const float v2 = params_.sun_veto_radius * params_.sun_veto_radius;
    std::size_t kept = 0;
    for (std::size_t i = 0; i < n_markers; ++i) {
      const Cluster& m = marker_clusters_[i];
      bool near = false;
      for (std::size_t s = 0; s < n_sun && !near; ++s) {
        const float dx = float(m.px - sun_clusters_[s].px), dy = float(m.py - sun_clusters_[s].py);
        near = dx * dx + dy * dy <= v2;
      }
      if (near) ++out.vetoed;
      else marker_clusters_[kept++] = m;
    }
    n_markers = kept;
  }

  // Keep the strongest max_points; ties broken by position so the result is deterministic
  // (std::sort, unlike stable_sort, never allocates).
  out.truncated = 0;
  if (n_markers > params_.max_points) {
    std::sort(marker_clusters_.begin(), marker_clusters_.begin() + long(n_markers),
              [](const Cluster& a, const Cluster& b) {
                if (a.peak != b.peak) return a.peak > b.peak;
                return a.py != b.py ? a.py < b.py : a.px < b.px;
              });
    out.truncated = std::uint32_t(n_markers - params_.max_points);
    n_markers = params_.max_points;
  }

  // Intensity-weighted centroid over a 7x7 window, above the mean of the radius-4 ring.
  out.count = 0;
  for (std::size_t i = 0; i < n_markers; ++i) {
    const Cluster& c = marker_clusters_[i];
    int ring_sum = 0, ring_n = 0;
    for (const auto& o : kRing4) {
      const int x = c.px + o[0], y = c.py + o[1];
      if (x < 0 || y < 0 || x >= f.width || y >= f.height) continue;
      ring_sum += f.row(y)[x];
      ++ring_n;
    }
    // Integer weights (I - bg) * ring_n, so the per-pixel loop has no float conversion.
    std::int64_t sw = 0, sx = 0, sy = 0;
    for (int y = std::max(0, c.py - 3); y <= std::min(f.height - 1, c.py + 3); ++y) {
      const std::uint8_t* row = f.row(y);
      for (int x = std::max(0, c.px - 3); x <= std::min(f.width - 1, c.px + 3); ++x) {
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
