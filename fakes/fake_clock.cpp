#include "fakes/fake_clock.hpp"

#include <sys/eventfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <cmath>

#include "drivers/time_util.hpp"
#include "fakes/scene.hpp"

namespace uvdar::fakes {

FakeClock::FakeClock(double rate_hz, FakeClockOptions options) : rate_hz_(rate_hz), options_(options) {
  fd_ = options_.manual ? eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)
                        : timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
}

FakeClock::~FakeClock() {
  stop();
  if (fd_ >= 0) ::close(fd_);
}

std::string FakeClock::describe() const {
  return std::string("fake clock, ") + (options_.manual ? "manual edges" : std::to_string(rate_hz_) + " Hz");
}

std::string FakeClock::start() {
  if (fd_ < 0) return "fake clock: cannot create its fd";
  if (options_.manual) return {};
  if (!(rate_hz_ > 0 && rate_hz_ <= 10'000)) return "fake clock: rate must be in (0, 10000] Hz";
  period_ns_ = std::int64_t(std::llround(1e9 / rate_hz_));
  // Edges fall on whole multiples of the period of CLOCK_MONOTONIC, so another process (a
  // test's fake GigE camera drawing LEDs that blink on the same clock) knows when they fall.
  start_ns_ = (drivers::mono_ns() / period_ns_ + 2) * period_ns_;
  itimerspec spec{};
  spec.it_value.tv_sec = start_ns_ / 1'000'000'000;
  spec.it_value.tv_nsec = start_ns_ % 1'000'000'000;
  spec.it_interval.tv_sec = period_ns_ / 1'000'000'000;
  spec.it_interval.tv_nsec = period_ns_ % 1'000'000'000;
  if (timerfd_settime(fd_, TFD_TIMER_ABSTIME, &spec, nullptr) != 0) return "fake clock: timerfd_settime failed";
  pending_ = 0;
  next_seq_ = 0;
  return {};
}

void FakeClock::stop() {
  if (fd_ < 0 || options_.manual) return;
  itimerspec off{};
  timerfd_settime(fd_, 0, &off, nullptr);
}

bool FakeClock::read(drivers::ClockEdge& edge) {
  std::uint64_t n = 0;
  if (options_.manual) {
    if (drivers::ClockEdge* e = injected_.front()) {
      edge = *e;
      injected_.pop();
      return true;
    }
    (void)!::read(fd_, &n, sizeof n);  // drain the counter; the ring is the truth
    if (drivers::ClockEdge* e = injected_.front()) {
      edge = *e;
      injected_.pop();
      return true;
    }
    return false;
  }
  if (pending_ == 0) {
    if (::read(fd_, &n, sizeof n) != sizeof n) return false;
    pending_ = n;
  }
  // Every expiration is an edge, even if we were late to read it: a real GPIO line queues
  // them in the kernel with their own timestamps. A missed edge still advances the
  // sequence: the next delivered edge carries the jump.
  while (pending_ > 0) {
    --pending_;
    const std::uint64_t seq = next_seq_++;
    if (options_.missed_edge_probability > 0 &&
        hash_uniform(options_.seed, 31, seq) < options_.missed_edge_probability) {
      missed_.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    edge.kind = drivers::EdgeKind::kRising;
    edge.seq = seq;
    edge.t_mono_ns = start_ns_ + std::int64_t(seq) * period_ns_;
    return true;
  }
  return false;
}

bool FakeClock::inject(std::int64_t t_mono_ns, std::uint64_t skip_edges) {
  inject_seq_ += skip_edges;
  if (skip_edges) missed_.fetch_add(skip_edges, std::memory_order_relaxed);
  if (!injected_.try_push({drivers::EdgeKind::kRising, t_mono_ns, inject_seq_})) return false;
  ++inject_seq_;
  const std::uint64_t one = 1;
  return ::write(fd_, &one, sizeof one) == sizeof one;
}

}  // namespace uvdar::fakes
