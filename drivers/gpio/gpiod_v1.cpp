#include "drivers/gpio/gpiod_v1.hpp"

#include <fcntl.h>
#include <glob.h>
#include <gpiod.h>

#include <cerrno>
#include <cstring>

namespace uvdar::drivers::gpio {

namespace {

std::string permission_hint(int err) {
  if (err == EACCES || err == EPERM)
    return " (permission denied: add the service user to the group that owns /dev/gpiochip*, "
           "e.g. `gpio`, or install udev/60-uvdar-rx.rules)";
  if (err == ENOENT) return " (no such chip: `gpiodetect` or `uvdar-rx --list-devices` lists the chips)";
  if (err == EBUSY) return " (the line is already requested by another program: `gpioinfo` names it)";
  return {};
}

std::string errno_text(int err) { return std::string(std::strerror(err)) + permission_hint(err); }

// Opens the chip and finds the line the address names; the chip stays open with the line.
gpiod_line* open_line(const LineAddress& a, gpiod_chip*& chip, std::string& error) {
  chip = nullptr;
  if (a.name.empty() || !a.chip.empty()) {
    chip = gpiod_chip_open_lookup(a.chip.c_str());
    if (!chip) {
      error = "cannot open GPIO chip '" + a.chip + "': " + errno_text(errno);
      return nullptr;
    }
  }
  gpiod_line* line = nullptr;
  if (!a.name.empty()) {
    if (chip) {
      line = gpiod_chip_find_line(chip, a.name.c_str());
    } else {
      line = gpiod_line_find(a.name.c_str());
      if (line) chip = gpiod_line_get_chip(line);
    }
    if (!line) {
      error = "no GPIO line named '" + a.name + "'" + (a.chip.empty() ? std::string() : " on chip '" + a.chip + "'") +
              " (`gpioinfo` lists line names)";
      if (chip) gpiod_chip_close(chip);
      chip = nullptr;
      return nullptr;
    }
    return line;
  }
  const unsigned n = gpiod_chip_num_lines(chip);
  if (a.offset < 0 || unsigned(a.offset) >= n) {
    error = "GPIO chip '" + a.chip + "' has lines 0.." + std::to_string(n ? n - 1 : 0) + ", not " +
            std::to_string(a.offset);
    gpiod_chip_close(chip);
    chip = nullptr;
    return nullptr;
  }
  line = gpiod_chip_get_line(chip, unsigned(a.offset));
  if (!line) {
    error = "cannot get line " + std::to_string(a.offset) + " of GPIO chip '" + a.chip + "': " + errno_text(errno);
    gpiod_chip_close(chip);
    chip = nullptr;
  }
  return line;
}

// A line requested from its chip; release() gives both back.
struct RequestedLine {
  gpiod_chip* chip = nullptr;
  gpiod_line* line = nullptr;
  void release() {
    if (line) gpiod_line_release(line);
    if (chip) gpiod_chip_close(chip);
    line = nullptr;
    chip = nullptr;
  }
};

class GpiodEdgeSource final : public EdgeSource {
 public:
  GpiodEdgeSource(LineAddress a, std::string consumer) : address_(std::move(a)), consumer_(std::move(consumer)) {}
  ~GpiodEdgeSource() override { close(); }
  std::string describe() const override { return "libgpiod v1 edge events on " + address_.describe(); }

  std::string open(EdgeSelect edges) override {
    close();
    std::string error;
    req_.line = open_line(address_, req_.chip, error);
    if (!req_.line) return error;
    const int flags = address_.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
    int rc = -1;
    switch (edges) {
      case EdgeSelect::kRising: rc = gpiod_line_request_rising_edge_events_flags(req_.line, consumer_.c_str(), flags); break;
      case EdgeSelect::kFalling: rc = gpiod_line_request_falling_edge_events_flags(req_.line, consumer_.c_str(), flags); break;
      case EdgeSelect::kBoth: rc = gpiod_line_request_both_edges_events_flags(req_.line, consumer_.c_str(), flags); break;
    }
    if (rc < 0) {
      const int err = errno;
      close();
      return "cannot request edge events on " + address_.describe() + ": " + errno_text(err);
    }
    fd_ = gpiod_line_event_get_fd(req_.line);
    // Non-blocking, so read() can drain every pending edge and then say "none".
    if (fd_ >= 0) ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) | O_NONBLOCK);
    return {};
  }

