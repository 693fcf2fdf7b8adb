#pragma once
// One camera's processing chain, each stage on its own thread:
//
//   capture (caller) --ring--> detector --ring--> tracker/decoder --ring--> results (caller)
//                                  ^                    |
//                                  +--- predictions ----+   (PredictionFeed)
//
// Rings are bounded SPSC rings of in-place slots; no stage ever blocks its producer: a full
// ring drops the frame (counted), and because every frame carries its trigger sequence
// number, the drop reaches the decoder as a gap, i.e. as erasures. Consumers spin briefly
// and then sleep on a futex doorbell. In steady state nothing here allocates, locks or logs.
//
// Each frame is detected with the predictions moved to that frame (PredictionFeed). Before
// its ROI stage the detector waits until the tracker has tracked the frame before: the
// reports are then a function of the input frames alone, run to run. In lossless mode (the
// bench, uvdar-bench, and a replay at speed 0) always; live only while the frame ring has
// room, so that the wait never costs a frame: a live pipeline's reports depend on the
// scheduling only when it drops frames anyway.
#include <Eigen/Core>
#include <atomic>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "pipeline/adaptive_detector.hpp"
#include "pipeline/blink_discovery.hpp"
#include "pipeline/camera_model.hpp"
#include "pipeline/code_book.hpp"
#include "pipeline/com_receiver.hpp"
#include "pipeline/detections.hpp"
#include "pipeline/doorbell.hpp"
#include "pipeline/frame.hpp"
#include "pipeline/prediction_feed.hpp"
#include "pipeline/spsc_ring.hpp"
#include "pipeline/static_detector.hpp"
#include "pipeline/tracker.hpp"

namespace uvdar::pipeline {

struct TrackReport {
  std::uint32_t track_id = 0;
  std::int16_t signal = -1;   // -1 unknown
  std::int16_t target = -1;   // drone id (signal / ids_per_target), -1 unknown
  float confidence = 0;
  float x = 0, y = 0;
  std::array<float, 3> bearing_camera{};
  std::array<float, 3> bearing_body{};
  std::uint16_t peak = 0;
  bool predicted = false;     // not detected in this frame
  std::uint32_t age_frames = 0;
  float probe_amplitude = 0;  // soft bits: the light measured at the prediction (0 = none)
  float probe_noise = 0;
};

struct FrameResult {
  FrameMeta meta;
  bool gap_before = false;    // at least one trigger sequence number skipped before this one
  std::uint32_t points = 0;   // spots the detector found in this frame
  std::uint32_t count = 0;
  std::array<TrackReport, kMaxTracks> tracks{};
  // Messages (UVDAR-COM and ours) completed in this frame, per target: docs/com.md.
  FrameMessages messages;
};

// Monotonic counters, written by the stage threads, read by anyone (relaxed).
struct PipelineCounters {
  std::atomic<std::uint64_t> frames_in{0};
  std::atomic<std::uint64_t> drops_capture{0};  // capture -> detector ring full
  std::atomic<std::uint64_t> drops_detect{0};   // detector -> tracker ring full
  std::atomic<std::uint64_t> drops_report{0};   // tracker -> results ring full
  std::atomic<std::uint64_t> frames_tracked{0};
  std::atomic<std::uint64_t> gaps{0};           // trigger sequence jumps seen by the tracker
  std::atomic<std::uint64_t> points_truncated{0};
  // Frames no tap took: with a recorder, frames it could not record (those the live view
  // held too are its LiveViewTap::next_refused); without one, every frame the live view skipped.
  std::atomic<std::uint64_t> tap_drops{0};
  std::atomic<std::uint32_t> active_tracks{0};
  std::atomic<std::uint64_t> detector_loops{0}; // liveness, for the watchdog
  std::atomic<std::uint64_t> tracker_loops{0};
};

// What the detector found in the frame it offers to a tap: valid only during the call (the
// detections live in a ring slot the tracker is about to read; the ROIs in the detector).
struct TapDetections {
  const DetectedFrame* detected = nullptr;
  std::span<const AdaptiveDetector::Roi> rois;  // empty unless this frame had ROIs
};

// Optional consumer of the raw frames (the recorder, the live view). try_take() returning
// true means the tap now owns the frame and will release it; it must not block, allocate
// or lock: it runs on the detector thread, once per frame.
class FrameTap {
 public:
  virtual ~FrameTap() = default;
  virtual bool try_take(const FrameHandle& frame) = 0;
  // The pipeline calls this one; a tap that also shows the detections overrides it.
  virtual bool try_take_detected(const FrameHandle& frame, const TapDetections& detections) {
    (void)detections;
    return try_take(frame);
  }
};

struct CameraPipelineConfig {
  std::uint16_t camera_id = 0;
  int width = 752, height = 480;
  StaticDetectorParams detector;
  // static alone, or static + tracking-driven ROIs (the thesis' otsu / kl, or our local:
  // the default, since the bench shows it best: docs/bench.md)
  DetectorMode detector_mode = DetectorMode::kLocal;
  AdaptiveParams adaptive;
  std::vector<std::uint8_t> mask;  // width*height, 0 = ignore; empty = none
  TrackerParams tracker;
  DecoderParams decoder;
  int ids_per_target = 4;          // UVDAR: target = signal / 4
  ComParams com;                   // message receiver (its ids_per_target is set from above)
  Eigen::Matrix3d body_from_camera = Eigen::Matrix3d::Identity();
  std::size_t frame_ring = 4, detection_ring = 4, result_ring = 16;
  int spin_iterations = 2000;      // before a consumer sleeps
  int realtime_priority = 0;       // SCHED_FIFO for detector and tracker threads; 0 = off
  // Stages wait for room instead of dropping, and the detector waits for the predictions
  // from the previous frame (replay as fast as possible, the bench): reproducible reports.
  // Never for a live camera: a real-time producer must not be held up by a slow consumer.
  bool lossless = false;
};

class CameraPipeline {
 public:
  CameraPipeline(CameraPipelineConfig config, const CodeBook& codes,
                 std::shared_ptr<const CameraModel> model);
  ~CameraPipeline();
  CameraPipeline(const CameraPipeline&) = delete;
  CameraPipeline& operator=(const CameraPipeline&) = delete;

