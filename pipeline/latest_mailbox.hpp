#pragma once
// Latest-value mailbox (triple buffer): the tracker publishes its predictions for the next
// frame, the detector takes the newest one; the mailbox never makes either wait (the wait
// of lossless replay is PredictionFeed's, on a doorbell beside it). Chosen over
// a seqlock because it is race-free in the C++ memory model (ThreadSanitizer-clean) at the
// cost of two extra slots.
#include <atomic>
#include <cstdint>

namespace uvdar::pipeline {

template <typename T>
class LatestMailbox {
 public:
  // Writer: fill the slot returned by write_slot(), then publish().
  T& write_slot() { return slots_[back_]; }
  void publish() {
    const std::uint32_t prev = middle_.exchange(back_ | kFresh, std::memory_order_acq_rel);
    back_ = prev & kIndexMask;
  }

  // Reader: returns the newest published value, or nullptr if nothing new since last time
  // (`latest()` keeps returning the last one taken).
  const T* take_new() {
    if (!(middle_.load(std::memory_order_acquire) & kFresh)) return nullptr;
    const std::uint32_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndexMask;
    has_value_ = true;
    return &slots_[front_];
  }
  const T* latest() {
    take_new();
    return has_value_ ? &slots_[front_] : nullptr;
  }

 private:
  static constexpr std::uint32_t kFresh = 0x4;
  static constexpr std::uint32_t kIndexMask = 0x3;
  T slots_[3]{};
  std::uint32_t back_ = 0;                  // writer-owned
  std::atomic<std::uint32_t> middle_{1};    // shared
  std::uint32_t front_ = 2;                 // reader-owned
  bool has_value_ = false;
};

}  // namespace uvdar::pipeline
