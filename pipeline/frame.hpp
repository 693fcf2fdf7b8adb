#pragma once
// A frame as the pipeline sees it: a view of a buffer owned by whoever produced it (a
// driver's stream buffer, a pool slot), plus the trigger metadata. Nothing in the pipeline
// copies the pixels; the last stage that needs them hands the buffer back through its
// BufferReleaser.
#include <cstdint>

namespace uvdar::pipeline {

enum class BufferStatus : std::uint8_t { kComplete, kIncomplete, kLost };

struct FrameMeta {
  std::uint16_t camera_id = 0;
  std::uint64_t trigger_seq = 0;       // running count of clock edges; a gap = missed trigger
  std::int64_t t_trigger_mono_ns = 0;  // CLOCK_MONOTONIC of the edge (kernel-style stamp)
  std::int64_t t_trigger_real_ns = 0;  // CLOCK_REALTIME of the same instant
  std::int64_t t_delivered_mono_ns = 0;  // when the frame entered the pipeline
  std::uint32_t exposure_us = 0;
  BufferStatus status = BufferStatus::kComplete;
  bool end_of_stream = false;          // no pixels: the source has ended after the last frame
};

struct FrameView {
  const std::uint8_t* data = nullptr;  // Mono8 pixels, row-major
  int width = 0;
  int height = 0;
  int stride = 0;                      // bytes per row
  [[nodiscard]] const std::uint8_t* row(int y) const { return data + std::size_t(y) * stride; }
};

// Hands a buffer back to its owner. Implementations must accept release() from any thread.
class BufferReleaser {
 public:
  virtual ~BufferReleaser() = default;
  virtual void release(std::uint32_t buffer_index) = 0;
};

struct FrameHandle {
  FrameView view;
  FrameMeta meta;
  BufferReleaser* releaser = nullptr;
  std::uint32_t buffer_index = 0;

  void release() const {
    if (releaser) releaser->release(buffer_index);
  }
};

}  // namespace uvdar::pipeline
