#include "daemon/detector_freeze_hook.hpp"

#include <cmath>
#include <cstdlib>
#include <thread>

namespace uvdar::daemon {

std::optional<double> freeze_detector_delay(std::string& error) {
  const char* text = std::getenv(kFreezeDetectorEnv);
  if (!text) return std::nullopt;
  char* end = nullptr;
  const double s = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(s) || s < 0) {
    error = std::string(kFreezeDetectorEnv) + "='" + text + "' must be a number of seconds >= 0 (unset it to run normally)";
    return std::nullopt;
  }
  return s;
}

DetectorFreezeHook::DetectorFreezeHook(double after_s, pipeline::FrameTap* next)
    : freeze_at_(std::chrono::steady_clock::now() +
                 std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(after_s))),
      next_(next) {}

bool DetectorFreezeHook::try_take(const pipeline::FrameHandle& frame) { return try_take_detected(frame, {}); }

bool DetectorFreezeHook::try_take_detected(const pipeline::FrameHandle& frame,
                                           const pipeline::TapDetections& detections) {
  if (std::chrono::steady_clock::now() >= freeze_at_)
    for (;;) std::this_thread::sleep_for(std::chrono::hours(1));  // the hang under test
  return next_ && next_->try_take_detected(frame, detections);
}

}  // namespace uvdar::daemon
