#pragma once
// Records a camera's frames to the recording format while the daemon runs. It is a
// pipeline FrameTap: the detector thread offers each frame after detection, the recorder
// takes it only if its queue has room (never blocking the pipeline; refusals are counted
// by the pipeline) and writes it on its own thread, then releases the buffer.
#include <atomic>
#include <string>
#include <thread>

#include "drivers/recording.hpp"
#include "pipeline/camera_pipeline.hpp"
#include "pipeline/doorbell.hpp"
#include "pipeline/spsc_ring.hpp"

namespace uvdar::drivers {

class Recorder final : public pipeline::FrameTap {
 public:
  explicit Recorder(std::size_t queue = 16) : queue_(queue) {}
  ~Recorder() override { stop(); }
  std::string start(const std::string& dir);
  void stop();
  bool try_take(const pipeline::FrameHandle& frame) override;
  [[nodiscard]] std::uint64_t written() const { return written_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t errors() const { return errors_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::string last_error() const;

 private:
  void loop();
  RecordingWriter writer_;
  pipeline::SpscRing<pipeline::FrameHandle> queue_;
  pipeline::Doorbell bell_;
  std::atomic<bool> running_{false};
  std::thread thread_;
  std::atomic<std::uint64_t> written_{0}, errors_{0};
  std::string last_error_;  // written by the recorder thread, read after stop()
};

}  // namespace uvdar::drivers
