#pragma once
// Registers clock "gpio": a GpioClock on a libgpiod v1 line ([camera.clock] chip, line or
// line_name, edge, debounce_us).
#include "drivers/backend_registry.hpp"

namespace uvdar::drivers::gpio {

void register_gpio_backend(BackendRegistry& registry);

}  // namespace uvdar::drivers::gpio
