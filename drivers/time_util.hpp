#pragma once
// Clock helpers. Every frame carries CLOCK_MONOTONIC (for intervals and pairing) and
// CLOCK_REALTIME (for logs and other hosts) of its trigger edge.
#include <time.h>

#include <cstdint>

namespace uvdar::drivers {

inline std::int64_t now_ns(clockid_t clock) {
  timespec ts;
  clock_gettime(clock, &ts);
  return std::int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
inline std::int64_t mono_ns() { return now_ns(CLOCK_MONOTONIC); }
inline std::int64_t real_ns() { return now_ns(CLOCK_REALTIME); }
// The realtime instant of a past monotonic timestamp (both clocks read back to back).
inline std::int64_t mono_to_real_ns(std::int64_t t_mono) { return real_ns() - (mono_ns() - t_mono); }

}  // namespace uvdar::drivers
