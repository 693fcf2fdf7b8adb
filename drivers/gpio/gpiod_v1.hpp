#pragma once
// libgpiod v1 (Debian 12 ships 1.6) behind the EdgeSource / OutputLine seam, plus the chip
// and line listing for --list-devices. Kept thin on purpose: the logic lives in gpio_clock
// and trigger_output, so a v2 adapter is these few functions again.
#include <memory>
#include <string>
#include <vector>

#include "drivers/gpio/edge_source.hpp"

namespace uvdar::drivers::gpio {

std::unique_ptr<EdgeSource> make_gpiod_edge_source(LineAddress address, std::string consumer);
std::unique_ptr<OutputLine> make_gpiod_output_line(LineAddress address, std::string consumer);

// One line per chip ("gpiochip0 [label] 32 lines") and per named or used line, or what is
// missing ("no GPIO chips: /dev/gpiochip* does not exist", "permission denied ...").
std::vector<std::string> list_gpio_chips();

}  // namespace uvdar::drivers::gpio
