// The GPIO trigger clock and trigger output, through the fake line behind the libgpiod
// seam (exact kernel-style timestamps), and the real libgpiod v1 adapter's errors on this
// machine, which has no GPIO chip.
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <thread>

#include "daemon/capture_loop.hpp"
#include "drivers/gpio/gpio_clock.hpp"
#include "drivers/gpio/gpiod_v1.hpp"
#include "drivers/gpio/trigger_output.hpp"
#include "drivers/time_util.hpp"
#include "fakes/fake_camera.hpp"
#include "fakes/fake_gpio.hpp"
#include "fakes/scene.hpp"
#include "pipeline/camera_model.hpp"

using namespace uvdar;
using drivers::ClockEdge;
using drivers::EdgeKind;
using drivers::gpio::EdgeSelect;
using drivers::gpio::GpioClock;
using drivers::gpio::GpioClockOptions;

namespace {

constexpr std::int64_t kPeriod = 16'666'667;  // 60 Hz

struct ClockRig {
  fakes::FakeEdgeSource* line = nullptr;
  std::unique_ptr<GpioClock> clock;
  explicit ClockRig(GpioClockOptions opt = {}, double rate = 60) {
    auto src = std::make_unique<fakes::FakeEdgeSource>();
    line = src.get();
    clock = std::make_unique<GpioClock>(std::move(src), rate, opt);
    EXPECT_EQ(clock->start(), "");
  }
  std::vector<ClockEdge> drain() {
    std::vector<ClockEdge> out;
    ClockEdge e;
    while (clock->read(e)) out.push_back(e);
    return out;
  }
};

}  // namespace

