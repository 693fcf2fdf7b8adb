// The USB camera logic (which devices are cameras, what a listing says, which device a
// reset picks and what it answers, what hotplug reports) over a fake bus behind the
// UsbBus seam, and libusb itself on this machine (usually without a USB bus; see
// docs/hardware.md for the real thing).
#include <gtest/gtest.h>

#include <memory>

#include "drivers/usb/usb_bus.hpp"
#include "drivers/usb/usb_devices.hpp"

using namespace uvdar::drivers::usb;

namespace {

// What the fake bus knows about one device, and what the logic did with it.
struct FakeDeviceState {
  bool descriptor_ok = true;
  UsbDescriptor descriptor;
  bool usb3_vision = false;
  std::string open_error;  // non-empty: open() fails with it
  int fail_opens_from = 0;  // > 0: that open and every later one fail (the device vanished)
  std::string serial;
  ResetOutcome reset_outcome = ResetOutcome::kDone;
  std::string reset_error;
  int opens = 0, closes = 0, resets = 0, u3v_queries = 0;
  bool open = false;
};

class FakeDevice final : public UsbDevice {
 public:
  explicit FakeDevice(std::shared_ptr<FakeDeviceState> s) : s_(std::move(s)) {}
  ~FakeDevice() override { EXPECT_FALSE(s_->open) << "a device was left open"; }
  bool descriptor(UsbDescriptor& out) override {
    if (s_->descriptor_ok) out = s_->descriptor;
    return s_->descriptor_ok;
  }
  bool usb3_vision() override {
    ++s_->u3v_queries;
    return s_->usb3_vision;
  }
  std::string open() override {
    ++s_->opens;
    if (s_->fail_opens_from > 0 && s_->opens >= s_->fail_opens_from) return "No such device (it may have been disconnected)";
    s_->open = s_->open_error.empty();
    return s_->open_error;
  }
  std::string string_descriptor(std::uint8_t index) override {
    EXPECT_TRUE(s_->open);
    return index == s_->descriptor.serial_index ? s_->serial : "";
  }
  ResetOutcome reset(std::string& error) override {
    EXPECT_TRUE(s_->open) << "reset needs an opened device";
    ++s_->resets;
    error = s_->reset_error;
    return s_->reset_outcome;
  }
  void close() override {
    ++s_->closes;
    s_->open = false;
  }

 private:
  std::shared_ptr<FakeDeviceState> s_;
};

class FakeBus final : public UsbBus {
 public:
  std::shared_ptr<FakeDeviceState> add(std::uint16_t vid, std::uint16_t pid, int address, bool u3v,
                                       const std::string& serial) {
    auto s = std::make_shared<FakeDeviceState>();
    s->descriptor = {vid, pid, 2, address, std::uint8_t(serial.empty() ? 0 : 3)};
    s->usb3_vision = u3v;
    s->serial = serial;
    states.push_back(s);
    return s;
  }
  std::string devices(std::vector<std::unique_ptr<UsbDevice>>& out) override {
    for (const auto& s : states) out.push_back(std::make_unique<FakeDevice>(s));
    return list_error;
  }
  std::vector<std::shared_ptr<FakeDeviceState>> states;
  std::string list_error;
};

constexpr std::uint16_t kOtherVendor = 0x2a0b;  // a USB3 Vision camera of another maker
constexpr std::uint16_t kKeyboardVendor = 0x046d;

// A drone's bus: two cameras, one that denies access, a keyboard, and a device that does
// not answer its descriptor.
struct DroneBus {
  FakeBus bus;
  std::shared_ptr<FakeDeviceState> mv_usb2, u3v_other, mv_denied, keyboard, mute;
  DroneBus() {
    mv_usb2 = bus.add(kMatrixVisionVid, 0x5531, 4, false, "F0000123");
    keyboard = bus.add(kKeyboardVendor, 0xc31c, 5, false, "KB1");
    u3v_other = bus.add(kOtherVendor, 0x00f1, 6, true, "U3V-77");
    mv_denied = bus.add(kMatrixVisionVid, 0x5533, 7, true, "F0000999");
    mv_denied->open_error = "permission denied: install udev/60-uvdar-rx.rules";
    mute = bus.add(kMatrixVisionVid, 0x5531, 8, false, "F0000555");
    mute->descriptor_ok = false;
  }
};

}  // namespace

TEST(UsbDevices, ListsMatrixVisionAndUsb3VisionDevicesOnly) {
  DroneBus b;
  std::string error;
  const auto cams = find_usb_cameras(b.bus, error);
  EXPECT_EQ(error, "");
  std::vector<std::string> lines;
  for (const auto& c : cams) lines.push_back(c.describe());
  EXPECT_EQ(lines, (std::vector<std::string>{
                       "usb 002:004 164c:5531 Matrix Vision (USB2: needs mvIMPACT) serial F0000123",
                       "usb 002:006 2a0b:00f1 USB3 Vision serial U3V-77",
                       "usb 002:007 164c:5533 USB3 Vision (cannot open: permission denied: install udev/60-uvdar-rx.rules)",
                   }));
  EXPECT_EQ(b.keyboard->opens, 0) << "a device that is no camera is never opened";
  EXPECT_EQ(b.mute->opens, 0);
  for (const auto& s : b.bus.states) EXPECT_EQ(s->resets, 0) << "listing resets nothing";
}

