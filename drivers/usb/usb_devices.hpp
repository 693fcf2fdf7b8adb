#pragma once
// libusb for the USB cameras: finding Matrix Vision (VID 0x164c) and USB3 Vision devices,
// resetting a stuck one (the recovery path of a camera that stopped delivering), and a
// hotplug monitor that says when one arrives or leaves, so a lost camera is reopened as
// soon as it is back instead of at its next back-off step.
#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "drivers/usb/usb_bus.hpp"

struct libusb_context;
struct libusb_device;

namespace uvdar::drivers::usb {

inline constexpr std::uint16_t kMatrixVisionVid = 0x164c;

struct UsbCameraInfo {
  std::uint16_t vid = 0, pid = 0;
  int bus = 0, address = 0;
  bool usb3_vision = false;   // has a USB3 Vision control interface (class 0xEF, subclass 0x05)
  std::string serial;         // empty when the device could not be opened (permission)
  std::string open_error;     // why it could not be opened, with what to do
  [[nodiscard]] std::string describe() const;
};

// Matrix Vision and USB3 Vision devices on the bus, or an error line. The overloads
// without a bus use libusb.
std::vector<UsbCameraInfo> find_usb_cameras(std::string& error);
std::vector<UsbCameraInfo> find_usb_cameras(UsbBus& bus, std::string& error);

// Resets the camera with this serial (any VID if it is a USB3 Vision device). Empty on
// success, including when the device re-enumerated during the reset (libusb says
// NOT_FOUND: the caller reopens it); otherwise what went wrong.
std::string reset_usb_camera(const std::string& serial);
std::string reset_usb_camera(UsbBus& bus, const std::string& serial);

// What a hotplug event reports: a camera that arrived (described as find_usb_cameras
// does), any device that left (only its ids and address: it cannot be asked more), or
// nothing for an arrival that is not a camera.
std::optional<UsbCameraInfo> hotplug_event_info(UsbDevice& device, bool arrived);

// Calls on_change(arrived, info) from its own thread for camera devices arriving and
// leaving. start() says why hotplug is unavailable (no libusb support, no permission).
class HotplugMonitor {
 public:
  using Callback = std::function<void(bool arrived, const UsbCameraInfo& info)>;
  HotplugMonitor() = default;
  ~HotplugMonitor();
  HotplugMonitor(const HotplugMonitor&) = delete;
  HotplugMonitor& operator=(const HotplugMonitor&) = delete;
  std::string start(Callback on_change);
  void stop();

 private:
  void handle(bool arrived, libusb_device* dev);
  libusb_context* ctx_ = nullptr;
  int handle_ = 0;
  bool registered_ = false;
  std::atomic<bool> running_{false};
  std::thread thread_;
  Callback callback_;
  friend int hotplug_trampoline(libusb_context*, libusb_device*, int, void*);
};

}  // namespace uvdar::drivers::usb
