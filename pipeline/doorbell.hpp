#pragma once
// Wakes a consumer thread that ran out of work: spin briefly, then sleep in the kernel
// (futex) until a producer rings. With two cores a pure spin would starve the other
// stages; a pure block would add a wake-up to every frame. Ringing costs one atomic add
// and, only when someone sleeps, one futex syscall: no lock, no allocation.
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <ctime>

namespace uvdar::pipeline {

class Doorbell {
 public:
  void ring() {
    epoch_.fetch_add(1, std::memory_order_release);
    if (sleepers_.load(std::memory_order_acquire) > 0)
      syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&epoch_), FUTEX_WAKE_PRIVATE, 1, nullptr,
              nullptr, 0);
  }

  [[nodiscard]] std::uint32_t epoch() const { return epoch_.load(std::memory_order_acquire); }

  // Sleeps until the epoch moves past `seen` or `timeout_ns` passes. The caller reads
  // epoch(), checks its ring, and only then waits with that value: no lost wake-ups.
  void wait(std::uint32_t seen, long timeout_ns) {
    sleepers_.fetch_add(1, std::memory_order_acq_rel);
    if (epoch_.load(std::memory_order_acquire) == seen) {
      timespec ts{timeout_ns / 1'000'000'000L, timeout_ns % 1'000'000'000L};
      syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&epoch_), FUTEX_WAIT_PRIVATE, seen, &ts,
              nullptr, 0);
    }
    sleepers_.fetch_sub(1, std::memory_order_acq_rel);
  }

 private:
  static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t));
  std::atomic<std::uint32_t> epoch_{0};
  std::atomic<int> sleepers_{0};
};

// Consumer-side helper: spin `spins` times on `ready()`, then sleep on the doorbell.
template <typename Ready>
bool wait_for(Doorbell& bell, Ready&& ready, int spins, long timeout_ns) {
  for (int i = 0; i < spins; ++i) {
    if (ready()) return true;
#if defined(__x86_64__)
    __builtin_ia32_pause();
#endif
  }
  const std::uint32_t seen = bell.epoch();
  if (ready()) return true;
  bell.wait(seen, timeout_ns);
  return ready();
}

}  // namespace uvdar::pipeline
