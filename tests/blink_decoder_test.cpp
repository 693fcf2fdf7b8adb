#include <gtest/gtest.h>

#include "pipeline/blink_decoder.hpp"

using namespace uvdar::pipeline;

namespace {
// Feeds `frames` samples of code `id` starting at phase `phase` into a history.
BitHistory observe(const CodeBook& book, int id, int phase, int frames) {
  BitHistory h;
  for (int k = 0; k < frames; ++k) h.advance(1, true, book.code(id)[(phase + k) % book.length()]);
  return h;
}
}  // namespace

TEST(BlinkDecoder, EveryCodeAtEveryPhase) {
  const CodeBook book = CodeBook::builtin_l12();
  BlinkDecoder dec(book, {});
  for (int id = 0; id < book.size(); ++id)
    for (int phase = 0; phase < book.length(); ++phase) {
      const Decision d = dec.decode(observe(book, id, phase, 12));
      EXPECT_EQ(d.signal, id) << "phase " << phase;
      EXPECT_EQ(d.mismatches, 0);
      EXPECT_GE(d.runner_up, 3);
      EXPECT_GT(d.confidence, 0.9f);
    }
}

TEST(BlinkDecoder, NeedsEnoughSamples) {
  const CodeBook book = CodeBook::builtin_l12();
  BlinkDecoder dec(book, {});
  EXPECT_EQ(dec.decode(observe(book, 3, 0, 9)).signal, -1) << "9 of 12 samples is below L-2";
  EXPECT_EQ(dec.decode(observe(book, 3, 0, 10)).signal, 3);
}

TEST(BlinkDecoder, ErasuresAreSkippedNotCountedAsDark) {
  const CodeBook book = CodeBook::builtin_l12();
  BlinkDecoder dec(book, {});
  BitHistory h;
  const auto& code = book.code(7);
  for (int k = 0; k < 14; ++k) {
    if (k == 5) {
      h.advance(2, true, code[(k + 1) % 12]);  // frame k is missing: one erasure
      ++k;
      continue;
    }
    h.advance(1, true, code[k % 12]);
  }
  EXPECT_EQ(dec.decode(h).signal, 7);
}

TEST(BlinkDecoder, OneWrongBitIsRefusedAtZeroTolerance) {
  const CodeBook book = CodeBook::builtin_l12();
  BitHistory h = observe(book, 4, 0, 12);
  h.value ^= 1ull << 3;
  EXPECT_EQ(BlinkDecoder(book, {}).decode(h).signal, -1);
  DecoderParams tolerant;
  tolerant.max_mismatches = 1;
  tolerant.min_margin = 1;
  EXPECT_EQ(BlinkDecoder(book, tolerant).decode(h).signal, 4);
}

// Two codes that fit the evidence equally must give "unknown", not the first in the file
// (UVDAR's AMI returned the first code within tolerance).
TEST(BlinkDecoder, AmbiguousMatchIsUnknown) {
  auto r = CodeBook::parse("0,0,1,1\n0,1,0,1\n", "t");
  ASSERT_TRUE(r.ok());
  DecoderParams p;
  p.min_known = 2;
  BlinkDecoder dec(r.book, p);
  BitHistory h;
  h.advance(1, true, true);   // oldest: 1
  h.advance(2, true, true);   // an erasure, then 1
  // Window (newest first): 1, ?, 1, ?: "0101" fits exactly, "0011" with one mismatch,
  // a margin of 1 where 2 is required.
  const Decision d = dec.decode(h);
  EXPECT_EQ(d.signal, -1) << "best " << d.mismatches << " runner-up " << d.runner_up;
}

// A transmitter clock that drifts doubles a bit now and then: the window then fits the
// code only in two pieces one position apart, which mismatches_with_slip accepts.
TEST(BlinkDecoder, ASlippedBitFitsWithOneSlip) {
  const CodeBook book = CodeBook::builtin_l12();
  BlinkDecoder dec(book, {});
  const int id = 8;
  BitHistory h;
  // Code positions 0..5, position 5 again (a doubled bit), then 6..10.
  std::vector<int> positions = {0, 1, 2, 3, 4, 5, 5, 6, 7, 8, 9, 10};
  for (int p : positions) h.advance(1, true, book.code(id)[std::size_t(p)]);
  EXPECT_EQ(dec.mismatches_with_slip(h, id), 0);
  EXPECT_LE(dec.mismatches_with_slip(h, id), dec.mismatches(h, id));
  int others_fitting = 0;
  for (int c = 0; c < book.size(); ++c) others_fitting += c != id && dec.mismatches_with_slip(h, c) == 0;
  EXPECT_LE(others_fitting, 1) << "a slip-tolerant fit is still specific";
}

