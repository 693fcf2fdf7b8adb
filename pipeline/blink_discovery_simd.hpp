#pragma once
// The blink discovery's AVX2 kernels (blink_discovery_avx2.cpp, the only file built with
// -mavx2), called only after a run-time CPU check. Each one does the part of a row that fills
// whole 16-lane groups and says where it stopped: the SSE2 and scalar loops in
// blink_discovery.cpp finish the row, so the result is the same whichever ran.
#include <cstdint>

namespace uvdar::pipeline::blink_simd {

inline constexpr int kRowClamp = 48;  // a bin's rise counts at most this much towards its row's offset
// Bins a row's largest pair rise is kept for (the window scan's bound): a multiple of 16.
inline constexpr int kBoundBlock = 64;

// Whether this CPU runs the AVX2 kernels (checked once) and they are allowed. Always false
// off x86-64.
bool use_avx2();
// Tests only: false makes use_avx2() false, so that the SSE2 and scalar paths run here too.
void allow_avx2(bool allowed);

// Bins 0.. of a pair of pixel rows into 2x2 sums: stores them in `prev`, their rise since the
// values there in `rise`, and into pair_max[i / kBoundBlock] (max with what is there) the
// largest rise[i] + rise[i + 1] of the pairs inside the bins done. Returns the sum of those
// rises, each clamped to +-kRowClamp; `done` is set to the first bin not processed.
int bin_row_avx2(const std::uint8_t* p0, const std::uint8_t* p1, std::uint16_t* prev, std::int16_t* rise,
                 int* pair_max, int bins, int& done);

// Windows (2x2 bins) starting at columns [c, last) of bin rows `a` and `b` (the next row)
// whose sum exceeds `threshold`: their columns go to `hits` in increasing order (room for
// last - c needed); returns how many. `done` is set to the first column not examined.
int scan_row_avx2(const std::int16_t* a, const std::int16_t* b, int c, int last, std::int16_t threshold, int* hits,
                  int& done);

}  // namespace uvdar::pipeline::blink_simd