  // Starts the stage threads. Returns warnings (e.g. no real-time priority), never fails.
  std::string start();
  void stop();

  // Capture side (one thread). Never blocks: on a full ring the frame is released, counted
  // and false returned. An end-of-stream handle (and, when lossless, any frame) is not
  // dropped but refused: false, still owned by the caller, who retries.
  bool submit(const FrameHandle& frame);

  // Result side (one thread): read front(), then pop(). `notify` runs on the tracker thread
  // after each new result (keep it to a syscall like an eventfd write).
  SpscRing<FrameResult>& results() { return results_; }
  void set_result_notifier(void (*notify)(void*), void* ctx) { notify_ = notify; notify_ctx_ = ctx; }
  void set_tap(FrameTap* tap) { tap_ = tap; }

  [[nodiscard]] const PipelineCounters& counters() const { return counters_; }
  [[nodiscard]] std::uint16_t camera_id() const { return config_.camera_id; }
  [[nodiscard]] bool lossless() const { return config_.lossless; }
  [[nodiscard]] const CameraModel& model() const { return *model_; }
  // Tracker thread only (or after stop()).
  [[nodiscard]] const ComCounters& com_counters() const { return messages_.counters(); }

 private:
  void detector_loop();
  void tracker_loop();
  void fill_result(const DetectedFrame& d, FrameResult& r);
  template <typename T>
  T* reserve_waiting(SpscRing<T>& ring);

  CameraPipelineConfig config_;
  std::shared_ptr<const CameraModel> model_;
  StaticDetector detector_;
  AdaptiveDetector adaptive_;
  BlinkDiscovery discovery_;  // local mode: dim LEDs no track leads to
  Tracker tracker_;
  MessageReceiver messages_;
  FrameMessages messages_dropped_;  // where a frame's messages go when its report is dropped
  SpscRing<FrameHandle> frames_;
  SpscRing<DetectedFrame> detections_;
  SpscRing<FrameResult> results_;
  Doorbell frames_bell_, detections_bell_;
  PredictionFeed feedback_;
  PipelineCounters counters_;
  FrameTap* tap_ = nullptr;
  void (*notify_)(void*) = nullptr;
  void* notify_ctx_ = nullptr;
  std::atomic<bool> running_{false};
  std::thread detector_thread_, tracker_thread_;
  std::string thread_warnings_;
  std::uint64_t last_forwarded_seq_ = 0;  // detector-owned: the newest frame sent to the tracker
  bool forwarded_any_ = false;
  std::uint64_t last_tracked_seq_ = 0;
  bool tracked_any_ = false;
};

}  // namespace uvdar::pipeline
