// uvdar-tx: drives this drone's own LEDs through a GPIO output line, one bit per edge of the
// trigger clock the cameras run on: its ID code with the queued messages in our framing,
// or UVDAR's framing (docs/com.md).
#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "drivers/gpio/gpiod_v1.hpp"
#include "pipeline/code_book.hpp"
#include "tools/uvdar_tx_loop.hpp"

using namespace uvdar;

namespace {

constexpr const char* kUsage = R"(usage: uvdar-tx --trigger-line LINE --led-line LINE [options]

Drives this drone's LEDs through a GPIO output line, one bit per edge of the trigger clock
(the clock the cameras are triggered from, so the bit rate is the frame rate): its ID code
and the queued messages, in our framing (a data period after each code period: the ID never
stops) or in UVDAR's (UVDAR-COM: frames instead of the code). docs/com.md has both layouts.
After the queue it goes on with the ID code (ours) or UVDAR's idle status frames until
stopped (SIGINT, SIGTERM) or --edges.

options:
  --chip CHIP              GPIO chip: name, path, number or label (default gpiochip0)
  --trigger-line LINE      input line of the trigger clock: offset or line name
  --led-line LINE          output line that switches the LEDs: offset or line name
  --edge rising|falling    which edges of the trigger clock tick (default rising)
  --framing ours|uvdar     (default ours)
  --signal N               ours: the ID code the LEDs blink (code N of --codes)
  --codes FILE             sequence file (default: the built-in L12 set)
  --sender N               ours: the 16-bit sender id; uvdar: uav_id (sent mod 4) (default 0)
  --message TYPE:HEX       ours: queue a frame of type 0-15 with 0-8 payload bytes given in
                           hex, e.g. 3:cafe01 (repeatable)
  --status DEG             uvdar: queue a status frame with this angle (E = 0)
  --velocity M_S           uvdar: queue a velocity frame (0-1.5 m/s)
  --azimuth DEG            uvdar: queue an azimuth frame (0-360 deg)
  --frames-per-bit N       uvdar: trigger edges per bit (default 3: 60 fps / 20 bit/s)
  --repeat N               send the queue N times (default 1)
  --edges N                stop after N edges
  --help                   this text
)";

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

[[noreturn]] void usage_error(const std::string& what) {
  std::fprintf(stderr, "uvdar-tx: %s (see uvdar-tx --help)\n", what.c_str());
  std::exit(2);
}

long long parse_int(const std::string& opt, const std::string& v, long long lo, long long hi) {
  char* end = nullptr;
  errno = 0;
  const long long n = std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || *end || errno || n < lo || n > hi)
    usage_error(opt + " needs a whole number in " + std::to_string(lo) + ".." + std::to_string(hi) + ", not '" + v + "'");
  return n;
}

double parse_real(const std::string& opt, const std::string& v, double lo, double hi) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end || !(x >= lo && x <= hi))
    usage_error(opt + " needs a number in " + std::to_string(lo) + ".." + std::to_string(hi) + ", not '" + v + "'");
  return x;
}

drivers::gpio::LineAddress line(const std::string& chip, const std::string& v) {
  drivers::gpio::LineAddress a;
  a.chip = chip;
  if (!v.empty() && v.find_first_not_of("0123456789") == std::string::npos) a.offset = int(parse_int("a line offset", v, 0, 1023));
  else a.name = v;
  return a;
}

