#pragma once
// Signal-ID decoding from a track's bit history. The last L samples (erasures excluded; a
// longer window, up to 2L, when lost frames left too few) are compared with every cyclic
// shift of every code; the code with the fewest mismatches wins
// only if it is within the tolerance AND clearly better than the best other code. UVDAR's
// AMI took the first code within tolerance, so a noisy history could decode as whichever
// code came first in the file.
//
// Reentrant: decode() is const and allocation-free.
#include <bit>
#include <cstdint>
#include <vector>

#include "pipeline/code_book.hpp"

namespace uvdar::pipeline {

struct DecoderParams {
  int max_mismatches = 0;  // tolerated wrong bits in the window
  int min_margin = 2;      // runner-up code must have at least this many more mismatches
  int min_known = -1;      // code positions sampled (not erased) needed; -1 = L - 2
  int max_window = -1;     // frames a decode may look back when erasures leave too few; -1 = 2L
};

// History bit i (0 = newest) is the sample of trigger seq (newest_seq - i).
struct BitHistory {
  std::uint64_t known = 0;   // 1 = sampled, 0 = erasure (frame missing)
  std::uint64_t value = 0;   // 1 = LED seen on
  std::uint64_t unsure = 0;  // 1 = sampled, but the light was between the track's levels
  // Moves the history forward by `frames` (>= 1) and records the newest sample.
  void advance(std::uint64_t frames, bool sampled, bool on, bool is_unsure = false) {
    known = frames >= 64 ? 0 : known << frames;
    value = frames >= 64 ? 0 : value << frames;
    unsure = frames >= 64 ? 0 : unsure << frames;
    known |= sampled ? 1u : 0u;
    value |= (sampled && on) ? 1u : 0u;
    unsure |= (sampled && is_unsure) ? 1u : 0u;
  }
  // The same history with the unsure samples as erasures.
  [[nodiscard]] BitHistory sure() const { return {known & ~unsure, value & ~unsure, 0}; }
};

struct Decision {
  int signal = -1;     // -1 = unknown
  int shift = 0;       // phase of the code at the newest sample
  int mismatches = 0;  // of the best code
  int runner_up = 0;   // mismatches of the best other code
  int known = 0;       // samples in the window
  float confidence = 0;
};

class BlinkDecoder {
 public:
  BlinkDecoder(const CodeBook& book, DecoderParams params);
  [[nodiscard]] Decision decode(const BitHistory& h) const;
  // Mismatches of one code (best shift) against the window; used to hold a decoded ID.
  [[nodiscard]] int mismatches(const BitHistory& h, int signal) const;
  [[nodiscard]] int length() const { return length_; }
  // Mismatches of one code when the window may hold one slipped bit: the newer part at one
  // phase, the older part one position off (the transmitter's clock drifts against the
  // trigger: a bit doubled or skipped). Used to hold an ID through the slip.
  // While the drifting bit boundary crosses the exposure (E / (T x drift) frames: 20 at
  // 1 ms, 60 Hz and 3000 ppm), each sample mixes two neighbouring bits of the code. The ON
  // threshold lies below half the way from the OFF to the ON level (min_level_ratio 0.35;
  // lower still for a LED that saturates), so while both shares of the exposure exceed it,
  // a mixed sample reads ON where either bit is ON; before, it reads the older bit, after,
  // the newer. Up to `straddled` samples between the two parts are matched that way. (A
  // saturated LED reads such samples ON and sure, so the unsure marks do not catch them.)
  [[nodiscard]] int mismatches_with_slip(const BitHistory& h, int signal, int straddled = 0) const;
  // At the code's best-fitting phase over the window: which of the newest `newest` sampled
  // frames the code has ON (bit i = history bit i). (The frames a lost track read dark where
  // its code was lit.)
  [[nodiscard]] std::uint64_t lit_in_newest(const BitHistory& h, int signal, int newest) const;
  // Wrong bits among the newest `newest` sampled frames of `samples` against the code at the
  // phase that fits `phase_from` best (another track's samples continuing this one's code).
  [[nodiscard]] int mismatches_continuing(const BitHistory& phase_from, const BitHistory& samples, int signal,
                                          int newest) const;
  // Whether two phases of a code look the same (a code with a shorter period, 1010...,
  // repeats within L).
  [[nodiscard]] bool same_phase(int signal, int shift_a, int shift_b) const {
    return patterns_[std::size_t(signal) * length_ + std::size_t(shift_a % length_)] ==
           patterns_[std::size_t(signal) * length_ + std::size_t(shift_b % length_)];
  }
  [[nodiscard]] const DecoderParams& params() const { return params_; }
  // How many different L-sample windows the book's codes show over all their phases (a code
  // with a shorter period shows fewer than L): what a random bit train can match by chance.
  [[nodiscard]] int distinct_patterns() const { return distinct_patterns_; }
  // The evidence of a run of decodes: the sampled frames among the newest `span` (<= 64) that
  // agree with code `signal` at phase `shift` (of the newest sample), less those that do not
  // (only possible with max_mismatches > 0).
  [[nodiscard]] int consistent_samples(const BitHistory& h, int signal, int shift, int span) const {
    const std::uint64_t in_span = h.known & (span >= 64 ? ~0ull : (1ull << span) - 1);
    const std::uint64_t wrong = (h.value ^ patterns_[std::size_t(signal) * length_ + std::size_t(shift)]) & in_span;
    return std::popcount(in_span & ~wrong) - std::popcount(wrong);
  }

 private:
  [[nodiscard]] int best_shift(const BitHistory& h, int signal) const;
  int length_;
  int codes_;
  int min_distance_;
  DecoderParams params_;
  std::uint64_t window_;
  std::vector<std::uint64_t> patterns_;  // [code * L + shift], 64 samples of the repeating code
  int distinct_patterns_ = 0;
};

}  // namespace uvdar::pipeline
