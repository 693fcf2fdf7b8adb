// libusb on a machine without a USB bus: the calls the recovery path makes answer with
// clear errors, and the hotplug monitor starts and stops (it is only ever exercised for
// real on a drone; see docs/hardware.md).
#include <gtest/gtest.h>

#include "drivers/usb/usb_devices.hpp"

using namespace uvdar::drivers::usb;

TEST(UsbDevices, ResettingACameraThatIsNotThereNamesIt) {
  const std::string err = reset_usb_camera("F0000123");
  ASSERT_FALSE(err.empty());
  EXPECT_TRUE(err.find("F0000123") != std::string::npos || err.find("libusb") != std::string::npos) << err;
}

TEST(UsbDevices, ListingFindsNoCameraHereWithoutFailing) {
  std::string error;
  const auto cams = find_usb_cameras(error);
  for (const auto& c : cams) EXPECT_FALSE(c.describe().empty());
  if (!error.empty()) {
    EXPECT_NE(error.find("libusb"), std::string::npos) << error;
  }
}

TEST(UsbDevices, HotplugMonitorStartsAndStopsCleanly) {
  HotplugMonitor m;
  int calls = 0;
  const std::string why = m.start([&](bool, const UsbCameraInfo&) { ++calls; });
  if (!why.empty()) {
    EXPECT_NE(why.find("hotplug"), std::string::npos) << why;
  }
  m.stop();
  m.stop();  // idempotent
  EXPECT_EQ(calls, 0) << "no USB camera arrived or left";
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
