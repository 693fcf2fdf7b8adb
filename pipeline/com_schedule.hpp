#pragma once
// What a transmitting drone's LED shows at each tick of its bit clock (uvdar-tx, docs/com.md):
// its ID code with our data periods carrying the queued frames, or UVDAR's frames at
// `ticks_per_bit` ticks a bit (idle: status frames, as UVDAR's uvdar_tx sends when nothing is
// queued). One tick is one trigger edge: the LED's clock is the cameras' clock.
//
// Thread-bound. Queueing allocates (a tool, not the receiver's per-frame path).
#include <cstdint>
#include <deque>
#include <vector>

#include "pipeline/com_framing.hpp"

namespace uvdar::pipeline::com {

enum class TxFraming { kOurs, kUvdar };

class LedSchedule {
 public:
  // `code`: the LED's ID code (ours; ignored for UVDAR's framing). `idle`: the status frame
  // UVDAR's framing repeats when nothing is queued.
  LedSchedule(std::vector<std::uint8_t> code, TxFraming framing, int ticks_per_bit = 3, UvdarMessage idle = {});
  void queue(const OursMessage& m);
  void queue(const UvdarMessage& m);
  // The level for the next tick (ticks are consecutive, from 0).
  bool next();
  [[nodiscard]] std::size_t queued_frames() const { return queued_; }
  [[nodiscard]] std::uint64_t frames_sent() const { return sent_; }
  [[nodiscard]] std::uint64_t tick() const { return tick_; }

 private:
  void load_next();
  std::vector<std::uint8_t> code_;
  TxFraming framing_;
  int ticks_per_bit_;
  UvdarMessage idle_;
  std::deque<std::vector<std::uint8_t>> frames_;  // bits of each queued frame
  std::vector<std::uint8_t> current_;             // the frame on the air
  std::size_t pos_ = 0;
  std::size_t queued_ = 0;
  std::uint64_t sent_ = 0;
  std::uint64_t tick_ = 0;
  bool level_ = false;
};

}  // namespace uvdar::pipeline::com
