#pragma once
// Fake GPIO lines behind the same seam as libgpiod (drivers/gpio/edge_source.hpp): an
// input whose edges a test injects with exact kernel-style timestamps, served through a
// pollable eventfd like a line-event fd, and an output that records every level change
// with its CLOCK_MONOTONIC time. No gpio-sim or gpio-mockup can exist on the build
// machines; this is how the GPIO clock and trigger output are tested.
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "drivers/gpio/edge_source.hpp"
#include "pipeline/spsc_ring.hpp"

namespace uvdar::fakes {

class FakeEdgeSource final : public drivers::gpio::EdgeSource {
 public:
  FakeEdgeSource();
  ~FakeEdgeSource() override;
  std::string describe() const override { return "fake GPIO line"; }
  std::string open(drivers::gpio::EdgeSelect edges) override;
  void close() override { open_ = false; }
  int fd() const override { return fd_; }
  bool read(drivers::gpio::RawEdge& edge) override;

  // From one test thread: an edge as the kernel would report it. Edges of a kind the
  // request did not select are filtered, as the kernel does.
  bool inject(drivers::EdgeKind kind, std::int64_t t_mono_ns);
  // Makes open() fail with this text (a missing chip, a busy line).
  void fail_open_with(std::string error) { open_error_ = std::move(error); }
  [[nodiscard]] bool is_open() const { return open_; }

 private:
  int fd_ = -1;
  std::atomic<bool> open_{false};
  drivers::gpio::EdgeSelect edges_ = drivers::gpio::EdgeSelect::kBoth;
  std::string open_error_;
  pipeline::SpscRing<drivers::gpio::RawEdge> ring_{1024};
};

class FakeOutputLine final : public drivers::gpio::OutputLine {
 public:
  struct Change {
    bool high;
    std::int64_t t_mono_ns;
  };
  std::string describe() const override { return "fake GPIO output"; }
  std::string open() override;
  void close() override { open_ = false; }
  void set(bool high) override;
  [[nodiscard]] std::vector<Change> changes() const;

 private:
  mutable std::mutex mutex_;  // test fake: the test thread reads what the capture thread wrote
  std::vector<Change> changes_;
  bool open_ = false;
};

}  // namespace uvdar::fakes
