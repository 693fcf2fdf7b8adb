#pragma once
// The camera seam. A camera is configured through a negotiated settings struct (validate()
// says Valid / Adjusted with what changed / Invalid), started, and then hands out frames as
// views of its own buffers (no copy) with the trigger metadata filled in. Errors and
// disconnects come out of acquire() as events; nothing is thrown across threads.
//
// Thread-bound: configure/start/stop from the owner; trigger()/acquire()/event_fd() from
// the capture thread. FrameHandle::release() may be called from any thread.
#include <any>
#include <cstdint>
#include <string>
#include <vector>

#include "drivers/trigger_clock.hpp"
#include "pipeline/frame.hpp"

namespace uvdar::drivers {

enum class TriggerMode : std::uint8_t {
  kFreeRun,   // the camera runs at frame_rate_hz; frames numbered by the camera's counter
  kSoftware,  // the daemon commands each frame on a clock edge
  kHardware,  // the clock is wired to the camera's trigger input; frames paired with edges
  kOutput,    // the daemon pulses a GPIO output wired to the camera's trigger input, timed
              // from the clock; frames paired with edges as in kHardware
};

// Whether the camera's trigger input is driven (by the clock or by the daemon's pulse).
inline bool externally_triggered(TriggerMode m) { return m == TriggerMode::kHardware || m == TriggerMode::kOutput; }

struct Roi {
  int x = 0, y = 0, width = 0, height = 0;  // width/height 0 = full sensor
};

struct CameraSettings {
  std::string pixel_format = "Mono8";
  Roi roi;
  double exposure_us = 1000;
  double gain_db = 0;
  TriggerMode trigger = TriggerMode::kSoftware;
  std::string trigger_source = "Line0";
  std::string trigger_activation = "FallingEdge";
  double frame_rate_hz = 60;  // free-run rate
  double trigger_rate_hz = 60;  // the trigger clock's rate (pairing frames with edges)
};

struct Validation {
  enum class Status : std::uint8_t { kValid, kAdjusted, kInvalid };
  Status status = Status::kValid;
  std::vector<std::string> notes;  // what was adjusted, or why it is invalid
  void adjusted(std::string what) {
    if (status == Status::kValid) status = Status::kAdjusted;
    notes.push_back(std::move(what));
  }
  void invalid(std::string why) {
    status = Status::kInvalid;
    notes.push_back(std::move(why));
  }
};

enum class CameraEventKind : std::uint8_t { kError, kDisconnected, kReconnected, kEndOfStream };
struct CameraEvent {
  CameraEventKind kind = CameraEventKind::kError;
  std::string message;
};

// Counters a backend keeps beyond frames and bad frames, for the status message. Read
// from another thread: backends keep them in atomics.
struct CameraHealth {
  std::uint64_t reopens = 0;              // the camera was lost and opened again
  std::uint64_t usb_resets = 0;           // USB resets on the way
  std::uint64_t frames_without_edge = 0;  // hardware trigger: a frame no edge explains
  std::uint64_t edges_without_frame = 0;  // hardware trigger: an edge whose frame never came
};

enum class AcquireResult : std::uint8_t { kNothing, kFrame, kBadFrame, kEvent };

class Camera {
 public:
  virtual ~Camera() = default;
  virtual std::string describe() const = 0;
  // Clamps `s` to what the camera can do and says what changed.
  virtual Validation validate(CameraSettings& s) const = 0;
  virtual std::string configure(const CameraSettings& s) = 0;  // error text, empty on success
  virtual std::string start() = 0;
  virtual void stop() = 0;
  // Software trigger: expose one frame for this edge (no-op in other modes).
  virtual void trigger(const ClockEdge& edge) { (void)edge; }
  // Readable when acquire() may have something.
  virtual int event_fd() const = 0;
  // kFrame: `frame` is filled and owned by the caller until released. kBadFrame: `frame`
  // has the metadata of a broken buffer (already released): a gap, counted. kEvent: `event`.
  virtual AcquireResult acquire(pipeline::FrameHandle& frame, CameraEvent& event) = 0;
  virtual int width() const = 0;
  virtual int height() const = 0;
  [[nodiscard]] virtual CameraHealth health() const { return {}; }
  // Whether frames need a clock edge first (the capture loop polls the clock only then).
  virtual bool wants_clock() const { return true; }
};

struct CameraSpec {
  std::uint16_t id = 0;
  std::string backend = "fake";
  CameraSettings settings;
  std::size_t buffers = 8;  // frame buffers the camera allocates at start
  std::any options;         // backend-specific, filled by the config loader
};

}  // namespace uvdar::drivers
