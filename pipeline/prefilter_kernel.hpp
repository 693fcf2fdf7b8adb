#pragma once
// The full-frame passes of local mode's matched-filter detector (matched_filter_detector.hpp),
// written once as a template over the vector width and included by one translation unit
// per ISA (prefilter_sse2.cpp, prefilter_avx2.cpp, each compiled with its own flags), as
// scan_kernel.hpp is for the static scan. Internal linkage on purpose: an inline function
// compiled with -mavx2 must never be picked by the linker for the SSE2 path.
//
// Hand-written SIMD because these are the only passes over every pixel that local mode adds
// and the cost target leaves them about one memcpy of the frame: no library primitive does
// "3x3 binomial, compare with a per-tile threshold, report the lanes above" without writing
// the filtered frame out, and OpenCV's filter2D alone costs several memcpys at 752x480.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "pipeline/frame.hpp"
#include "pipeline/prefilter.hpp"

namespace uvdar::pipeline {
namespace {

// Ops: a vector of Ops::kLanes bytes with load, splat, avg_u8 (rounding up), subs_u8,
// adds_u8, min_u8, or_, any_nonzero, movemask_nonzero (a bit per lane that is non-zero),
// sad_sum (adds the sum of all bytes of a vector to a 64-bit accumulator vector) and
// sad_total (the accumulator's total).

// Per tile and sampled row: sums of |horizontal difference|, |vertical difference| (each
// clipped at the tile's diff_clip) and of the level (clipped at level_clip). Rows y with
// y % kTileH == 2 and 10 (an eighth of the rows: the statistics are averaged over frames).
template <typename Ops>
void tile_sums(const FrameView& f, const TileClip* clip, int tiles_x, TileSums* sums) {
  using V = typename Ops::V;
  constexpr int kLanes = Ops::kLanes;
  static_assert(kTileW % kLanes == 0);
  const int tiles_y = (f.height + kTileH - 1) / kTileH;
  for (int i = 0; i < tiles_x * tiles_y; ++i) sums[i] = {};
  for (int y = 2; y + 1 < f.height; y += kTileH / 2) {
    const int ty = y / kTileH;
    const std::uint8_t* row = f.row(y);
    const std::uint8_t* below = f.row(y + 1);
    for (int tx = 0; tx < tiles_x; ++tx) {
      const TileClip& c = clip[ty * tiles_x + tx];
      TileSums& s = sums[ty * tiles_x + tx];
      const int x0 = tx * kTileW;
      const int x_end = std::min(x0 + kTileW, f.width - 1);  // x + 1 must exist
      int x = x0;
      if (x0 + kTileW <= f.width - 1) {
        const V dclip = Ops::splat(c.diff_clip), lclip = Ops::splat(c.level_clip);
        typename Ops::Acc dacc = Ops::acc_zero(), lacc = Ops::acc_zero();
        for (; x < x0 + kTileW; x += kLanes) {
          const V a = Ops::load(row + x), r = Ops::load(row + x + 1), b = Ops::load(below + x);
          const V dh = Ops::or_(Ops::subs_u8(a, r), Ops::subs_u8(r, a));
          const V dv = Ops::or_(Ops::subs_u8(a, b), Ops::subs_u8(b, a));
          dacc = Ops::sad_sum(dacc, Ops::min_u8(dh, dclip));
          dacc = Ops::sad_sum(dacc, Ops::min_u8(dv, dclip));
          lacc = Ops::sad_sum(lacc, Ops::min_u8(a, lclip));
        }
        s.diff_sum += std::uint32_t(Ops::sad_total(dacc));
        s.level_sum += std::uint32_t(Ops::sad_total(lacc));
        s.diff_n += 2 * kTileW;
        s.level_n += kTileW;
        continue;
      }
      for (; x < x_end; ++x) {  // the frame's last, partial tile column
        const int a = row[x];
        s.diff_sum += std::uint32_t(std::min(std::abs(a - int(row[x + 1])), int(c.diff_clip)));
        s.diff_sum += std::uint32_t(std::min(std::abs(a - int(below[x])), int(c.diff_clip)));
        s.level_sum += std::uint32_t(std::min(a, int(c.level_clip)));
        s.diff_n += 2;
        s.level_n += 1;
      }
    }
  }
}

// The pre-filter. Per centre pixel (x, y) with kBorder <= x < width - kBorder (same for y):
//   h(row)  = avg(avg(p[x-1], p[x+1]), p[x])     horizontal [1 2 1] / 4 (rounded up twice)
//   h'      = (h - offset) << shift               saturating: background sits low, LEDs saturate
//   b       = avg(avg(h'[y-1], h'[y+1]), h'[y])   vertical [1 2 1] / 4
// and the pixel is a candidate when b > threshold, all three per tile (PrefilterTile). The
// offset and shift keep the 8-bit arithmetic from quantising the noise away on a dark
// frame (sigma ~1 DN): the filtered background is represented at 2^shift steps per DN.
// The rows above and below are computed with the centre row's tile, so a tile boundary
// never mixes two offsets in one sum. Processes column strips of kLanes, top to bottom,
// keeping the three h' rows in registers.
// One strip's rows [y0, y1) of one tile, the scale fixed at compile time (the row loop is
// the hot loop: no per-row branch on the tile's parameters).
template <typename Ops, int kShift>
void prefilter_rows(const FrameView& f, int xb, int y0, int y1, std::uint8_t offset, std::uint8_t threshold,
                    std::uint32_t lanes, CandidateList& out) {
  using V = typename Ops::V;
  const V off = Ops::splat(offset), thr = Ops::splat(threshold);
  const auto hrow = [&](int y) {
    const std::uint8_t* r = f.row(y) + xb;
    V v = Ops::subs_u8(Ops::avg_u8(Ops::avg_u8(Ops::load(r - 1), Ops::load(r + 1)), Ops::load(r)), off);
    for (int k = 0; k < kShift; ++k) v = Ops::adds_u8(v, v);
    return v;
  };
  V hm = hrow(y0 - 1), h0 = hrow(y0);
  for (int y = y0; y < y1; ++y) {
    const V hp = hrow(y + 1);
    const V above = Ops::subs_u8(Ops::avg_u8(Ops::avg_u8(hm, hp), h0), thr);
    if (Ops::any_nonzero(above)) {
      for (std::uint32_t bits = Ops::movemask_nonzero(above) & lanes; bits; bits &= bits - 1)
        out.add(xb + __builtin_ctz(bits), y);
    }
    hm = h0;
    h0 = hp;
  }
}

template <typename Ops>
void prefilter(const FrameView& f, const PrefilterTile* tiles, int tiles_x, CandidateList& out) {
  constexpr int kLanes = Ops::kLanes;
  const int w = f.width, h = f.height;
  if (w < kLanes + 2 || h < 2 * kBorder + 1 || w < 2 * kBorder + 1) return;
  for (int tx = 0; tx < tiles_x; ++tx)
    for (int blk = 0; blk < kTileW / kLanes; ++blk) {
      const int xs = tx * kTileW + blk * kLanes;
      const int lo = std::max(xs, kBorder), hi = std::min(xs + kLanes, w - kBorder);
      if (lo >= hi) continue;
      const int xb = std::clamp(xs, 1, w - 1 - kLanes);  // loads stay inside the row
      std::uint32_t lanes = 0;
      for (int i = 0; i < kLanes; ++i)
        if (xb + i >= lo && xb + i < hi) lanes |= 1u << i;
      for (int ty = kBorder / kTileH; ty * kTileH < h - kBorder; ++ty) {
        const PrefilterTile& t = tiles[ty * tiles_x + tx];
        if (t.threshold == 255) continue;  // a tile too noisy to test
        const int y0 = std::max(kBorder, ty * kTileH), y1 = std::min(h - kBorder, (ty + 1) * kTileH);
        switch (t.shift) {
          case 0: prefilter_rows<Ops, 0>(f, xb, y0, y1, t.offset, t.threshold, lanes, out); break;
          case 1: prefilter_rows<Ops, 1>(f, xb, y0, y1, t.offset, t.threshold, lanes, out); break;
          default: prefilter_rows<Ops, 2>(f, xb, y0, y1, t.offset, t.threshold, lanes, out); break;
        }
      }
    }
}

}  // namespace
}  // namespace uvdar::pipeline
