#include "drivers/usb/usb_devices.hpp"

#include <libusb-1.0/libusb.h>

#include <cstdio>
#include <memory>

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

class LibusbDevice final : public UsbDevice {
 public:
  explicit LibusbDevice(libusb_device* dev) : dev_(libusb_ref_device(dev)) {}
  ~LibusbDevice() override {
    close();
    libusb_unref_device(dev_);
  }
  LibusbDevice(const LibusbDevice&) = delete;
  LibusbDevice& operator=(const LibusbDevice&) = delete;

  bool descriptor(UsbDescriptor& out) override {
    libusb_device_descriptor d{};
    if (libusb_get_device_descriptor(dev_, &d) != 0) return false;
    out.vid = d.idVendor;
    out.pid = d.idProduct;
    out.bus = libusb_get_bus_number(dev_);
    out.address = libusb_get_device_address(dev_);
    out.serial_index = d.iSerialNumber;
    return true;
  }
  bool usb3_vision() override { return has_u3v_interface(dev_); }
  std::string open() override {
    if (handle_) return {};
    const int rc = libusb_open(dev_, &handle_);
    if (rc == 0) return {};
    handle_ = nullptr;
    return open_hint(rc);
  }
  std::string string_descriptor(std::uint8_t index) override {
    unsigned char buf[128] = {};
    if (!handle_ || libusb_get_string_descriptor_ascii(handle_, index, buf, sizeof buf) <= 0) return {};
    return reinterpret_cast<const char*>(buf);
  }
  ResetOutcome reset(std::string& error) override {
    if (!handle_) {
      error = "libusb_reset_device: the device is not open";
      return ResetOutcome::kFailed;
    }
    const int rc = libusb_reset_device(handle_);
    if (rc == 0) return ResetOutcome::kDone;
    if (rc == LIBUSB_ERROR_NOT_FOUND) return ResetOutcome::kReenumerated;
    error = std::string("libusb_reset_device: ") + libusb_strerror(rc);
    return ResetOutcome::kFailed;
  }
  void close() override {
    if (handle_) libusb_close(handle_);
    handle_ = nullptr;
  }

 private:
  libusb_device* dev_;
  libusb_device_handle* handle_ = nullptr;
};

class LibusbBus final : public UsbBus {
 public:
  explicit LibusbBus(libusb_context* ctx) : ctx_(ctx) {}
  ~LibusbBus() override { libusb_exit(ctx_); }
  LibusbBus(const LibusbBus&) = delete;
  LibusbBus& operator=(const LibusbBus&) = delete;

  std::string devices(std::vector<std::unique_ptr<UsbDevice>>& out) override {
    libusb_device** list = nullptr;
    const ssize_t n = libusb_get_device_list(ctx_, &list);
    if (n < 0) return std::string("libusb: cannot list devices: ") + libusb_strerror(int(n));
    for (ssize_t i = 0; i < n; ++i) out.push_back(std::make_unique<LibusbDevice>(list[i]));
    libusb_free_device_list(list, 1);  // each LibusbDevice holds its own reference
    return {};
  }

 private:
  libusb_context* ctx_;
};

// Fills info for a camera device; false if the device is not a camera.
bool describe_device(UsbDevice& dev, UsbCameraInfo& info) {
  UsbDescriptor d;
  if (!dev.descriptor(d)) return false;
  info.vid = d.vid;
  info.pid = d.pid;
  info.bus = d.bus;
  info.address = d.address;
  info.usb3_vision = dev.usb3_vision();
  if (info.vid != kMatrixVisionVid && !info.usb3_vision) return false;
  if (std::string why = dev.open(); !why.empty()) {
    info.open_error = std::move(why);
    return true;
  }
  if (d.serial_index) info.serial = dev.string_descriptor(d.serial_index);
  dev.close();
  return true;
}

}  // namespace

std::unique_ptr<UsbBus> make_libusb_bus(std::string& error) {
  libusb_context* ctx = nullptr;
  if (const int rc = libusb_init(&ctx); rc != 0) {
    error = std::string("libusb: cannot initialise: ") + libusb_strerror(rc);
    return nullptr;
  }
  return std::make_unique<LibusbBus>(ctx);
}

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
  const auto bus = make_libusb_bus(error);
  if (!bus) return {};
  return find_usb_cameras(*bus, error);
}

std::vector<UsbCameraInfo> find_usb_cameras(UsbBus& bus, std::string& error) {
  std::vector<UsbCameraInfo> out;
  std::vector<std::unique_ptr<UsbDevice>> devices;
  if (std::string e = bus.devices(devices); !e.empty()) error = std::move(e);
  for (const auto& dev : devices) {
    UsbCameraInfo info;
    if (describe_device(*dev, info)) out.push_back(info);
  }
  return out;
}

std::string reset_usb_camera(const std::string& serial) {
  std::string error;
  const auto bus = make_libusb_bus(error);
  if (!bus) return error;
  return reset_usb_camera(*bus, serial);
}

std::string reset_usb_camera(UsbBus& bus, const std::string& serial) {
  std::vector<std::unique_ptr<UsbDevice>> devices;
  std::string result = bus.devices(devices);
  if (result.empty()) result = "no USB camera with serial '" + serial + "' on the bus";
  for (const auto& dev : devices) {
    UsbCameraInfo info;
    if (!describe_device(*dev, info) || info.serial != serial) continue;
    if (std::string why = dev->open(); !why.empty()) {
      result = "cannot open " + info.describe() + " to reset it: " + why;
      break;
    }
    std::string why;
    result = dev->reset(why) == ResetOutcome::kFailed ? why : std::string();
    dev->close();
    break;
  }
  return result;
}

std::optional<UsbCameraInfo> hotplug_event_info(UsbDevice& device, bool arrived) {
  UsbCameraInfo info;
  if (arrived) {
    if (!describe_device(device, info)) return std::nullopt;
    return info;
  }
  UsbDescriptor d;
  if (!device.descriptor(d)) return std::nullopt;
  info.vid = d.vid;
  info.pid = d.pid;
  info.bus = d.bus;
  info.address = d.address;
  return info;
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
  LibusbDevice device(dev);
  if (const auto info = hotplug_event_info(device, arrived); info && callback_) callback_(arrived, *info);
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
