#pragma once
// V4L2 capture for the global-shutter mono sensor modules common on drones (MIPI CSI-2
// sensors with a kernel driver, UVC cameras): mmap streaming of GREY, Y10, Y12 or Y16,
// exposure and gain through the standard controls, the driver's buffer timestamps, and
// the sensor driver's external-trigger control where it has one (found by name, since
// there is no standard control for it).
//
// GREY frames go to the pipeline zero-copy (the handle points into the mmap'd buffer and
// release() queues it back); 10/12/16-bit frames are shifted to 8 bits into a pool buffer.
// Frames flagged V4L2_BUF_FLAG_ERROR or short are counted and become gaps. A vanished
// device (ENODEV) is reported and reopened with back-off.
//
// Tested through the V4l2Io seam only (see docs/hardware.md).
#include <memory>
#include <string>

#include "drivers/backend_registry.hpp"
#include "drivers/camera.hpp"
#include "drivers/v4l2/v4l2_io.hpp"

namespace uvdar::drivers::v4l2 {

struct V4l2Options {
  std::string device = "/dev/video0";
  // The sensor driver's trigger control, by name as `v4l2-ctl -l` prints it (e.g.
  // "trigger_mode"), and the values that select external trigger and free-run.
  std::string trigger_control;
  int trigger_control_on = 1;
  int trigger_control_off = 0;
  double reopen_min_ms = 250;
  double reopen_max_ms = 8000;
  std::shared_ptr<V4l2Io> io;  // null = the kernel
};

std::unique_ptr<Camera> make_v4l2_camera(const CameraSpec& spec, std::string& error);

// "/dev/videoN: card (driver), mono formats" for every capture device, or why not.
std::vector<std::string> list_v4l2_devices(V4l2Io& io);
// The same for these device paths (the glob above is the only part not behind the seam).
std::vector<std::string> list_v4l2_devices(V4l2Io& io, const std::vector<std::string>& paths);

// Registers camera "v4l2".
void register_v4l2_backend(BackendRegistry& registry);

}  // namespace uvdar::drivers::v4l2
