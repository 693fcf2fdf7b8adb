#include "pipeline/com_schedule.hpp"

namespace uvdar::pipeline::com {

LedSchedule::LedSchedule(std::vector<std::uint8_t> code, TxFraming framing, int ticks_per_bit, UvdarMessage idle)
    : code_(std::move(code)), framing_(framing), ticks_per_bit_(ticks_per_bit < 1 ? 1 : ticks_per_bit), idle_(idle) {
  if (code_.empty()) code_ = {1};
}

void LedSchedule::queue(const OursMessage& m) {
  const OursBits b = ours_encode(m);
  std::vector<std::uint8_t> bits(b.bits.begin(), b.bits.begin() + b.count);
  const std::size_t per = std::size_t(ours_data_bits_per_period(int(code_.size())));
  while (bits.size() % per != 0) bits.push_back(0);  // frames fill whole data periods
  frames_.push_back(std::move(bits));
  ++queued_;
}

void LedSchedule::queue(const UvdarMessage& m) {
  const AirBits b = uvdar_encode(m);
  frames_.emplace_back(b.bits.begin(), b.bits.begin() + b.count);
  ++queued_;
}

void LedSchedule::load_next() {
  current_.clear();
  pos_ = 0;
  if (!frames_.empty()) {
    current_ = std::move(frames_.front());
    frames_.pop_front();
    --queued_;
  } else if (framing_ == TxFraming::kUvdar) {
    const AirBits b = uvdar_encode(idle_);
    current_.assign(b.bits.begin(), b.bits.begin() + b.count);
  }
}

bool LedSchedule::next() {
  const std::uint64_t k = tick_++;
  if (framing_ == TxFraming::kUvdar) {
    if (k % std::uint64_t(ticks_per_bit_) == 0) {  // a new bit
      if (pos_ >= current_.size()) {
        if (!current_.empty()) ++sent_;
        load_next();
      }
      level_ = pos_ < current_.size() && current_[pos_++] != 0;
    }
    return level_;
  }
  const std::uint64_t L = code_.size();
  const std::uint64_t p = k % (2 * L);
  if (p < L) return code_[p] != 0;
  const int d = int(p - L);
  if (d == 0 && pos_ >= current_.size()) {  // a data period begins: the next frame, if any
    if (!current_.empty()) ++sent_;
    load_next();
  }
  if (current_.empty()) return code_[std::size_t(d)] != 0;  // nothing to say: the code again
  if (ours_is_pilot(d, int(L))) return true;
  return pos_ < current_.size() && current_[pos_++] != 0;
}

}  // namespace uvdar::pipeline::com