  void close() override {
    req_.release();
    fd_ = -1;
  }

  int fd() const override { return fd_; }

  bool read(RawEdge& edge) override {
    if (fd_ < 0) return false;
    gpiod_line_event ev{};
    if (gpiod_line_event_read_fd(fd_, &ev) < 0) return false;
    edge.kind = ev.event_type == GPIOD_LINE_EVENT_RISING_EDGE ? EdgeKind::kRising : EdgeKind::kFalling;
    // Kernels since 5.7 stamp v1 line events with CLOCK_MONOTONIC (before: CLOCK_REALTIME,
    // which the clock's period check then shows as wild edge gaps).
    edge.t_mono_ns = std::int64_t(ev.ts.tv_sec) * 1'000'000'000 + ev.ts.tv_nsec;
    return true;
  }

 private:
  LineAddress address_;
  std::string consumer_;
  RequestedLine req_;
  int fd_ = -1;
};

class GpiodOutputLine final : public OutputLine {
 public:
  GpiodOutputLine(LineAddress a, std::string consumer) : address_(std::move(a)), consumer_(std::move(consumer)) {}
  ~GpiodOutputLine() override { close(); }
  std::string describe() const override { return "libgpiod v1 output " + address_.describe(); }
  std::string open() override {
    close();
    std::string error;
    req_.line = open_line(address_, req_.chip, error);
    if (!req_.line) return error;
    const int flags = address_.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
    if (gpiod_line_request_output_flags(req_.line, consumer_.c_str(), flags, 0) < 0) {
      const int err = errno;
      close();
      return "cannot request " + address_.describe() + " as an output: " + errno_text(err);
    }
    return {};
  }
  void close() override { req_.release(); }
  void set(bool high) override {
    if (req_.line) gpiod_line_set_value(req_.line, high ? 1 : 0);
  }

 private:
  LineAddress address_;
  std::string consumer_;
  RequestedLine req_;
};

}  // namespace

std::unique_ptr<EdgeSource> make_gpiod_edge_source(LineAddress address, std::string consumer) {
  return std::make_unique<GpiodEdgeSource>(std::move(address), std::move(consumer));
}
std::unique_ptr<OutputLine> make_gpiod_output_line(LineAddress address, std::string consumer) {
  return std::make_unique<GpiodOutputLine>(std::move(address), std::move(consumer));
}

std::vector<std::string> list_gpio_chips() {
  std::vector<std::string> out;
  glob_t g{};
  if (::glob("/dev/gpiochip*", 0, nullptr, &g) != 0) {
    out.push_back("no GPIO chips (/dev/gpiochip* does not exist on this machine)");
    globfree(&g);
    return out;
  }
  for (std::size_t i = 0; i < g.gl_pathc; ++i) {
    const std::string path = g.gl_pathv[i];
    gpiod_chip* chip = gpiod_chip_open(path.c_str());
    if (!chip) {
      out.push_back(path + ": cannot open: " + errno_text(errno));
      continue;
    }
    const unsigned n = gpiod_chip_num_lines(chip);
    out.push_back(std::string(gpiod_chip_name(chip)) + " [" + gpiod_chip_label(chip) + "] " + std::to_string(n) +
                  " lines (" + path + ")");
    for (unsigned l = 0; l < n; ++l) {
      gpiod_line* line = gpiod_chip_get_line(chip, l);
      if (!line) continue;
      const char* name = gpiod_line_name(line);
      const char* consumer = gpiod_line_consumer(line);
      if (!name && !consumer) continue;
      out.push_back("  line " + std::to_string(l) + (name ? std::string(" \"") + name + "\"" : std::string()) +
                    (consumer ? std::string(" used by ") + consumer : std::string()));
    }
    gpiod_chip_close(chip);
  }
  globfree(&g);
  return out;
}

}  // namespace uvdar::drivers::gpio
