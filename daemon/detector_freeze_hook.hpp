#pragma once
// Test hook (never for production): UVDAR_TEST_FREEZE_DETECTOR_AFTER_S=<seconds> makes every
// camera's detector thread hang for good that long after start, as a stuck detector would.
// The watchdog then stops being petted and systemd restarts the service; the systemd boot
// test (tests/systemd/boot_test.sh) checks exactly that.
//
// It works as the pipeline's frame tap, which the detector thread calls once per frame, and
// passes frames on to the real taps (live view, recorder) until it freezes.
#include <atomic>
#include <chrono>
#include <optional>
#include <string>

#include "pipeline/camera_pipeline.hpp"

namespace uvdar::daemon {

inline constexpr const char* kFreezeDetectorEnv = "UVDAR_TEST_FREEZE_DETECTOR_AFTER_S";

// The delay the environment asks for: nullopt when unset; an error for a value that is not a
// finite number of seconds >= 0.
std::optional<double> freeze_detector_delay(std::string& error);

class DetectorFreezeHook final : public pipeline::FrameTap {
 public:
  DetectorFreezeHook(double after_s, pipeline::FrameTap* next);
  bool try_take(const pipeline::FrameHandle& frame) override;
  bool try_take_detected(const pipeline::FrameHandle& frame, const pipeline::TapDetections& detections) override;

 private:
  std::chrono::steady_clock::time_point freeze_at_;
  pipeline::FrameTap* next_;
};

}  // namespace uvdar::daemon
