#pragma once
// The types and SIMD entry points of local mode's full-frame passes (prefilter_kernel.hpp
// holds the code; matched_filter_detector.hpp says what they are for).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pipeline/frame.hpp"

namespace uvdar::pipeline {

// Noise and background are measured per tile of kTileW x kTileH pixels. kTileW is a
// multiple of every vector width (a strip of the pre-filter never straddles two tiles).
inline constexpr int kTileW = 32;
inline constexpr int kTileH = 16;
// Candidate centres keep this far from the border: the background ring (Chebyshev distance
// 3 and 4) and the neighbours' 3x3 sums must fit.
inline constexpr int kBorder = 5;

struct TileClip {
  std::uint8_t diff_clip = 255;   // |neighbour difference| counted at most this much
  std::uint8_t level_clip = 255;  // a pixel's level counted at most this much
};
struct TileSums {
  std::uint32_t diff_sum = 0, diff_n = 0;
  std::uint32_t level_sum = 0, level_n = 0;
};
struct PrefilterTile {
  std::uint8_t offset = 0;      // subtracted before scaling (the tile's background, less a margin)
  std::uint8_t shift = 0;       // scale 2^shift per DN
  std::uint8_t threshold = 255; // a filtered value above this is a candidate; 255 = none
};

// Pixels the pre-filter passed, in its scan order; fixed capacity, counted beyond it.
struct CandidateList {
  struct Pixel {
    std::uint16_t x, y;
  };
  explicit CandidateList(std::size_t capacity) : pixels(capacity) {}
  std::vector<Pixel> pixels;  // sized once at construction
  std::size_t count = 0;
  std::size_t overflow = 0;
  void clear() { count = overflow = 0; }
  void add(int x, int y) {
    if (count < pixels.size()) pixels[count++] = {std::uint16_t(x), std::uint16_t(y)};
    else ++overflow;
  }
};

// AVX2 where the CPU has it (simd_level() == "avx2"), else SSE2; a scalar build elsewhere.
void tile_sums_simd(const FrameView& f, const TileClip* clip, int tiles_x, TileSums* sums);
void prefilter_simd(const FrameView& f, const PrefilterTile* tiles, int tiles_x, CandidateList& out);
#if defined(__x86_64__)
void tile_sums_sse2(const FrameView& f, const TileClip* clip, int tiles_x, TileSums* sums);
void tile_sums_avx2(const FrameView& f, const TileClip* clip, int tiles_x, TileSums* sums);
void prefilter_sse2(const FrameView& f, const PrefilterTile* tiles, int tiles_x, CandidateList& out);
void prefilter_avx2(const FrameView& f, const PrefilterTile* tiles, int tiles_x, CandidateList& out);
#endif

}  // namespace uvdar::pipeline
