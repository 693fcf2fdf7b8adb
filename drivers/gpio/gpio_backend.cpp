#include "drivers/gpio/gpio_backend.hpp"

#include "drivers/gpio/gpio_clock.hpp"
#include "drivers/gpio/gpiod_v1.hpp"

namespace uvdar::drivers::gpio {

void register_gpio_backend(BackendRegistry& registry) {
  registry.add_clock("gpio", "edge events on a GPIO line (libgpiod v1), debounced, missed edges counted",
                     [](const ClockSpec& spec, std::string& error) -> std::unique_ptr<TriggerClock> {
                       const auto* opt = std::any_cast<GpioClockOptions>(&spec.options);
                       if (!opt) {
                         error = "gpio clock: no line configured in [camera.clock]";
                         return nullptr;
                       }
                       return std::make_unique<GpioClock>(make_gpiod_edge_source(opt->line, "uvdar-rx"), spec.rate_hz,
                                                          *opt);
                     });
}

}  // namespace uvdar::drivers::gpio