// A bright LED whose exposure straddles the drifting bit boundary reads ON where either of
// the two neighbouring bits is ON, for as long as the crossing lasts (here 5 frames, between
// the older phase and the newer one a bit later). Only the straddled match fits that
// window; it still rejects a window where a sample reads ON with both bits OFF, and other
// codes seldom fit.
TEST(BlinkDecoder, AStraddledSlipOfABrightLedFitsOnlyWithTheStraddledMatch) {
  const CodeBook book = CodeBook::builtin_l12();
  BlinkDecoder dec(book, {});
  const int L = book.length();
  int fits = 0, fits_plain_slip = 0, others_fitting = 0, windows = 0;
  for (int id = 0; id < book.size(); ++id) {
    const auto bit = [&](int p) { return bool(book.code(id)[std::size_t(((p % L) + L) % L)]); };
    // Oldest first: 4 samples at the older phase (position p), 5 straddled (p or p+1 lit),
    // 3 at the newer phase (position p+1), the code advancing one position a frame.
    BitHistory h, corrupted;
    for (int i = 0; i < L; ++i) {
      const bool on = i < 4 ? bit(i) : i < 9 ? (bit(i) || bit(i + 1)) : bit(i + 1);
      h.advance(1, true, on);
      // Corrupted: the middle straddled sample ON where neither bit is, if the code has
      // both OFF there.
      corrupted.advance(1, true, on || (i == 6 && !bit(i) && !bit(i + 1)));
    }
    fits += dec.mismatches_with_slip(h, id, L) == 0;
    fits_plain_slip += dec.mismatches_with_slip(h, id, 0) == 0;
    if (corrupted.value != h.value) {
      ++windows;
      EXPECT_GT(dec.mismatches_with_slip(corrupted, id, L), 0) << "code " << id;
    }
    EXPECT_LE(dec.mismatches_with_slip(h, id, L), dec.mismatches_with_slip(h, id, 0));
    for (int c = 0; c < book.size(); ++c) others_fitting += c != id && dec.mismatches_with_slip(h, c, L) == 0;
  }
  EXPECT_EQ(fits, book.size());
  EXPECT_LT(fits_plain_slip, book.size()) << "the straddled samples must be what the plain slip misses";
  EXPECT_GT(windows, 0);
  // Looser than the plain slip (about 1 other code per window: 14 over these 12; the plain
  // slip allows 1). It only holds an ID the track already decoded, never gives a new one.
  EXPECT_LE(others_fitting, 2 * book.size()) << "on average at most two other codes fit such a window";
}

// Three lost frames leave 9 of the newest 12 positions sampled: too few. The code repeats,
// so the decoder reads back past the gap, where the same positions were sampled a period
// earlier, and decodes at once instead of waiting for the gap to leave the window.
TEST(BlinkDecoder, AGapInTheNewestWindowIsFilledFromThePeriodBefore) {
  const CodeBook book = CodeBook::builtin_l12();
  BlinkDecoder dec(book, {});
  for (int id = 0; id < book.size(); ++id) {
    BitHistory h;
    for (int k = 0; k < 20; ++k) {
      const bool lost = k >= 14 && k <= 16;  // frames 14-16 lost: 9 sampled in the last 12
      h.advance(1, !lost, book.code(id)[k % 12]);
    }
    const Decision d = dec.decode(h);
    EXPECT_EQ(d.signal, id);
    EXPECT_GE(d.known, 10);
    // The same history without the older period: nothing to fill from.
    BitHistory recent{h.known & 0xfffu, h.value & 0xfffu, 0};
    EXPECT_EQ(dec.decode(recent).signal, -1) << "9 positions sampled";
  }
  // The older period is of another code: the longer window disagrees and decodes nothing.
  BitHistory mixed;
  for (int k = 0; k < 20; ++k) {
    const bool lost = k >= 14 && k <= 16;
    mixed.advance(1, !lost, k < 8 ? book.code(2)[k % 12] : book.code(9)[k % 12]);
  }
  EXPECT_NE(dec.decode(mixed).signal, 2);
}
