#pragma once
// The part of libusb the USB camera logic needs, as an interface: the devices on the bus,
// each one's descriptors, opening it to read its serial, and a reset. usb_devices.cpp
// implements it over libusb; tests implement it over a list of fake devices, so that
// finding, resetting and hotplug filtering run where no USB bus exists.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace uvdar::drivers::usb {

struct UsbDescriptor {
  std::uint16_t vid = 0, pid = 0;
  int bus = 0, address = 0;
  std::uint8_t serial_index = 0;  // iSerialNumber: 0 = the device has no serial string
};

enum class ResetOutcome : std::uint8_t {
  kDone,
  kReenumerated,  // the device came back with a new address: the caller reopens it anyway
  kFailed,
};

class UsbDevice {
 public:
  virtual ~UsbDevice() = default;
  // False if the device descriptor cannot be read (the device is skipped).
  virtual bool descriptor(UsbDescriptor& out) = 0;
  // Has a USB3 Vision control interface (class 0xEF, subclass 0x05) in its active
  // configuration. Not asked of a device that has left: it cannot answer any more.
  virtual bool usb3_vision() = 0;
  // Opens the device: empty on success, else why not and what to do.
  virtual std::string open() = 0;
  // Of an opened device: the ASCII string descriptor `index`, empty if unreadable.
  virtual std::string string_descriptor(std::uint8_t index) = 0;
  // Of an opened device; `error` says what went wrong when it fails.
  virtual ResetOutcome reset(std::string& error) = 0;
  virtual void close() = 0;
};

class UsbBus {
 public:
  virtual ~UsbBus() = default;
  // Fills `out` with the devices on the bus; returns an error line, or empty.
  virtual std::string devices(std::vector<std::unique_ptr<UsbDevice>>& out) = 0;
};

// The machine's USB bus through libusb, or null with `error` set.
std::unique_ptr<UsbBus> make_libusb_bus(std::string& error);

}  // namespace uvdar::drivers::usb
