#pragma once
// UVDAR's static ("FAST-like") bright-spot test, as its reference documents it, made sharper:
// a pixel brighter than T whose radius-3 Bresenham ring (16 px), or failing that its radius-4
// ring (24 px), is everywhere at least T_diff darker is a marker hit; a pixel brighter than
// T_sun with no ring pixel T_diff darker is a sun hit, and markers within the veto radius of
// a sun cluster are dropped. Hits within the cluster radius form one spot, whose position is
// an intensity-weighted sub-pixel centroid. Unlike UVDAR, a frame with many spots is not
// thrown away: the strongest max_points are kept and the rest counted.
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
  float sun_veto_radius = 25;  // px
  float cluster_radius = 5;    // px: hits closer than this to a spot's peak join it
  std::uint32_t max_points = 128;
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

// The ring offsets, shared by the scalar reference and the SIMD scan.
extern const std::array<std::array<int, 2>, 16> kRing3;
extern const std::array<std::array<int, 2>, 24> kRing4;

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

 private:
  void finish(const FrameView& frame, DetectedFrame& out);
  struct Cluster {
    int px, py;           // peak pixel
    std::uint16_t peak;
    std::uint16_t pixels;
  };
  std::size_t cluster(const FrameView& f, const HitList& hits, std::vector<Cluster>& out,
                      std::size_t capacity) const;

  StaticDetectorParams params_;
  int width_, height_;
  std::vector<std::uint8_t> mask_;
  HitList markers_, sun_;
  std::vector<Cluster> marker_clusters_, sun_clusters_;
  ScanThresholds th_;
};

}  // namespace uvdar::pipeline
