#include "pipeline/blink_decoder.hpp"

#include <algorithm>
#include <array>
#include <bit>

namespace uvdar::pipeline {

BlinkDecoder::BlinkDecoder(const CodeBook& book, DecoderParams params)
    : length_(book.length()),
      codes_(book.size()),
      min_distance_(std::max(1, book.min_cyclic_distance())),
      params_(params),
      window_(length_ >= 64 ? ~0ull : (1ull << length_) - 1) {
  if (params_.min_known < 0) params_.min_known = std::max(1, length_ - 2);
  if (params_.max_window < 0) params_.max_window = std::min(2 * length_, 64);
  params_.max_window = std::clamp(params_.max_window, length_, std::min(2 * length_, 64));
  patterns_.resize(std::size_t(codes_) * length_);
  for (int c = 0; c < codes_; ++c)
    for (int s = 0; s < length_; ++s) {
      // The code repeats: bits past L continue it (a window longer than L reads them).
      std::uint64_t p = 0;
      for (int i = 0; i < 64; ++i)
        if (book.code(c)[std::size_t(((s - i) % length_ + length_) % length_)]) p |= 1ull << i;
      patterns_[std::size_t(c) * length_ + s] = p;
    }
  std::vector<std::uint64_t> windows;
  for (const std::uint64_t p : patterns_) windows.push_back(p & window_);
  std::sort(windows.begin(), windows.end());
  distinct_patterns_ = int(std::unique(windows.begin(), windows.end()) - windows.begin());
}

int BlinkDecoder::mismatches(const BitHistory& h, int signal) const {
  const std::uint64_t known = h.known & window_;
  int best = length_ + 1;
  for (int s = 0; s < length_; ++s)
    best = std::min(best, std::popcount((h.value ^ patterns_[std::size_t(signal) * length_ + s]) & known));
  return best;
}

int BlinkDecoder::mismatches_with_slip(const BitHistory& h, int signal, int straddled) const {
  const std::uint64_t known = h.known & window_;
  const auto newest = [](int k) { return k >= 64 ? ~0ull : (1ull << k) - 1; };
  straddled = std::clamp(straddled, 0, length_);
  int best = length_ + 1;
  for (int s = 0; s < length_; ++s) {
    const std::uint64_t newer_pattern = patterns_[std::size_t(signal) * length_ + std::size_t(s)];
    const std::uint64_t wrong_newer = (h.value ^ newer_pattern) & known;
    for (int delta : {1, length_ - 1}) {
      const std::uint64_t older_pattern = patterns_[std::size_t(signal) * length_ + std::size_t((s + delta) % length_)];
      const std::uint64_t wrong_older = (h.value ^ older_pattern) & known;
      // A straddled sample reads ON where either bit is (see the header).
      const std::uint64_t wrong_straddled = (h.value ^ (older_pattern | newer_pattern)) & known;
      // Wrong samples among the newest i, for each reading (prefix counts: the held tracks
      // of a frame each try L x 2 x L x L splits here).
      std::array<int, 65> newer{}, strad{}, older{};
      for (int i = 1; i <= length_; ++i) {
        newer[std::size_t(i)] = std::popcount(wrong_newer & newest(i));
        strad[std::size_t(i)] = std::popcount(wrong_straddled & newest(i));
        older[std::size_t(i)] = std::popcount(wrong_older & newest(i));
      }
      // Newest k samples at the newer phase, samples [k, j) straddled, the rest at the older
      // one (j >= 1: with no boundary in the window the fit is mismatches()).
      for (int k = 0; k < length_; ++k)
        for (int j = std::max(k, 1); j <= std::min(length_, k + straddled); ++j)
          best = std::min(best, newer[std::size_t(k)] + strad[std::size_t(j)] - strad[std::size_t(k)] +
                                    older[std::size_t(length_)] - older[std::size_t(j)]);
    }
  }
  return best;
}

int BlinkDecoder::best_shift(const BitHistory& h, int signal) const {
  const std::uint64_t known = h.known & window_;
  int best = length_ + 1, shift = 0;
  for (int s = 0; s < length_; ++s) {
    const int mm = std::popcount((h.value ^ patterns_[std::size_t(signal) * length_ + s]) & known);
    if (mm < best) { best = mm; shift = s; }
  }
  return shift;
}

std::uint64_t BlinkDecoder::lit_in_newest(const BitHistory& h, int signal, int newest) const {
  const std::uint64_t recent = newest >= 64 ? ~0ull : (1ull << std::max(0, newest)) - 1;
  return patterns_[std::size_t(signal) * length_ + best_shift(h, signal)] & h.known & window_ & recent;
}

int BlinkDecoder::mismatches_continuing(const BitHistory& phase_from, const BitHistory& samples, int signal,
                                        int newest) const {
  const std::uint64_t recent = newest >= 64 ? ~0ull : (1ull << std::max(0, newest)) - 1;
  const std::uint64_t pattern = patterns_[std::size_t(signal) * length_ + best_shift(phase_from, signal)];
  return std::popcount((samples.value ^ pattern) & samples.known & recent);
}

Decision BlinkDecoder::decode(const BitHistory& h) const {
  Decision d;
  // The newest L samples, or, when erasures (lost frames) leave fewer than min_known code
  // positions sampled there, a longer window reaching back past the gap until every
  // position is sampled (or max_window): the code repeats every L frames, so an older
  // sample stands in for an erased position. What counts is how many of the L positions
  // are sampled, not how many samples.
  std::uint64_t known = h.known & window_;
  d.known = std::popcount(known);
  if (d.known < params_.min_known) {
    for (int w = length_ + 1; d.known < length_ && w <= params_.max_window; ++w) {
      known = h.known & (w >= 64 ? ~0ull : (1ull << w) - 1);
      d.known = std::popcount((known | (known >> length_)) & window_);
    }
  }
  if (d.known < params_.min_known) return d;
  int best = length_ + 1, best_code = -1, best_shift = 0, second = length_ + 1;
  for (int c = 0; c < codes_; ++c) {
    int code_best = length_ + 1, code_shift = 0;
    for (int s = 0; s < length_; ++s) {
      const int mm = std::popcount((h.value ^ patterns_[std::size_t(c) * length_ + s]) & known);
      if (mm < code_best) { code_best = mm; code_shift = s; }
    }
    if (code_best < best) {
      second = best;
      best = code_best;
      best_code = c;
      best_shift = code_shift;
    } else if (code_best < second) {
      second = code_best;
    }
  }
  d.mismatches = best;
  d.runner_up = second;
  if (best_code < 0 || best > params_.max_mismatches || second - best < params_.min_margin) return d;
  d.signal = best_code;
  d.shift = best_shift;
  const float margin = std::min(1.f, float(second - best) / float(min_distance_));
  d.confidence = margin * float(d.known) / float(length_);
  return d;
}

}  // namespace uvdar::pipeline
