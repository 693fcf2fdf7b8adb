#pragma once
// A fixed set of frame buffers allocated at start, for sources that own their memory (the
// fake and replay cameras). acquire() is called by the producer thread only; release() may
// come from any stage, so each slot's ownership is one atomic flag: lock-free, and a double
// release is caught in debug builds.
#include <unistd.h>

#include <atomic>
#include <cassert>
#include <cstdint>
#include <memory>
#include <vector>

#include "pipeline/frame.hpp"

namespace uvdar::pipeline {

class FramePool final : public BufferReleaser {
 public:
  FramePool(std::size_t count, int width, int height)
      : width_(width), height_(height), in_use_(std::make_unique<std::atomic<bool>[]>(count)) {
    buffers_.resize(count);
    for (auto& b : buffers_) b.assign(std::size_t(width) * height, 0);
    for (std::size_t i = 0; i < count; ++i) in_use_[i].store(false);
  }

  // Returns a free slot index, or -1 if every buffer is still in the pipeline.
  int acquire() {
    for (std::size_t i = 0; i < buffers_.size(); ++i) {
      bool expected = false;
      if (in_use_[i].compare_exchange_strong(expected, true, std::memory_order_acquire))
        return static_cast<int>(i);
    }
    return -1;
  }
  void release(std::uint32_t index) override {
    [[maybe_unused]] const bool was = in_use_[index].exchange(false, std::memory_order_release);
    assert(was && "frame buffer released twice");
    if (release_fd_ >= 0) {
      const std::uint64_t one = 1;
      [[maybe_unused]] const auto n = ::write(release_fd_, &one, sizeof one);
    }
  }
  // An eventfd to signal on every release, for a producer that waits for a free buffer.
  void set_release_fd(int fd) { release_fd_ = fd; }
  [[nodiscard]] std::size_t free_count() const {
    std::size_t n = 0;
    for (std::size_t i = 0; i < buffers_.size(); ++i) n += !in_use_[i].load(std::memory_order_acquire);
    return n;
  }

  std::uint8_t* data(std::size_t index) { return buffers_[index].data(); }
  FrameView view(std::size_t index) const { return {buffers_[index].data(), width_, height_, width_}; }
  [[nodiscard]] std::size_t size() const { return buffers_.size(); }
  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }

 private:
  int width_, height_;
  std::vector<std::vector<std::uint8_t>> buffers_;
  std::unique_ptr<std::atomic<bool>[]> in_use_;
  int release_fd_ = -1;
};

}  // namespace uvdar::pipeline