pipeline::com::OursMessage parse_message(const std::string& v, std::uint16_t sender) {
  const auto colon = v.find(':');
  if (colon == std::string::npos) usage_error("--message needs TYPE:HEX, e.g. 3:cafe01, not '" + v + "'");
  pipeline::com::OursMessage m;
  m.sender = sender;
  m.type = std::uint8_t(parse_int("--message's type", v.substr(0, colon), 0, 15));
  const std::string hex = v.substr(colon + 1);
  if (hex.size() % 2 || hex.size() > 2 * pipeline::com::kOursMaxPayload ||
      hex.find_first_not_of("0123456789abcdefABCDEF") != std::string::npos)
    usage_error("--message's payload must be 0-8 bytes in hex (an even number of hex digits), not '" + hex + "'");
  m.length = std::uint8_t(hex.size() / 2);
  for (std::size_t i = 0; i < m.length; ++i) m.payload[i] = std::uint8_t(std::stoul(hex.substr(2 * i, 2), nullptr, 16));
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  std::string chip = "gpiochip0", trigger, led, codes_file, framing = "ours", edge = "rising";
  int signal = -1, frames_per_bit = 3;
  long long sender = 0, repeat = 1, edges = 0;
  std::vector<std::string> messages;
  std::vector<pipeline::com::UvdarMessage> uvdar;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage_error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (a == "--chip") chip = value();
    else if (a == "--trigger-line") trigger = value();
    else if (a == "--led-line") led = value();
    else if (a == "--edge") edge = value();
    else if (a == "--framing") framing = value();
    else if (a == "--signal") signal = int(parse_int(a, value(), 0, 1000));
    else if (a == "--codes") codes_file = value();
    else if (a == "--sender") sender = parse_int(a, value(), 0, 65535);
    else if (a == "--message") messages.push_back(value());
    else if (a == "--status" || a == "--velocity" || a == "--azimuth") {
      pipeline::com::UvdarMessage m;
      if (a == "--status") {
        m.kind = pipeline::com::UvdarKind::kStatus;
        m.angle_code = pipeline::com::uvdar_angle_code(parse_real(a, value(), -360, 360) * M_PI / 180.0);
      } else if (a == "--velocity") {
        m.kind = pipeline::com::UvdarKind::kOnePayload;
        m.msg_type = 0;
        m.value = std::uint8_t(parse_real(a, value(), 0, 1.5) * 10);  // UVDAR truncates
      } else {
        m.kind = pipeline::com::UvdarKind::kOnePayload;
        m.msg_type = 1;
        m.value = std::uint8_t(std::uint8_t(parse_real(a, value(), 0, 360) / 22.5) & 15u);
      }
      uvdar.push_back(m);
    } else if (a == "--frames-per-bit") frames_per_bit = int(parse_int(a, value(), 1, 100));
    else if (a == "--repeat") repeat = parse_int(a, value(), 1, 1000000);
    else if (a == "--edges") edges = parse_int(a, value(), 1, (1LL << 62));
    else usage_error("unknown option '" + a + "'");
  }
  if (trigger.empty()) usage_error("--trigger-line is required (the input line of the cameras' trigger clock)");
  if (led.empty()) usage_error("--led-line is required (the output line that switches the LEDs)");
  if (edge != "rising" && edge != "falling") usage_error("--edge must be rising or falling, not '" + edge + "'");
  const bool ours = framing == "ours";
  if (!ours && framing != "uvdar") usage_error("--framing must be ours or uvdar, not '" + framing + "'");
  if (ours && !uvdar.empty()) usage_error("--status/--velocity/--azimuth are UVDAR frames: add --framing uvdar");
  if (!ours && !messages.empty()) usage_error("--message is a frame of ours: drop --framing uvdar");

  std::vector<std::uint8_t> code;
  if (ours) {
    pipeline::CodeBook book = pipeline::CodeBook::builtin_l12();
    if (!codes_file.empty()) {
      auto r = pipeline::CodeBook::load(codes_file);
      if (!r.ok()) usage_error(r.error);
      book = r.book;
    }
    if (signal < 0) usage_error("--signal is required with --framing ours (the ID code the LEDs blink)");
    if (signal >= book.size())
      usage_error("--signal " + std::to_string(signal) + " is not in the code book (0.." + std::to_string(book.size() - 1) + ")");
    if (book.length() > 58) usage_error("codes longer than 58 bits do not fit our data periods");
    code = book.code(signal);
  }
  pipeline::com::UvdarMessage idle;
  idle.uav_id = std::uint8_t(sender & 3);
  pipeline::com::LedSchedule schedule(code, ours ? pipeline::com::TxFraming::kOurs : pipeline::com::TxFraming::kUvdar,
                                      frames_per_bit, idle);
  for (long long k = 0; k < repeat; ++k) {
    for (const auto& m : messages) schedule.queue(parse_message(m, std::uint16_t(sender)));
    for (auto m : uvdar) {
      m.uav_id = std::uint8_t(sender & 3);
      schedule.queue(m);
    }
  }

  auto clock = drivers::gpio::make_gpiod_edge_source(line(chip, trigger), "uvdar-tx");
  auto out = drivers::gpio::make_gpiod_output_line(line(chip, led), "uvdar-tx");
  drivers::gpio::EdgeSelect sel = edge == "rising" ? drivers::gpio::EdgeSelect::kRising : drivers::gpio::EdgeSelect::kFalling;
  if (std::string err = clock->open(sel); !err.empty()) {
    std::fprintf(stderr, "uvdar-tx: trigger line %s: %s\n", clock->describe().c_str(), err.c_str());
    return 1;
  }
  if (std::string err = out->open(); !err.empty()) {
    std::fprintf(stderr, "uvdar-tx: LED line %s: %s\n", out->describe().c_str(), err.c_str());
    return 1;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const tools::TxLoopResult r = tools::run_tx_loop(*clock, *out, schedule, std::uint64_t(edges), g_stop);
  out->set(false);
  std::fprintf(stderr, "uvdar-tx: %llu edges, %llu frames sent, %zu still queued\n", (unsigned long long)r.edges,
               (unsigned long long)schedule.frames_sent(), schedule.queued_frames());
  if (!r.error.empty()) {
    std::fprintf(stderr, "uvdar-tx: %s\n", r.error.c_str());
    return 1;
  }
  return 0;
}