TEST(UsbDevices, AListingErrorIsPassedOnWithWhatWasFound) {
  FakeBus bus;
  bus.add(kMatrixVisionVid, 0x5531, 4, false, "F1");
  bus.list_error = "libusb: cannot list devices: Insufficient memory";
  std::string error;
  const auto cams = find_usb_cameras(bus, error);
  EXPECT_EQ(error, "libusb: cannot list devices: Insufficient memory");
  ASSERT_EQ(cams.size(), 1u);
  EXPECT_EQ(cams[0].serial, "F1");
}

TEST(UsbDevices, ResetPicksTheCameraWithThatSerialOnly) {
  DroneBus b;
  EXPECT_EQ(reset_usb_camera(b.bus, "U3V-77"), "");
  EXPECT_EQ(b.u3v_other->resets, 1);
  EXPECT_EQ(b.u3v_other->opens, b.u3v_other->closes);
  for (const auto& s : {b.mv_usb2, b.keyboard, b.mv_denied, b.mute}) EXPECT_EQ(s->resets, 0);
  // The keyboard's serial is not a camera's: nothing is reset.
  EXPECT_EQ(reset_usb_camera(b.bus, "KB1"), "no USB camera with serial 'KB1' on the bus");
  EXPECT_EQ(b.keyboard->resets, 0);
  EXPECT_EQ(reset_usb_camera(b.bus, "F0000555"), "no USB camera with serial 'F0000555' on the bus")
      << "a device without a readable descriptor is skipped";
}

TEST(UsbDevices, ResetAnswers) {
  DroneBus b;
  b.mv_usb2->reset_outcome = ResetOutcome::kReenumerated;
  EXPECT_EQ(reset_usb_camera(b.bus, "F0000123"), "") << "re-enumerated counts as done: the caller reopens";
  EXPECT_EQ(b.mv_usb2->resets, 1);
  b.mv_usb2->reset_outcome = ResetOutcome::kFailed;
  b.mv_usb2->reset_error = "libusb_reset_device: Input/Output Error";
  EXPECT_EQ(reset_usb_camera(b.bus, "F0000123"), "libusb_reset_device: Input/Output Error");
  EXPECT_EQ(b.mv_usb2->resets, 2);
  // Opening for the reset fails after the listing read the serial (it just vanished).
  FakeBus flaky;
  auto cam = flaky.add(kMatrixVisionVid, 0x5531, 9, false, "F7");
  cam->fail_opens_from = 2;
  EXPECT_EQ(reset_usb_camera(flaky, "F7"),
            "cannot open usb 002:009 164c:5531 Matrix Vision (USB2: needs mvIMPACT) serial F7 to reset it: "
            "No such device (it may have been disconnected)");
  EXPECT_EQ(cam->resets, 0);
}

TEST(UsbDevices, HotplugReportsCamerasArrivingAndAnyDeviceLeaving) {
  DroneBus b;
  FakeDevice camera(b.u3v_other), keyboard(b.keyboard);
  const auto arrived = hotplug_event_info(camera, true);
  ASSERT_TRUE(arrived);
  EXPECT_EQ(arrived->describe(), "usb 002:006 2a0b:00f1 USB3 Vision serial U3V-77");
  EXPECT_FALSE(hotplug_event_info(keyboard, true)) << "a keyboard arriving is no camera";
  const int queries = b.u3v_other->u3v_queries, opens = b.u3v_other->opens;
  const auto left = hotplug_event_info(camera, false);
  ASSERT_TRUE(left);
  EXPECT_EQ(left->describe(), "usb 002:006 2a0b:00f1") << "a device that left is only its ids and address";
  EXPECT_EQ(b.u3v_other->opens, opens) << "a device that left is not opened";
  EXPECT_EQ(b.u3v_other->u3v_queries, queries) << "nor asked for its configuration";
  FakeDevice mute(b.mute);
  EXPECT_FALSE(hotplug_event_info(mute, false));
}

// libusb on this machine: the calls the recovery path makes answer with clear errors,
// and the hotplug monitor starts and stops.
TEST(UsbDevices, ResettingACameraThatIsNotThereNamesIt) {
  const std::string err = reset_usb_camera("F0000123");
  ASSERT_FALSE(err.empty());
  EXPECT_TRUE(err.find("F0000123") != std::string::npos || err.find("libusb") != std::string::npos) << err;
}

TEST(UsbDevices, HotplugMonitorStartsAndStopsCleanly) {
  HotplugMonitor m;
  const std::string why = m.start([&](bool, const UsbCameraInfo&) {});
  if (!why.empty()) {
    EXPECT_NE(why.find("hotplug"), std::string::npos) << why;
  }
  m.stop();
  m.stop();  // idempotent
}

TEST(UsbDevices, DescribesMatrixVisionAndUsb3VisionDevices) {
  UsbCameraInfo mv;
  mv.vid = kMatrixVisionVid;
  mv.pid = 0x5531;
  mv.bus = 1;
  mv.address = 4;
  mv.open_error = "permission denied";
  EXPECT_EQ(mv.describe(), "usb 001:004 164c:5531 Matrix Vision (USB2: needs mvIMPACT) (cannot open: permission denied)");
  UsbCameraInfo u3v = mv;
  u3v.usb3_vision = true;
  u3v.open_error.clear();
  u3v.serial = "F0001";
  EXPECT_EQ(u3v.describe(), "usb 001:004 164c:5531 USB3 Vision serial F0001");
}
