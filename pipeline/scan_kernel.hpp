#pragma once
// The per-pixel hit test and the vectorised row scan, written once as a template over the
// vector width and included by each ISA-specific translation unit (compiled with its own
// -m flags). Everything here has internal linkage on purpose: an inline function compiled
// with -mavx2 must never be picked by the linker for the SSE2 path.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "pipeline/frame.hpp"
#include "pipeline/static_detector.hpp"

namespace uvdar::pipeline {
namespace {

struct HitSink {
  Hit* markers;
  std::size_t marker_capacity;
  std::size_t* marker_count;
  std::size_t* marker_overflow;
  Hit* sun;
  std::size_t sun_capacity;
  std::size_t* sun_count;
  std::size_t* sun_overflow;

  void marker(int x, int y) const {
    if (*marker_count < marker_capacity) markers[(*marker_count)++] = {std::uint16_t(x), std::uint16_t(y)};
    else ++*marker_overflow;
  }
  void sun_point(int x, int y) const {
    if (*sun_count < sun_capacity) sun[(*sun_count)++] = {std::uint16_t(x), std::uint16_t(y)};
    else ++*sun_overflow;
  }
};

// The definition of a hit (the scalar reference), UVDAR's CPU test restated. Only a pixel
// brighter than T is tested at all, so a sun point must exceed T as well as T_sun. Marker: every
// radius-3 ring pixel at least T_diff darker, failing that every radius-4 ring pixel. Sun point:
// brighter than T_sun, not a marker, and no pixel of either ring T_diff darker, which needs the
// radius-4 ring inside the frame. Caller guarantees 3 <= x < width-3 and 3 <= y < height-3.
inline void classify_pixel(const FrameView& f, const std::uint8_t* mask, ScanThresholds th, int x,
                           int y, const HitSink& sink) {
  const int c = f.row(y)[x];
  if (mask && mask[std::size_t(y) * f.width + x] == 0) return;
  if (c <= th.t) return;
  bool all3 = true, any3 = false;
  for (const auto& o : kRing3) {
    const bool dark = c - int(f.row(y + o[1])[x + o[0]]) >= th.t_diff;
    all3 &= dark;
    any3 |= dark;
  }
  if (all3) {
    sink.marker(x, y);
    return;
  }
  // A ring crossing the border rejects: no radius-4 marker and no sun point here.
  if (y < 4 || y >= f.height - 4 || x < 4 || x >= f.width - 4) return;
  bool all4 = true, any4 = false;
  for (const auto& o : kRing4) {
    const bool dark = c - int(f.row(y + o[1])[x + o[0]]) >= th.t_diff;
    all4 &= dark;
    any4 |= dark;
  }
  if (all4) sink.marker(x, y);
  else if (c > th.t_sun && !any3 && !any4) sink.sun_point(x, y);
}

// Ops: a vector of Ops::kLanes bytes with load, splat, max_u8, subs_u8, eq, band, bor,
// andnot, movemask and any_nonzero.

// A row where only classify_pixel applies (the first and last scanned rows, where the radius-4
// ring never fits, and frames too narrow for a vector block): a vector pre-test of c > T over
// [3, width-3), the full definition only for the bright pixels, in ascending x as the reference.
template <typename Ops>
void scan_row_pretested(const FrameView& f, const std::uint8_t* mask, ScanThresholds th, int y,
                        const HitSink& sink) {
  using V = typename Ops::V;
  constexpr int kLanes = Ops::kLanes;
  const std::uint8_t* row = f.row(y);
  const V tmin = Ops::splat(th.t);
  const V zero = Ops::splat(0);
  int x = 3;
  for (; x + kLanes <= f.width - 3; x += kLanes) {
    const V above = Ops::subs_u8(Ops::load(row + x), tmin);
    if (!Ops::any_nonzero(above)) continue;
    const std::uint32_t bright = ~Ops::movemask(Ops::eq(above, zero)) & (kLanes == 32 ? ~0u : 0xffffu);
    for (std::uint32_t bits = bright; bits; bits &= bits - 1)
      classify_pixel(f, mask, th, x + __builtin_ctz(bits), y, sink);
  }
  for (; x < f.width - 3; ++x)
    if (row[x] > th.t) classify_pixel(f, mask, th, x, y, sink);
}

// Per row: columns 3 and width-4 (where only the radius-3 ring fits) and the first and last
// rows go through classify_pixel; columns [4, width-4) are scanned kLanes at a time, the last
// block shifted left to end at width-4 with its already-scanned lanes masked off. Without a
// mask, a row whose columns [4, width-4) are all at most T (most rows of a UV-filtered frame)
// costs one max-reduction of its pixels and one test; only the other rows are walked block by
// block.
template <typename Ops>
void scan_vectorised(const FrameView& f, const std::uint8_t* mask, ScanThresholds th,
                     const HitSink& sink) {
  using V = typename Ops::V;
  constexpr int kLanes = Ops::kLanes;
  const V t1 = Ops::splat(std::uint8_t(th.t + 1));
  const V tsun1 = Ops::splat(std::uint8_t(th.t_sun + 1));
  // Nothing at or below T is a hit of either kind, so T alone decides what to skip.
  const std::uint8_t th_min = th.t;
  const V tmin = Ops::splat(th_min);
  const V tdiff = Ops::splat(th.t_diff);
  const V zero = Ops::splat(0);
  const V ones = Ops::eq(zero, zero);
  const std::ptrdiff_t stride = f.stride;
  const int x_begin = 4, x_end = f.width - 4;  // vector columns: the radius-4 ring fits
  for (int y = 3; y < f.height - 3; ++y) {
    const bool interior_row = y >= 4 && y < f.height - 4;
    const std::uint8_t* row = f.row(y);
    if (!interior_row || x_end - x_begin < kLanes) {
      scan_row_pretested<Ops>(f, mask, th, y, sink);
      continue;
    }
    const std::uint8_t* mask_row = mask ? mask + std::size_t(y) * f.width : nullptr;
    // Edge columns: a cheap test first, the full definition only for a bright pixel.
    if (row[3] > th_min) classify_pixel(f, mask, th, 3, y, sink);
    if (!mask_row) {
      // The row skip: the max of every pixel in [x_begin, x_end), the last load shifted
      // left to end at x_end (overlapping lanes change no maximum).
      int x = x_begin;
      V acc0 = zero, acc1 = zero;
      for (; x + 4 * kLanes <= x_end; x += 4 * kLanes) {
        acc0 = Ops::max_u8(acc0, Ops::max_u8(Ops::load(row + x), Ops::load(row + x + kLanes)));
        acc1 = Ops::max_u8(acc1, Ops::max_u8(Ops::load(row + x + 2 * kLanes), Ops::load(row + x + 3 * kLanes)));
      }
      for (; x + kLanes <= x_end; x += kLanes) acc0 = Ops::max_u8(acc0, Ops::load(row + x));
      acc1 = Ops::max_u8(acc1, Ops::load(row + x_end - kLanes));
      if (!Ops::any_nonzero(Ops::subs_u8(Ops::max_u8(acc0, acc1), tmin))) {
        if (row[f.width - 4] > th_min) classify_pixel(f, mask, th, f.width - 4, y, sink);
        continue;
      }
    }
    for (int x = x_begin; x < x_end; x += kLanes) {
      if (!mask_row) {
        // The block skip within a row that holds a bright pixel somewhere. Four blocks per
        // test while they fit, then two; the saturating subtract is zero wherever every
        // pixel is at most tmin.
        while (x + 4 * kLanes <= x_end &&
               !Ops::any_nonzero(Ops::subs_u8(
                   Ops::max_u8(Ops::max_u8(Ops::load(row + x), Ops::load(row + x + kLanes)),
                               Ops::max_u8(Ops::load(row + x + 2 * kLanes), Ops::load(row + x + 3 * kLanes))),
                   tmin)))
          x += 4 * kLanes;
        while (x + 2 * kLanes <= x_end &&
               !Ops::any_nonzero(Ops::subs_u8(Ops::max_u8(Ops::load(row + x), Ops::load(row + x + kLanes)), tmin)))
          x += 2 * kLanes;
        if (x >= x_end) break;
      }
      const int xb = std::min(x, x_end - kLanes);
      // Lanes below x were scanned by the previous block (only in the shifted last block).
      const std::uint32_t fresh = kLanes == 32 ? ~0u << (x - xb) : (0xffffu << (x - xb)) & 0xffffu;
      const std::uint8_t* p = row + xb;
      V c = Ops::load(p);
      if (mask_row) c = Ops::band(c, Ops::andnot(Ops::eq(Ops::load(mask_row + xb), zero), ones));
      if (!Ops::any_nonzero(Ops::subs_u8(c, tmin))) continue;
      const V ge_t = Ops::eq(Ops::max_u8(c, t1), c);
      const V ge_sun = Ops::band(ge_t, Ops::eq(Ops::max_u8(c, tsun1), c));
      // Ring tests with early exit: once no lane can still be a marker (all dark so far) or
      // a sun point (none dark so far), the rest of the ring cannot change the result. On
      // bright clutter most candidate blocks stop after the first four (cardinal) pixels.
      // Unrolled, so every ring pixel is a load at a constant offset from p.
      V all3 = ones, any3 = zero;
#pragma GCC unroll 16
      for (std::size_t i = 0; i < kRing3.size(); ++i) {
        const V d = Ops::subs_u8(c, Ops::load(p + kRing3[i][1] * stride + kRing3[i][0]));
        const V dark = Ops::eq(Ops::max_u8(d, tdiff), d);
        all3 = Ops::band(all3, dark);
        any3 = Ops::bor(any3, dark);
        if ((i & 3) == 3 && !(Ops::movemask(Ops::bor(Ops::band(all3, ge_t), Ops::andnot(any3, ge_sun))) & fresh))
          break;
      }
      V marker = Ops::band(ge_t, all3);
      V sun = zero;
      const V need4 = Ops::andnot(all3, ge_t);
      if (Ops::movemask(need4) & fresh) {
        const V sun_cand = Ops::andnot(any3, ge_sun);  // a subset of need4
        V all4 = ones, any4 = zero;
#pragma GCC unroll 24
        for (std::size_t i = 0; i < kRing4.size(); ++i) {
          const V d = Ops::subs_u8(c, Ops::load(p + kRing4[i][1] * stride + kRing4[i][0]));
          const V dark = Ops::eq(Ops::max_u8(d, tdiff), d);
          all4 = Ops::band(all4, dark);
          any4 = Ops::bor(any4, dark);
          if ((i & 3) == 3 &&
              !(Ops::movemask(Ops::bor(Ops::band(all4, need4), Ops::andnot(any4, sun_cand))) & fresh))
            break;
        }
        marker = Ops::bor(marker, Ops::band(need4, all4));
        sun = Ops::andnot(all4, Ops::andnot(any4, sun_cand));
      }
      for (std::uint32_t bits = Ops::movemask(marker) & fresh; bits; bits &= bits - 1)
        sink.marker(xb + __builtin_ctz(bits), y);
      for (std::uint32_t bits = Ops::movemask(sun) & fresh; bits; bits &= bits - 1)
        sink.sun_point(xb + __builtin_ctz(bits), y);
    }
    if (row[f.width - 4] > th_min) classify_pixel(f, mask, th, f.width - 4, y, sink);
  }
}

}  // namespace
}  // namespace uvdar::pipeline
