#include "drivers/usb/usb_devices.hpp"

#include <libusb-1.0/libusb.h>

#include <cstdio>

namespace uvdar::drivers::usb {

int hotplug_trampoline(libusb_context*, libusb_device* dev, int event, void* self);

namespace {

bool has_u3v_interface(libusb_device* dev) {
  libusb_config_descriptor* cfg = nullptr;
  if (libusb_get_active_config_descriptor(dev, &cfg) != 0 || !cfg) return false;
  bool found = false;
  for (int i = 0; i < cfg->bNumInterfaces && !found; ++i)
    for (int a = 0; a < cfg->interface[i].num_altsetting && !found; ++a) {
      const libusb_interface_descriptor& d = cfg->interface[i].altsetting[a];
      found = d.bInterfaceClass == 0xEF && d.bInterfaceSubClass == 0x05;  // USB3 Vision
    }
  libusb_free_config_descriptor(cfg);
  return found;
}

std::string open_hint(int rc) {
  if (rc == LIBUSB_ERROR_ACCESS)
    return "permission denied: install udev/60-uvdar-rx.rules (group plugdev) or run as a member of it";
  return libusb_strerror(rc);
}

// Fills info for a camera device; false if the device is not a camera.
bool describe_device(libusb_device* dev, UsbCameraInfo& info) {
  libusb_device_descriptor d{};
  if (libusb_get_device_descriptor(dev, &d) != 0) return false;
  info.vid = d.idVendor;
  info.pid = d.idProduct;
  info.bus = libusb_get_bus_number(dev);
  info.address = libusb_get_device_address(dev);
  info.usb3_vision = has_u3v_interface(dev);
  if (info.vid != kMatrixVisionVid && !info.usb3_vision) return false;
  libusb_device_handle* h = nullptr;
  if (const int rc = libusb_open(dev, &h); rc != 0) {
    info.open_error = open_hint(rc);
    return true;
  }
  unsigned char buf[128] = {};
  if (d.iSerialNumber && libusb_get_string_descriptor_ascii(h, d.iSerialNumber, buf, sizeof buf) > 0)
    info.serial = reinterpret_cast<const char*>(buf);
  libusb_close(h);
  return true;
}

}  // namespace

std::string UsbCameraInfo::describe() const {
  char buf[96];
  std::snprintf(buf, sizeof buf, "usb %03d:%03d %04x:%04x%s", bus, address, vid, pid,
                usb3_vision ? " USB3 Vision" : (vid == kMatrixVisionVid ? " Matrix Vision (USB2: needs mvIMPACT)" : ""));
  std::string s = buf;
  if (!serial.empty()) s += " serial " + serial;
  if (!open_error.empty()) s += " (cannot open: " + open_error + ")";
  return s;
}

std::vector<UsbCameraInfo> find_usb_cameras(std::string& error) {
  std::vector<UsbCameraInfo> out;
  libusb_context* ctx = nullptr;
  if (const int rc = libusb_init(&ctx); rc != 0) {
    error = std::string("libusb: cannot initialise: ") + libusb_strerror(rc);
    return out;
  }
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  if (n < 0) error = std::string("libusb: cannot list devices: ") + libusb_strerror(int(n));
  for (ssize_t i = 0; i < n; ++i) {
    UsbCameraInfo info;
    if (describe_device(list[i], info)) out.push_back(info);
  }
  if (list) libusb_free_device_list(list, 1);
  libusb_exit(ctx);
  return out;
}

std::string reset_usb_camera(const std::string& serial) {
  libusb_context* ctx = nullptr;
  if (const int rc = libusb_init(&ctx); rc != 0) return std::string("libusb: cannot initialise: ") + libusb_strerror(rc);
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  std::string result = "no USB camera with serial '" + serial + "' on the bus";
  for (ssize_t i = 0; i < n; ++i) {
    UsbCameraInfo info;
    if (!describe_device(list[i], info) || info.serial != serial) continue;
    libusb_device_handle* h = nullptr;
    if (const int rc = libusb_open(list[i], &h); rc != 0) {
      result = "cannot open " + info.describe() + " to reset it: " + open_hint(rc);
      break;
    }
    const int rc = libusb_reset_device(h);
    // NOT_FOUND: the device re-enumerated (a new address); the caller reopens it anyway.
    result = rc == 0 || rc == LIBUSB_ERROR_NOT_FOUND ? std::string() : std::string("libusb_reset_device: ") + libusb_strerror(rc);
    libusb_close(h);
    break;
  }
  if (list) libusb_free_device_list(list, 1);
  libusb_exit(ctx);
  return result;
}

namespace {
int LIBUSB_CALL hotplug_callback(libusb_context* ctx, libusb_device* dev, libusb_hotplug_event event, void* self) {
  return hotplug_trampoline(ctx, dev, int(event), self);
}
}  // namespace

int hotplug_trampoline(libusb_context*, libusb_device* dev, int event, void* self) {
  static_cast<HotplugMonitor*>(self)->handle(event == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED, dev);
  return 0;  // stay registered
}

void HotplugMonitor::handle(bool arrived, libusb_device* dev) {
  UsbCameraInfo info;
  libusb_device_descriptor d{};
  if (libusb_get_device_descriptor(dev, &d) != 0) return;
  if (arrived) {
    if (!describe_device(dev, info)) return;
  } else {
    // A device that left cannot be opened or asked for its configuration any more.
    info.vid = d.idVendor;
    info.pid = d.idProduct;
    info.bus = libusb_get_bus_number(dev);
    info.address = libusb_get_device_address(dev);
  }
  if (callback_) callback_(arrived, info);
}

HotplugMonitor::~HotplugMonitor() { stop(); }

std::string HotplugMonitor::start(Callback on_change) {
  if (running_) return {};
  callback_ = std::move(on_change);
  if (const int rc = libusb_init(&ctx_); rc != 0) return std::string("libusb: cannot initialise: ") + libusb_strerror(rc);
  if (!libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
    libusb_exit(ctx_);
    ctx_ = nullptr;
    return "libusb has no hotplug support here: lost USB cameras are reopened on the back-off timer only";
  }
  // Every device: USB3 Vision is an interface class, which the hotplug filter cannot match.
  const int rc = libusb_hotplug_register_callback(
      ctx_, LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT, LIBUSB_HOTPLUG_NO_FLAGS,
      LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY, hotplug_callback, this, &handle_);
  if (rc != 0) {
    libusb_exit(ctx_);
    ctx_ = nullptr;
    return std::string("libusb hotplug registration failed: ") + libusb_strerror(rc);
  }
  registered_ = true;
  running_ = true;
  thread_ = std::thread([this] {
    while (running_.load()) {
      timeval tv{0, 200'000};  // wake to notice stop()
      libusb_handle_events_timeout_completed(ctx_, &tv, nullptr);
    }
  });
  return {};
}

void HotplugMonitor::stop() {
  if (running_.exchange(false) && thread_.joinable()) thread_.join();
  if (ctx_) {
    if (registered_) libusb_hotplug_deregister_callback(ctx_, handle_);
    registered_ = false;
    libusb_exit(ctx_);
    ctx_ = nullptr;
  }
}

}  // namespace uvdar::drivers::usb
