#include "drivers/device_clock_map.hpp"

#include <algorithm>

namespace uvdar::drivers {

std::int64_t DeviceClockMap::to_host(std::int64_t device_ns, std::int64_t arrival_ns) {
  const std::int64_t offset = arrival_ns - device_ns;
  if (count_ > 0) {
    // Arrival far later than the least-delayed delivery predicts, or earlier than the
    // device says the frame was taken: the device clock jumped; start over.
    if (offset - offset_ > kJumpNs || offset_ - offset > kJumpNs) {
      ++jumps_;
      reset();
    }
  }
  offsets_[next_] = offset;
  next_ = (next_ + 1) % kWindow;
  count_ = std::min(count_ + 1, kWindow);
  offset_ = *std::min_element(offsets_.begin(), offsets_.begin() + std::ptrdiff_t(count_));
  return device_ns + offset_;
}

}  // namespace uvdar::drivers
