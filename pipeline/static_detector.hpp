#pragma once
// UVDAR's static ("FAST-like") detector, its CPU version (uv_led_detect_fast_cpu) restated
// point for point; docs/architecture.md ("Static mode") lists where we deliberately differ.
// Only a pixel brighter than T is tested. It is a marker hit if its radius-3 Bresenham ring
// (16 px), or failing that its radius-4 ring (24 px), is everywhere at least T_diff darker; a
// ring crossing the border rejects. It is a sun hit if it is brighter than T_sun too, is no
// marker, and no pixel of either ring is T_diff darker (so the radius-4 ring must fit).
// Pixels are visited row-major and a marker hit suppresses the rest of its neighbourhood: it
// marks the half-disc below it (distance < 4, this row from its own column on, the three rows
// below) and becomes one point at the brightest pixel of that half-disc not already marked;
// marked pixels are not tested again, for markers or for sun. Sun hits are merged greedily
// (first cluster whose integer mean is closer than 20 px), and a point closer than the veto
// radius (25 px) to a sun cluster's integer mean is dropped.
// Deliberate differences, neither of which changes which points come out: a point's position
// is a sub-pixel centroid around its peak, not the peak pixel; and a frame with more than
// max_points points keeps its strongest max_points and counts the rest, where UVDAR drops a
// frame of more than 100 points altogether.
//
// Thread-bound: one detector per camera, used by that camera's detector thread.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/detections.hpp"
#include "pipeline/frame.hpp"

namespace uvdar::pipeline {

struct StaticDetectorParams {
  int threshold = 50;          // T: every real-world UVDAR launch uses 50
  int threshold_diff = 25;     // T_diff: ring must be this much darker (UVDAR: T/2)
  int threshold_sun = 150;     // T_sun
  float sun_veto_radius = 25;  // px: points closer than this to a sun cluster are dropped
  // Not used by the static detector: UVDAR's suppression neighbourhood is fixed (the
  // half-disc of distance < 4 below a hit). Kept so existing configs stay valid.
  std::uint32_t max_points = 128;
  // true: a point's position is the intensity-weighted centroid around its peak (ours);
  // false: the peak pixel itself, exactly what UVDAR reports.
  bool sub_pixel = true;
};
// Returns an empty string when valid, else what is wrong.
std::string validate(const StaticDetectorParams& p);

struct Hit {
  std::uint16_t x, y;
};

// Row-major hit list with a fixed capacity; the scan stops adding (and counts) when full.
struct HitList {
  explicit HitList(std::size_t capacity) : hits(capacity) {}
  std::vector<Hit> hits;  // sized once at construction
  std::size_t count = 0;
  std::size_t overflow = 0;
  void clear() { count = overflow = 0; }
  void add(int x, int y) {
    if (count < hits.size()) hits[count++] = {std::uint16_t(x), std::uint16_t(y)};
    else ++overflow;
  }
};

struct ScanThresholds {
  std::uint8_t t, t_diff, t_sun;
};

// The ring offsets {dx, dy}, shared by the scalar reference and the SIMD scan; constexpr so
// the vector scan's unrolled ring tests load at constant offsets.
// Bresenham circle of radius 3, cardinal points first (the SIMD scan exits early after them).
inline constexpr std::array<std::array<int, 2>, 16> kRing3 = {{
    {0, -3}, {3, 0}, {0, 3}, {-3, 0}, {1, -3}, {2, -2}, {3, -1}, {3, 1},
    {2, 2}, {1, 3}, {-1, 3}, {-2, 2}, {-3, 1}, {-3, -1}, {-2, -2}, {-1, -3},
}};
inline constexpr std::array<std::array<int, 2>, 24> kRing4 = {{
    {0, -4}, {0, 4}, {-4, 0}, {4, 0}, {3, 3}, {3, -3}, {-3, 3}, {-3, -3},
    {1, 4}, {1, -4}, {-1, 4}, {-1, -4}, {4, 1}, {4, -1}, {-4, 1}, {-4, -1},
    {2, 4}, {2, -4}, {-2, 4}, {-2, -4}, {4, 2}, {4, -2}, {-4, 2}, {-4, -2},
}};

// Scalar reference scan: the definition of a hit.
void scan_reference(const FrameView& f, const std::uint8_t* mask, ScanThresholds th,
                    HitList& markers, HitList& sun);
// Vectorised skip-scan (AVX2, else SSE2, picked at run time); identical output.
void scan_simd(const FrameView& f, const std::uint8_t* mask, ScanThresholds th, HitList& markers,
               HitList& sun);
// Which scan scan_simd() runs on this CPU: "avx2", "sse2" or "scalar".
const char* simd_level();
#if defined(__x86_64__)
// The two instances, callable directly so tests check both against the reference
// (scan_avx2 only where simd_level() says "avx2").
void scan_sse2(const FrameView& f, const std::uint8_t* mask, ScanThresholds th, HitList& markers, HitList& sun);
void scan_avx2(const FrameView& f, const std::uint8_t* mask, ScanThresholds th, HitList& markers, HitList& sun);
#endif

class StaticDetector {
 public:
  // `mask` (optional, width*height bytes, 0 = ignore) is copied once.
  StaticDetector(StaticDetectorParams params, int width, int height,
                 std::vector<std::uint8_t> mask = {});

  void detect(const FrameView& frame, DetectedFrame& out);            // SIMD scan
  void detect_reference(const FrameView& frame, DetectedFrame& out);  // scalar scan

  [[nodiscard]] const StaticDetectorParams& params() const { return params_; }

  // UVDAR's suppression neighbourhood of a marker hit: the pixels closer than 4 px that the
  // row-major scan has not reached yet.
  static constexpr std::size_t kHalfDiscPixels = 23;

 private:
  void finish(const FrameView& frame, DetectedFrame& out);
  struct Spot {
    int ox, oy;            // the marker hit that made it (its half-disc is marked)
    int px, py;            // peak pixel: the point UVDAR reports
    std::uint16_t peak;
    std::uint16_t pixels;  // marker hits it stands for
  };
  struct SunCluster {
    std::int64_t sum_x, sum_y, n;
    [[nodiscard]] int mean_x() const { return int(sum_x / n); }  // UVDAR: integer means
    [[nodiscard]] int mean_y() const { return int(sum_y / n); }
  };
  std::size_t suppress(const FrameView& f);
  std::size_t cluster_sun();
  void clear_marks(std::size_t n_spots);

  StaticDetectorParams params_;
  int width_, height_;
  std::vector<std::uint8_t> mask_;
  HitList markers_, sun_;
  std::vector<Spot> spots_;
  std::vector<SunCluster> sun_clusters_;
  // Per pixel: 0, or 1 + the index of the spot whose half-disc covers it. Cleared after
  // each frame by walking the spots, so the whole image is never swept.
  std::vector<std::uint16_t> marks_;
  // marks_ offsets of the half-disc's pixels from its hit (dy * width + dx).
  std::array<std::ptrdiff_t, kHalfDiscPixels> mark_offset_{};
  ScanThresholds th_;
};

}  // namespace uvdar::pipeline
