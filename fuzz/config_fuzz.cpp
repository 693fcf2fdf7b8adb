// The daemon's TOML config: parse_config with the daemon's own backend registry, as
// --check-config and start-up run it. Anything but an error list is a bug.
#include "daemon/config.hpp"
#include "drivers/aravis/aravis_camera.hpp"
#include "drivers/gpio/gpio_backend.hpp"
#include "drivers/v4l2/v4l2_camera.hpp"
#include "fakes/fake_camera.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace uvdar;
  static const drivers::BackendRegistry registry = [] {
    drivers::BackendRegistry r;
    drivers::register_builtin_backends(r);
    fakes::register_fake_backends(r);
    drivers::aravis::register_aravis_backend(r);
    drivers::v4l2::register_v4l2_backend(r);
    drivers::gpio::register_gpio_backend(r);
    return r;
  }();
  const daemon::ConfigResult r =
      daemon::parse_config(std::string(reinterpret_cast<const char*>(data), size), "<fuzz>", &registry);
  (void)r;
  return 0;
}
