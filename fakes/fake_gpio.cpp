#include "fakes/fake_gpio.hpp"

#include <sys/eventfd.h>
#include <unistd.h>

#include "drivers/time_util.hpp"

namespace uvdar::fakes {

using drivers::gpio::EdgeSelect;

FakeEdgeSource::FakeEdgeSource() { fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC | EFD_SEMAPHORE); }
FakeEdgeSource::~FakeEdgeSource() {
  if (fd_ >= 0) ::close(fd_);
}

std::string FakeEdgeSource::open(EdgeSelect edges) {
  if (!open_error_.empty()) return open_error_;
  edges_ = edges;
  while (ring_.front()) {
    ring_.pop();
    std::uint64_t n = 0;
    (void)!::read(fd_, &n, sizeof n);
  }
  open_ = true;
  return {};
}

bool FakeEdgeSource::inject(drivers::EdgeKind kind, std::int64_t t_mono_ns) {
  if (!open_) return false;
  if ((edges_ == EdgeSelect::kRising && kind != drivers::EdgeKind::kRising) ||
      (edges_ == EdgeSelect::kFalling && kind != drivers::EdgeKind::kFalling))
    return true;
  if (!ring_.try_push({kind, t_mono_ns})) return false;
  const std::uint64_t one = 1;
  return ::write(fd_, &one, sizeof one) == sizeof one;
}

bool FakeEdgeSource::read(drivers::gpio::RawEdge& edge) {
  std::uint64_t n = 0;
  if (::read(fd_, &n, sizeof n) != sizeof n) return false;  // semaphore: one edge per read
  const drivers::gpio::RawEdge* e = ring_.front();
  if (!e) return false;
  edge = *e;
  ring_.pop();
  return true;
}

std::string FakeOutputLine::open() {
  std::lock_guard lock(mutex_);
  open_ = true;
  return {};
}

void FakeOutputLine::set(bool high) {
  const std::int64_t t = drivers::mono_ns();
  std::lock_guard lock(mutex_);
  if (open_) changes_.push_back({high, t});
}

std::vector<FakeOutputLine::Change> FakeOutputLine::changes() const {
  std::lock_guard lock(mutex_);
  return changes_;
}

}  // namespace uvdar::fakes