TEST(GpioClock, NumbersEdgesAndCountsTheOnesTheKernelNeverDelivered) {
  ClockRig rig;
  const std::int64_t t0 = 1'000'000'000;
  // Edges 0,1,2, then 3 and 4 missing, then 5,6; then a gap of 10 periods.
  for (int k : {0, 1, 2, 5, 6, 16}) ASSERT_TRUE(rig.line->inject(EdgeKind::kFalling, t0 + k * kPeriod + (k % 2) * 200'000));
  pollfd p{rig.clock->fd(), POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 10'000), 1) << "the clock's fd is pollable";
  const auto edges = rig.drain();
  ASSERT_EQ(edges.size(), 6u);
  const std::uint64_t want[] = {0, 1, 2, 5, 6, 16};
  for (std::size_t i = 0; i < edges.size(); ++i) {
    EXPECT_EQ(edges[i].seq, want[i]);
    EXPECT_EQ(edges[i].kind, EdgeKind::kFalling);
  }
  EXPECT_EQ(edges[3].t_mono_ns, t0 + 5 * kPeriod + 200'000) << "the kernel timestamp is kept";
  EXPECT_EQ(rig.clock->missed_edges(), 2u + 9u);
}

TEST(GpioClock, DebounceDropsGlitchesCloserThanTheWindow) {
  GpioClockOptions opt;
  opt.debounce_us = 100;
  ClockRig rig(opt);
  const std::int64_t t0 = 5'000'000'000;
  rig.line->inject(EdgeKind::kFalling, t0);
  rig.line->inject(EdgeKind::kFalling, t0 + 30'000);   // bounce 30 us later
  rig.line->inject(EdgeKind::kFalling, t0 + 90'000);   // and again
  rig.line->inject(EdgeKind::kFalling, t0 + kPeriod);
  const auto edges = rig.drain();
  ASSERT_EQ(edges.size(), 2u);
  EXPECT_EQ(edges[1].seq, 1u) << "bounces do not count as edges or as missed edges";
  EXPECT_EQ(rig.clock->bounces(), 2u);
  EXPECT_EQ(rig.clock->missed_edges(), 0u);
}

TEST(GpioClock, SelectsTheConfiguredEdgeAndBothEdgesHalveThePeriod) {
  {
    ClockRig rig;  // falling only: rising edges are filtered as the kernel would
    rig.line->inject(EdgeKind::kRising, 1'000'000);
    rig.line->inject(EdgeKind::kFalling, 1'000'000 + kPeriod / 2);
    rig.line->inject(EdgeKind::kRising, 1'000'000 + kPeriod);
    rig.line->inject(EdgeKind::kFalling, 1'000'000 + kPeriod * 3 / 2);
    const auto e = rig.drain();
    ASSERT_EQ(e.size(), 2u);
    EXPECT_EQ(e[1].seq, 1u);
  }
  {
    GpioClockOptions opt;
    opt.edges = EdgeSelect::kBoth;
    ClockRig rig(opt);
    for (int k = 0; k < 4; ++k)
      rig.line->inject(k % 2 ? EdgeKind::kFalling : EdgeKind::kRising, 1'000'000 + k * kPeriod / 2);
    const auto e = rig.drain();
    ASSERT_EQ(e.size(), 4u);
    EXPECT_EQ(e[3].seq, 3u) << "half-period intervals are single steps with both edges";
    EXPECT_EQ(e[1].kind, EdgeKind::kFalling);
    EXPECT_EQ(rig.clock->missed_edges(), 0u);
  }
}

TEST(GpioClock, FollowsATransmitterClockThatRunsFast) {
  ClockRig rig;
  // The transmitter's clock runs 3% fast: 300 edges, then a gap of 20 of its periods.
  // Judged on the nominal period, that is 19.4 periods and would count one edge too few.
  const double real = kPeriod * 0.97;
  std::int64_t t = 1'000'000'000;
  std::uint64_t expect_seq = 0;
  for (int k = 0; k < 300; ++k, t += std::int64_t(real)) rig.line->inject(EdgeKind::kFalling, t), ++expect_seq;
  auto edges = rig.drain();
  ASSERT_EQ(edges.back().seq, 299u);
  EXPECT_NEAR(rig.clock->measured_period_ns(), real, real * 0.005);
  rig.line->inject(EdgeKind::kFalling, edges.back().t_mono_ns + std::int64_t(20 * real));
  edges = rig.drain();
  ASSERT_EQ(edges.size(), 1u);
  EXPECT_EQ(edges[0].seq, 319u);
  EXPECT_EQ(rig.clock->missed_edges(), 19u);
}

TEST(GpioClock, OpenFailureIsReportedByStart) {
  auto src = std::make_unique<fakes::FakeEdgeSource>();
  src->fail_open_with("cannot open GPIO chip 'gpiochip9': No such file or directory");
  GpioClock clock(std::move(src), 60, {});
  EXPECT_NE(clock.start().find("gpiochip9"), std::string::npos);
}

// The real adapter on this machine (no /dev/gpiochip*): the error names the chip and says
// what to do.
TEST(GpiodV1, MissingChipIsAClearErrorNamingIt) {
  drivers::gpio::LineAddress a;
  a.chip = "gpiochip7";
  a.offset = 3;
  auto src = drivers::gpio::make_gpiod_edge_source(a, "uvdar-rx-test");
  const std::string err = src->open(EdgeSelect::kFalling);
  if (err.empty()) GTEST_SKIP() << "this machine has a gpiochip7";
  EXPECT_NE(err.find("cannot open GPIO chip 'gpiochip7'"), std::string::npos) << err;
  EXPECT_NE(err.find("--list-devices"), std::string::npos) << err;
  auto out = drivers::gpio::make_gpiod_output_line(a, "uvdar-rx-test");
  EXPECT_NE(out->open().find("gpiochip7"), std::string::npos);
  const auto chips = drivers::gpio::list_gpio_chips();
  ASSERT_FALSE(chips.empty());
}

TEST(TriggerOutput, PulsesAtEdgePlusDelayForTheConfiguredWidth) {
  auto line = std::make_unique<fakes::FakeOutputLine>();
  fakes::FakeOutputLine* out = line.get();
  drivers::gpio::TriggerOutputOptions opt;
  opt.delay_us = 2000;
  opt.pulse_width_us = 500;
  drivers::gpio::TriggerOutput pulser(std::move(line), opt);
  ASSERT_EQ(pulser.start(), "");
  const std::int64_t edge_t = drivers::mono_ns();
  pulser.on_edge({EdgeKind::kFalling, edge_t, 0});
  pulser.on_edge({EdgeKind::kFalling, edge_t + 1000, 1});  // while pending: skipped
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (pulser.pulses() == 0 && std::chrono::steady_clock::now() < deadline) {
    pollfd p{pulser.fd(), POLLIN, 0};
    if (::poll(&p, 1, 50) == 1) pulser.on_timer();
  }
  const auto changes = out->changes();
  ASSERT_EQ(changes.size(), 2u);
  EXPECT_TRUE(changes[0].high);
  EXPECT_FALSE(changes[1].high);
  EXPECT_GE(changes[0].t_mono_ns, edge_t + 2'000'000) << "never before edge + delay";
  // Late is allowed (a loaded machine did not run this thread in time) but must be counted.
  if (changes[0].t_mono_ns - (edge_t + 2'000'000) > std::int64_t(opt.late_tolerance_us * 1e3)) {
    EXPECT_EQ(pulser.late(), 1u) << "a pulse " << (changes[0].t_mono_ns - edge_t - 2'000'000) << " ns late is counted late";
  }
  EXPECT_GE(changes[1].t_mono_ns - changes[0].t_mono_ns, 500'000);
  EXPECT_EQ(pulser.pulses(), 1u);
  EXPECT_EQ(pulser.skipped(), 1u);
  pulser.stop();
}

namespace {

// A camera on the trigger input that renders nothing. Its trigger() returns at once (the
// capture thread stays free to time the pulses, as with a real camera, whose exposure
// happens elsewhere) or after trigger_time (a camera slower than its clock).
struct TriggeredCamera final : drivers::Camera {
  explicit TriggeredCamera(std::chrono::milliseconds t) : trigger_time(t) {}
  const std::chrono::milliseconds trigger_time;
  int fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  std::atomic<int> edges{0};
  ~TriggeredCamera() override { ::close(fd); }
  std::string describe() const override { return "test camera"; }
  drivers::Validation validate(drivers::CameraSettings&) const override { return {}; }
  std::string configure(const drivers::CameraSettings&) override { return {}; }
  std::string start() override { return {}; }
  void stop() override {}
  void trigger(const ClockEdge&) override {
    if (trigger_time.count() > 0) std::this_thread::sleep_for(trigger_time);
    ++edges;
  }
  int event_fd() const override { return fd; }
  drivers::AcquireResult acquire(pipeline::FrameHandle&, drivers::CameraEvent&) override {
    return drivers::AcquireResult::kNothing;
  }
  int width() const override { return 752; }
  int height() const override { return 480; }
};

// Conditions, not fixed sleeps: under load the capture thread may run late.
template <class Done>
bool wait_until(const Done& done, std::chrono::seconds limit) {
  const auto until = std::chrono::steady_clock::now() + limit;
  while (!done() && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return done();
}

drivers::gpio::TriggerOutputOptions pulse(double delay_us, double width_us) {
  drivers::gpio::TriggerOutputOptions opt;
  opt.delay_us = delay_us;
  opt.pulse_width_us = width_us;
  return opt;
}

// Trigger-output mode as the daemon runs it: a 100 Hz GPIO clock (fake line) drives the
// capture loop, which pulses the output line (fake) after each edge and triggers the camera.
struct OutputRig {
  OutputRig(drivers::gpio::TriggerOutputOptions opt, std::chrono::milliseconds trigger_time)
      : camera(trigger_time),
        clock(make_source(), 100, {}),
        pulser(make_output(), opt),
        pipe(pipeline::CameraPipelineConfig{}, codes, model),
        capture(camera, &clock, pipe, 0, &pulser) {
    pipe.start();
    capture.start(false);
  }
  ~OutputRig() { stop(); }
  void stop() {
    capture.stop();
    pipe.stop();
  }
  std::unique_ptr<fakes::FakeEdgeSource> make_source() {
    auto src = std::make_unique<fakes::FakeEdgeSource>();
    line = src.get();
    return src;
  }
  std::unique_ptr<fakes::FakeOutputLine> make_output() {
    auto o = std::make_unique<fakes::FakeOutputLine>();
    out = o.get();
    return o;
  }
  const pipeline::CodeBook codes = pipeline::CodeBook::builtin_l12();
  const std::shared_ptr<const pipeline::CameraModel> model =
      pipeline::make_ocam(pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "b").calib);
  TriggeredCamera camera;
  fakes::FakeEdgeSource* line = nullptr;
  fakes::FakeOutputLine* out = nullptr;
  GpioClock clock;
  drivers::gpio::TriggerOutput pulser;
  pipeline::CameraPipeline pipe;
  daemon::CaptureLoop capture;
};

}  // namespace

// A camera slower than its clock (a trigger() that takes half a period) keeps the capture
// loop on a backlog of edges: the pulse is still raised when it is due, not after the backlog.
TEST(TriggerOutput, APulseIsNotHeldBackByACameraSlowerThanTheClock) {
  OutputRig rig(pulse(0, 100), std::chrono::milliseconds(5));
  ASSERT_TRUE(wait_until([&] { return rig.capture.counters().state.load() == protocol::CameraState::kStreaming; },
                         std::chrono::seconds(30)));
  // 60 edges of a 100 Hz clock, all already queued: at least 300 ms of trigger() calls.
  const std::int64_t now = drivers::mono_ns();
  for (int k = 0; k < 60; ++k) ASSERT_TRUE(rig.line->inject(EdgeKind::kFalling, now - 600'000'000 + k * 10'000'000));
  ASSERT_TRUE(wait_until([&] { return rig.camera.edges.load() == 60; }, std::chrono::seconds(30)));
  const std::int64_t backlog_done = drivers::mono_ns();
  rig.stop();
  const auto changes = rig.out->changes();
  ASSERT_GE(changes.size(), 2u);
  EXPECT_TRUE(changes[0].high);
  EXPECT_FALSE(changes[1].high);
  // The first pulse is due at once; it may wait for one trigger() (5 ms, longer on a loaded
  // machine), never for the other 59 (300 ms or more).
  EXPECT_LT(changes[0].t_mono_ns - now, (backlog_done - now) / 2)
      << "rose " << (changes[0].t_mono_ns - now) / 1000 << " us after the edges, backlog done after "
      << (backlog_done - now) / 1000 << " us";
  EXPECT_LT(changes[1].t_mono_ns - now, (backlog_done - now) / 2) << "and fell";
  EXPECT_GT(rig.pulser.pulses(), 1u) << "more pulses during the backlog, not one after it";
}

// Trigger-output mode through the capture loop: the loop pulses the output line once per
// edge, delay after it, while the camera takes a frame per edge.
TEST(TriggerOutput, CaptureLoopPulsesOncePerClockEdge) {
  const auto opt = pulse(1000, 200);
  OutputRig rig(opt, std::chrono::milliseconds(0));
  auto& capture = rig.capture;
  auto& pulser = rig.pulser;
  fakes::FakeEdgeSource* line = rig.line;
  fakes::FakeOutputLine* out = rig.out;
  TriggeredCamera* camera = &rig.camera;
  // A late capture thread delays a pulse (counted late) but must never lose or merge one.
  const auto wait_until = [](const auto& done) { return ::wait_until(done, std::chrono::seconds(20)); };
  ASSERT_TRUE(wait_until([&] { return capture.counters().state.load() == protocol::CameraState::kStreaming; }));
  // The next edge comes only once the previous pulse is over: a machine too slow for a
  // 10 ms period skips nothing, so every skip counted is the pulser's fault.
  std::vector<std::int64_t> edge_times;
  for (int k = 0; k < 20; ++k) {
    edge_times.push_back(drivers::mono_ns());
    ASSERT_TRUE(line->inject(EdgeKind::kFalling, edge_times.back()));
    ASSERT_TRUE(wait_until([&] { return out->changes().size() >= std::size_t(2 * k + 2); })) << "pulse " << k;
    // And at least the 10 ms period of a 100 Hz clock.
    while (drivers::mono_ns() < edge_times.back() + 10'000'000) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(wait_until([&] { return capture.counters().triggers.load() == 20 && camera->edges.load() == 20; }));
  rig.stop();
  const auto changes = out->changes();
  ASSERT_EQ(changes.size(), 40u) << "one rise and one fall per edge";
  std::uint64_t late = 0;
  for (int k = 0; k < 20; ++k) {
    EXPECT_TRUE(changes[2 * k].high);
    EXPECT_FALSE(changes[2 * k + 1].high);
    EXPECT_GE(changes[2 * k].t_mono_ns, edge_times[k] + 1'000'000) << k << ": never before edge + delay";
    EXPECT_GE(changes[2 * k + 1].t_mono_ns - changes[2 * k].t_mono_ns, 200'000) << k << ": the full width";
    if (k + 1 < 20) {
      EXPECT_LT(changes[2 * k + 1].t_mono_ns, edge_times[k + 1]) << k << ": over before the next edge";
    }
    late += changes[2 * k].t_mono_ns - (edge_times[k] + 1'000'000) > std::int64_t(opt.late_tolerance_us * 1e3);
  }
  EXPECT_GE(pulser.late(), late) << "every pulse that rose late is counted late";
  EXPECT_EQ(pulser.pulses(), 20u);
  EXPECT_EQ(pulser.skipped(), 0u);
  EXPECT_EQ(capture.counters().triggers.load(), 20u);
  EXPECT_EQ(camera->edges.load(), 20);
}

namespace {

// A clock whose edge is there to read, but whose fd has not (yet) said so: the edge came in
// after the capture loop's poll() returned for the camera's frame. The test hands over one
// edge at a time; the fd never becomes readable.
struct EdgeAfterPollClock final : drivers::TriggerClock {
  int never = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  std::atomic<std::uint64_t> queued{0};  // edges handed over so far
  std::uint64_t read_so_far = 0;
  ~EdgeAfterPollClock() override { ::close(never); }
  std::string describe() const override { return "edge-after-poll clock"; }
  std::string start() override { return {}; }
  void stop() override {}
  int fd() const override { return never; }
  bool read(ClockEdge& edge) override {
    if (read_so_far == queued.load()) return false;
    ++read_so_far;
    edge = {EdgeKind::kRising, drivers::mono_ns(), read_so_far};
    return true;
  }
  double nominal_rate_hz() const override { return 60; }
};

// A camera on the trigger input that notes, for each frame it hands out, how many edges it
// had been given: a hardware-triggered driver pairs the frame with its edge at that moment.
struct PairingCamera final : drivers::Camera {
  int fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  std::atomic<int> edges{0};
  std::atomic<int> frames{0};
  std::array<std::atomic<int>, 16> edges_at_frame{};
  ~PairingCamera() override { ::close(fd); }
  std::string describe() const override { return "pairing test camera"; }
  drivers::Validation validate(drivers::CameraSettings&) const override { return {}; }
  std::string configure(const drivers::CameraSettings&) override { return {}; }
  std::string start() override { return {}; }
  void stop() override {}
  void trigger(const ClockEdge&) override { ++edges; }
  int event_fd() const override { return fd; }
  drivers::AcquireResult acquire(pipeline::FrameHandle&, drivers::CameraEvent&) override {
    std::uint64_t n = 0;
    if (::read(fd, &n, sizeof n) != sizeof n) return drivers::AcquireResult::kNothing;
    const int i = frames.load();
    if (i < int(edges_at_frame.size())) edges_at_frame[std::size_t(i)] = edges.load();
    frames = i + 1;
    return drivers::AcquireResult::kBadFrame;  // nothing to render; the loop only counts it
  }
  int width() const override { return 752; }
  int height() const override { return 480; }
};

}  // namespace

// The frame-before-edge race: a frame wakes the capture loop, and its edge, already in, is
// not yet readable when poll() looked. The loop reads the clock before it takes the frame,
// so the driver pairs the frame with its edge; before, it took the frame first, found no
// edge for it (a gap, counted as a frame without edge) and only then read the edge.
TEST(CaptureLoop, AnEdgeThatCameInAfterPollIsReadBeforeItsFrame) {
  const pipeline::CodeBook codes = pipeline::CodeBook::builtin_l12();
  const std::shared_ptr<const pipeline::CameraModel> model =
      pipeline::make_ocam(pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "b").calib);
  PairingCamera camera;
  EdgeAfterPollClock clock;
  pipeline::CameraPipeline pipe(pipeline::CameraPipelineConfig{}, codes, model);
  daemon::CaptureLoop capture(camera, &clock, pipe, 0);
  pipe.start();
  capture.start(false);
  ASSERT_TRUE(wait_until([&] { return capture.counters().state.load() == protocol::CameraState::kStreaming; },
                         std::chrono::seconds(30)));
  for (int k = 0; k < 10; ++k) {
    clock.queued = std::uint64_t(k + 1);  // edge k is in...
    const std::uint64_t one = 1;
    ASSERT_EQ(::write(camera.fd, &one, sizeof one), ssize_t(sizeof one));  // ...and so is its frame
    ASSERT_TRUE(wait_until([&] { return camera.frames.load() == k + 1; }, std::chrono::seconds(30))) << "frame " << k;
    EXPECT_EQ(camera.edges_at_frame[std::size_t(k)].load(), k + 1) << "frame " << k << " was taken before its edge was read";
  }
  capture.stop();
  pipe.stop();
  EXPECT_EQ(capture.counters().triggers.load(), 10u);
}
