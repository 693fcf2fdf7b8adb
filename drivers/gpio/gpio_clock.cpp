#include "drivers/gpio/gpio_clock.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace uvdar::drivers::gpio {

bool parse_edge_select(const std::string& s, EdgeSelect& out) {
  if (s == "rising") out = EdgeSelect::kRising;
  else if (s == "falling") out = EdgeSelect::kFalling;
  else if (s == "both") out = EdgeSelect::kBoth;
  else return false;
  return true;
}

const char* to_string(EdgeSelect e) {
  switch (e) {
    case EdgeSelect::kRising: return "rising";
    case EdgeSelect::kFalling: return "falling";
    case EdgeSelect::kBoth: return "both";
  }
  return "?";
}

std::string LineAddress::describe() const {
  std::string s = chip.empty() ? std::string("any chip") : chip;
  if (!name.empty()) s += " line \"" + name + "\"";
  else s += " line " + std::to_string(offset);
  if (active_low) s += " (active low)";
  return s;
}

GpioClock::GpioClock(std::unique_ptr<EdgeSource> source, double rate_hz, GpioClockOptions options)
    : source_(std::move(source)),
      rate_hz_(rate_hz),
      options_(std::move(options)),
      nominal_period_ns_(1e9 / rate_hz / (options_.edges == EdgeSelect::kBoth ? 2.0 : 1.0)),
      period_ns_(nominal_period_ns_),
      debounce_ns_(std::int64_t(std::llround(options_.debounce_us * 1e3))) {}

GpioClock::~GpioClock() { stop(); }

std::string GpioClock::describe() const {
  char buf[96];
  std::snprintf(buf, sizeof buf, " at %.2f Hz, %s edges, debounce %.0f us", rate_hz_, to_string(options_.edges),
                options_.debounce_us);
  return source_->describe() + buf;
}

std::string GpioClock::start() {
  have_last_ = false;
  seq_ = 0;
  period_ns_ = nominal_period_ns_;
  return source_->open(options_.edges);
}

void GpioClock::stop() { source_->close(); }

bool GpioClock::read(ClockEdge& edge) {
  RawEdge raw;
  while (source_->read(raw)) {
    if (have_last_) {
      const std::int64_t dt = raw.t_mono_ns - last_t_;
      // Bounce, or a timestamp going backwards (never from the kernel; from a broken source).
      if (dt < debounce_ns_ || dt <= 0) {
        bounces_.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      const double periods = double(dt) / period_ns_;
      const std::uint64_t n = periods < 1.5 ? 1 : std::uint64_t(std::llround(periods));
      if (n > 1) missed_.fetch_add(n - 1, std::memory_order_relaxed);
      // Follow the transmitter's real period from clean single intervals (slowly: one
      // late edge must not move it), never further than 5% from the nominal rate.
      if (n == 1 && std::abs(periods - 1.0) < 0.2) {
        period_ns_ += (double(dt) - period_ns_) / 32.0;
        period_ns_ = std::clamp(period_ns_, nominal_period_ns_ * 0.95, nominal_period_ns_ * 1.05);
      }
      seq_ += n;
    }
    have_last_ = true;
    last_t_ = raw.t_mono_ns;
    edge.kind = raw.kind;
    edge.t_mono_ns = raw.t_mono_ns;
    edge.seq = seq_;
    return true;
  }
  return false;
}

}  // namespace uvdar::drivers::gpio
