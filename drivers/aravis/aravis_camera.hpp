#pragma once
// GenICam cameras (GigE Vision and USB3 Vision, mvBlueFOX3 included) through Aravis 0.8.
//
// - Opened by device id ("Aravis-Fake-GV01"), serial ("GV01", found by discovery, since
//   Aravis cannot open by serial alone) or address ("192.168.1.20").
// - Mono8 frames go to the pipeline zero-copy: the FrameHandle points into the Aravis
//   buffer, and release() pushes that buffer back into the stream. Mono10/12/16 (unpacked)
//   are shifted to 8 bits into a pool buffer (the pipeline is 8-bit) and the Aravis buffer
//   goes back at once.
// - Trigger modes: software (TriggerSoftware on each clock edge), hardware and output (the
//   clock or the daemon's pulse on TriggerSource, frames paired with the GPIO edges by
//   time), free-run (frame rate set, frames numbered by the camera's frame id). The frame
//   rate is set before the trigger: setting it clears the trigger configuration.
// - Incomplete and timed-out buffers are counted and become gaps, never dark frames.
// - Device loss (Aravis "control-lost", or no frame for stall_timeout while the camera
//   should deliver) starts a reopen thread that retries with exponential back-off (and
//   first resets a USB camera through libusb), while the capture loop and the rest of the
//   daemon keep running. The capture thread never blocks on the reopen.
#include <memory>
#include <string>
#include <vector>

#include "drivers/backend_registry.hpp"
#include "drivers/camera.hpp"

namespace uvdar::drivers::aravis {

struct AravisOptions {
  std::string device;                // id, serial or address; empty = the first camera found
  int packet_size = 8000;            // GigE Vision stream packet size; 0 = negotiate
  int socket_buffer_bytes = 4 << 20; // GigE Vision stream socket buffer
  double expected_latency_us = 0;    // edge -> frame arrival, for pairing; 0 = estimate
  double stall_timeout_ms = 2000;    // no frame this long while one is due = device lost
  double reopen_min_ms = 250;        // reopen back-off: first wait, doubled up to max
  double reopen_max_ms = 8000;
  bool usb_reset_on_stall = true;    // USB3 Vision: libusb_reset_device before reopening
};

std::unique_ptr<Camera> make_aravis_camera(const CameraSpec& spec, std::string& error);

// "id  model  serial  address  protocol" for every camera Aravis discovers (takes ~1 s).
std::vector<std::string> list_aravis_cameras();

// Registers camera "aravis".
void register_aravis_backend(BackendRegistry& registry);

}  // namespace uvdar::drivers::aravis
