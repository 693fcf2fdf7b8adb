#pragma once
// The capture thread of one camera: one poll loop over the trigger clock's fd, the camera's
// fd and a stop fd. On each clock edge it software-triggers the camera; each frame the
// camera hands out gets its delivery time and goes to the pipeline, which never blocks
// (a full ring drops and counts). Missed edges and broken buffers are counted and simply
// not submitted: their sequence numbers are missing downstream, so they become erasures.
#include <atomic>
#include <mutex>
#include <string>
#include <thread>

#include "drivers/camera.hpp"
#include "drivers/gpio/trigger_output.hpp"
#include "drivers/trigger_clock.hpp"
#include "pipeline/camera_pipeline.hpp"
#include "protocol/wire.hpp"

namespace uvdar::daemon {

struct CaptureCounters {
  std::atomic<std::uint64_t> triggers{0};
  std::atomic<std::uint64_t> missed_triggers{0};
  std::atomic<std::uint64_t> frames{0};
  std::atomic<std::uint64_t> bad_frames{0};
  std::atomic<std::uint64_t> last_seq{0};
  std::atomic<protocol::CameraState> state{protocol::CameraState::kStopped};
  // Liveness for the watchdog: `loops` counts passes of the poll loops, which wake at least
  // twice a second, while `polling` is set. Not set while the camera starts (which may take
  // a while) or after the thread has ended.
  std::atomic<std::uint64_t> loops{0};
  std::atomic<bool> polling{false};
};

class CaptureLoop {
 public:
  // `output` (trigger = "output"): pulsed on every clock edge, polled beside the clock.
  CaptureLoop(drivers::Camera& camera, drivers::TriggerClock* clock, pipeline::CameraPipeline& pipeline,
              int realtime_priority, drivers::gpio::TriggerOutput* output = nullptr);
  ~CaptureLoop();
  // Starts the thread; with `gated`, the camera and clock start only after open_gate().
  void start(bool gated);
  void open_gate();
  void stop();

  [[nodiscard]] const CaptureCounters& counters() const { return counters_; }
  [[nodiscard]] drivers::CameraHealth camera_health() const { return camera_.health(); }
  // The latest camera event text (errors, disconnects), for the log and status.
  std::string take_event_message();

 private:
  void run(bool gated);
  bool submit(const pipeline::FrameHandle& h);
  void drain_camera();
  void read_edges();  // every edge the clock has, each handed to the output and the camera
  void note_event(const std::string& msg);

  drivers::Camera& camera_;
  drivers::TriggerClock* clock_;
  pipeline::CameraPipeline& pipeline_;
  drivers::gpio::TriggerOutput* output_;
  int realtime_priority_;
  int stop_fd_ = -1, gate_fd_ = -1;
  std::atomic<bool> running_{false};
  std::thread thread_;
  CaptureCounters counters_;
  bool have_edge_ = false;
  std::uint64_t last_edge_seq_ = 0;
  bool ended_ = false;
  std::mutex event_mutex_;  // guards event_message_; taken only on rare camera events
  std::string event_message_;
};

}  // namespace uvdar::daemon
