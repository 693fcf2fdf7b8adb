// The Aravis backend against real GigE Vision peers on loopback: the arv-fake-gv-camera
// process (discovery, opening by serial/id/address, configuration, software trigger,
// packet loss, losing the camera and getting it back) and the in-process fake GigE camera
// drawing the test's own pixels. Run one at a time (RESOURCE_LOCK gige_fake_camera).
#include <gtest/gtest.h>
#include <poll.h>

#include <array>
#include <atomic>
#include <functional>
#include <set>

#include "drivers/aravis/aravis_camera.hpp"
#include "drivers/edge_frame_pairer.hpp"
#include "drivers/time_util.hpp"
#include "fake_gige_camera.hpp"

using namespace uvdar;
using drivers::AcquireResult;
using drivers::CameraEventKind;
using drivers::TriggerMode;

namespace {

std::unique_ptr<drivers::Camera> make_camera(const std::string& device, drivers::aravis::AravisOptions o = {}) {
  drivers::CameraSpec spec;
  spec.id = 1;
  spec.backend = "aravis";
  spec.buffers = 6;
  o.device = device;
  // Loopback charges each packet the kernel block it was built in: an 8000-byte packet
  // takes 16 KiB, a 16000-byte one barely more (drivers/aravis/receive_buffer.hpp). Only
  // matters without CAP_NET_RAW, where Aravis reads through the socket buffer.
  if (o.packet_size == 8000) o.packet_size = 16000;
  spec.options = o;
  std::string err;
  return drivers::aravis::make_aravis_camera(spec, err);
}

drivers::CameraSettings settings(double rate_hz, TriggerMode mode = TriggerMode::kSoftware) {
  drivers::CameraSettings s;
  s.roi = {0, 0, 752, 480};
  s.exposure_us = 1000;
  s.trigger = mode;
  s.trigger_rate_hz = rate_hz;
  s.frame_rate_hz = rate_hz;
  return s;
}

struct Delivered {
  std::vector<std::uint64_t> seqs;
  std::vector<std::int64_t> trigger_ns;
  std::vector<std::uint8_t> first_pixels;
  std::uint64_t bad = 0;
  std::vector<drivers::CameraEvent> events;
  int edges = 0;  // edges triggered
};

// Triggers `edges` edges at `rate_hz` (software mode) and collects what the camera
// delivers, releasing every frame at once as the pipeline would.
Delivered run_edges(drivers::Camera& cam, int edges, double rate_hz, std::uint64_t first_seq = 0,
                    std::chrono::milliseconds tail = std::chrono::milliseconds(300),
                    const std::function<void(std::uint64_t)>& before_trigger = {},
                    const std::function<void(const pipeline::FrameHandle&)>& on_frame = {},
                    std::size_t until_frames = 0, int max_edges = 0,
                    const std::function<void(std::uint64_t)>& after_trigger = {}) {
  Delivered out;
  const auto period = std::chrono::nanoseconds(std::int64_t(1e9 / rate_hz));
  auto next = std::chrono::steady_clock::now();
  const auto drain = [&](int timeout_ms) {
    pollfd p{cam.event_fd(), POLLIN, 0};
    ::poll(&p, 1, timeout_ms);
    pipeline::FrameHandle f;
    drivers::CameraEvent ev;
    for (AcquireResult r; (r = cam.acquire(f, ev)) != AcquireResult::kNothing;) {
      if (r == AcquireResult::kFrame) {
        out.seqs.push_back(f.meta.trigger_seq);
        out.trigger_ns.push_back(f.meta.t_trigger_mono_ns);
        out.first_pixels.push_back(f.view.data[0]);
        EXPECT_EQ(f.meta.status, pipeline::BufferStatus::kComplete);
        if (on_frame) on_frame(f);
        f.release();
      } else if (r == AcquireResult::kBadFrame) {
        ++out.bad;
      } else {
        out.events.push_back(ev);
      }
    }
  };
  // `edges` edges, then (until_frames) more, up to max_edges, until that many frames came:
  // a loaded machine (TSan, two busy cores) drops frames, and the test needs enough of them.
  for (int k = 0; k < edges || (out.seqs.size() < until_frames && k < max_edges); ++k) {
    out.edges = k + 1;
    std::this_thread::sleep_until(next);
    if (before_trigger) before_trigger(first_seq + std::uint64_t(k));
    cam.trigger({drivers::EdgeKind::kFalling, drivers::mono_ns(), first_seq + std::uint64_t(k)});
    if (after_trigger) after_trigger(first_seq + std::uint64_t(k));
    next += period;
    drain(0);  // at least once, even when the trigger itself took longer than a period
    while (std::chrono::steady_clock::now() < next - std::chrono::milliseconds(2))
      drain(int(std::chrono::duration_cast<std::chrono::milliseconds>(next - std::chrono::steady_clock::now()).count()));
  }
  // Free-run (no edges): the tail is a deadline, ended early once until_frames came.
  const auto end = std::chrono::steady_clock::now() + tail;
  while (std::chrono::steady_clock::now() < end && !(edges == 0 && until_frames > 0 && out.seqs.size() >= until_frames))
    drain(20);
  return out;
}

#define REQUIRE_FAKE(fake)                                                                           \
  ASSERT_TRUE((fake).running()) << "arv-fake-gv-camera-0.8 did not start (install aravis-tools; is " \
                                   "another fake GigE camera on 127.0.0.1:3956?)"

}  // namespace

TEST(Aravis, DiscoversTheFakeGigECameraAndOpensItBySerialIdOrAddress) {
  test::ExternalFakeGigECamera fake;
  REQUIRE_FAKE(fake);
  bool listed = false;
  for (const auto& l : drivers::aravis::list_aravis_cameras()) listed |= l.find("serial GV01") != std::string::npos;
  EXPECT_TRUE(listed);
  for (const std::string dev : {"GV01", "Aravis-Fake-GV01", "127.0.0.1"}) {
    auto cam = make_camera(dev);
    auto s = settings(10);
    const auto v = cam->validate(s);
    EXPECT_NE(v.status, drivers::Validation::Status::kInvalid) << dev << ": " << (v.notes.empty() ? "" : v.notes[0]);
    EXPECT_NE(cam->describe().find("GV01"), std::string::npos) << cam->describe();
  }
  auto missing = make_camera("GV99");
  auto s = settings(10);
  const auto v = missing->validate(s);
  ASSERT_EQ(v.status, drivers::Validation::Status::kInvalid);
  EXPECT_NE(v.notes[0].find("no camera matches device 'GV99'"), std::string::npos) << v.notes[0];
  EXPECT_NE(v.notes[0].find("Aravis-Fake-GV01"), std::string::npos) << "the error lists what was found";
}

TEST(Aravis, ValidationClampsToTheCamerasBoundsAndRefusesUnknownFormats) {
  test::ExternalFakeGigECamera fake;
  REQUIRE_FAKE(fake);
  auto cam = make_camera("127.0.0.1");
  auto s = settings(10);
  s.roi = {0, 0, 5000, 5000};
  const auto v = cam->validate(s);
  EXPECT_EQ(v.status, drivers::Validation::Status::kAdjusted);
  EXPECT_LE(s.roi.width, 2048);
  s.pixel_format = "BayerRG8";
  EXPECT_EQ(cam->validate(s).status, drivers::Validation::Status::kInvalid);
}

TEST(Aravis, SoftwareTriggeredFramesCarryTheirEdgeNumbers) {
  test::ExternalFakeGigECamera fake;
  REQUIRE_FAKE(fake);
  auto cam = make_camera("127.0.0.1");
  auto s = settings(10);
  ASSERT_NE(cam->validate(s).status, drivers::Validation::Status::kInvalid);
  ASSERT_EQ(cam->configure(s), "");
  EXPECT_EQ(cam->width(), 752);
  EXPECT_EQ(cam->height(), 480);
  ASSERT_EQ(cam->start(), "");
  // 30 edges at 10 Hz with 6 buffers: frames must come back to the stream to continue.
  const Delivered d = run_edges(*cam, 30, 10, 100, std::chrono::milliseconds(300), {}, {},
                                22, 120);
  cam->stop();
  // The first kSettleFrames frames only teach the clock map (gaps); the external fake polls
  // triggers at 25 Hz, so it may miss one, and a loaded machine (ASan, two busy cores) can
  // drop a stream packet: an incomplete frame.
  const std::size_t settle = drivers::EdgeFramePairer::kSettleFrames;
  ASSERT_GE(d.seqs.size(), 20u) << "bad " << d.bad << ", edges " << d.edges;
  for (std::size_t i = 1; i < d.seqs.size(); ++i) EXPECT_GT(d.seqs[i], d.seqs[i - 1]);
  EXPECT_GE(d.seqs.front(), 100u + settle);
  EXPECT_LE(d.seqs.back(), 100u + std::uint64_t(d.edges) - 1);
  // Each edge gives at most one frame, good or bad (bad: held back while the pairer settled,
  // or broken by a dropped packet, which a loaded machine does: 14 of 30 seen beside builds).
  EXPECT_LE(d.bad + d.seqs.size(), std::uint64_t(d.edges) + 1);
}

TEST(Aravis, IncompleteFramesFromPacketLossAreGapsNeverDarkFrames) {
  test::ExternalFakeGigECamera fake(30);  // 3% of stream packets dropped; the fake never resends
  REQUIRE_FAKE(fake);
  auto cam = make_camera("127.0.0.1");
  auto s = settings(10);
  ASSERT_EQ(cam->configure(s), "");
  ASSERT_EQ(cam->start(), "");
  const Delivered d = run_edges(*cam, 20, 10, 0, std::chrono::milliseconds(1500));
  cam->stop();
  EXPECT_GT(d.bad, 5u) << "frames with missing packets come out as bad frames";
  // Every delivered frame was complete (checked in run_edges) and the numbering has gaps
  // where the broken ones were.
  EXPECT_LE(d.seqs.size() + d.bad, 21u);
}

TEST(Aravis, InProcessFakeCameraDeliversTheTestsPixelsZeroCopy) {
  // The camera draws, into every frame, the number of the trigger the test sent last (it
  // polls triggers at 1 kHz): each delivered frame must carry the sequence number of exactly
  // that trigger. 10 Hz: under ASan on a loaded CI machine the fake itself took its frames
  // up to a period after the trigger at 30 Hz, so it drew the next trigger's number into
  // them (a real camera exposes microseconds after the trigger). Delivery jitter is harmless
  // either way: frames are paired by the camera's timestamps.
  //
  // Beside stress-ng the fake's thread (a thread of this process) once drew trigger 23's
  // frame 60+ ms late, after the test had stored 24 but before edge 24's command went out:
  // the frame was rightly paired with edge 23 and carried 24's number. While a command is on
  // its way the frame being drawn may answer it or the one before (the fake takes a frame
  // for the last command it has taken), so the fake draws both candidates: pixel 0 the
  // trigger sent last, pixel 1 the last one whose command was acknowledged. They differ only
  // for frames drawn while a command was in flight; every other frame names one trigger.
  //
  // Under TSan beside stress-ng the fake once drew trigger 23's frame 0.9 period late, just
  // before edge 24 was sent: taken less than kTakenEarlyFraction of a period before edge 24,
  // which the pairer gives edge 24 by its contract (a real camera's exposure that close to an
  // edge shows that edge's LEDs; only the fake draws an older trigger's number into it). So
  // the fake also writes its draw count into pixel 2 and notes when it drew each frame: a
  // frame carrying the previous trigger's number passes only when drawn that close to its
  // own edge.
  std::atomic<std::uint64_t> last_trigger{0}, last_acked{0};
  std::atomic<bool> in_flight{false};
  std::array<std::atomic<std::int64_t>, 256> drawn_ns{};  // by draw count mod 256
  test::InProcessFakeGigECamera fake("UV01", [&](std::uint8_t* data, int w, int h, std::uint64_t index) {
    // In this order: a frame that read the new number reads the flag the test set before it.
    const std::int64_t now = drivers::mono_ns();
    const std::uint64_t sent = last_trigger.load();
    const bool racing = in_flight.load();
    const std::uint64_t taken = racing ? last_acked.load() : sent;
    std::fill(data, data + std::size_t(w) * h, std::uint8_t(10 + sent % 200));
    data[1] = std::uint8_t(10 + taken % 200);
    data[2] = std::uint8_t(index % 256);
    drawn_ns[index % 256].store(now);
  });
  ASSERT_TRUE(fake.running());
  auto cam = make_camera("127.0.0.1");
  auto s = settings(10);
  ASSERT_NE(cam->validate(s).status, drivers::Validation::Status::kInvalid);
  ASSERT_EQ(cam->configure(s), "");
  ASSERT_EQ(cam->start(), "");
  std::vector<std::uint8_t> second_pixels;
  std::vector<std::int64_t> drawn_before_edge_ns;  // per delivered frame: edge time - draw time
  const Delivered d = run_edges(
      *cam, 30, 10, 0, std::chrono::milliseconds(300),
      [&](std::uint64_t seq) {
        in_flight.store(true);
        last_trigger.store(seq);
      },
      [&](const pipeline::FrameHandle& f) {
        second_pixels.push_back(f.view.data[1]);
        drawn_before_edge_ns.push_back(f.meta.t_trigger_mono_ns - drawn_ns[f.view.data[2]].load());
      },
      30 - drivers::EdgeFramePairer::kSettleFrames - 6, 300,
      [&](std::uint64_t seq) {
        last_acked.store(seq);
        in_flight.store(false);
      });
  cam->stop();
  std::string got;
  ASSERT_EQ(second_pixels.size(), d.seqs.size());
  std::size_t in_flight_frames = 0;
  for (std::size_t i = 0; i < d.seqs.size(); ++i) {
    got += std::to_string(d.seqs[i]) + ":" + std::to_string(d.first_pixels[i]);
    if (second_pixels[i] != d.first_pixels[i]) {
      got += "/" + std::to_string(second_pixels[i]);
      ++in_flight_frames;
    }
    got += " ";
  }
  // A loaded machine (CI runs other tests beside it) may make the camera miss a trigger or
  // deliver a frame too late to pair: a gap, never a frame with another trigger's number.
  // The first kSettleFrames frames only teach the clock map; under TSan beside other tests
  // the first few triggers can go unanswered while the camera starts (seen: 4 of 20), and
  // two start-up frames came 1.6 periods late in a row (which the settling is for), and at
  // load 10 the fake answered 5 of 90. So the test sends more edges (up to 300: 30 s) until
  // it has the frames it needs; gaps are allowed, a wrong number never.
  const std::size_t settle = drivers::EdgeFramePairer::kSettleFrames;
  ASSERT_GE(d.seqs.size(), 30 - settle - 6) << got << " bad " << d.bad << ", " << d.edges << " edges";
  EXPECT_LE(d.seqs.size() + d.bad, std::size_t(d.edges)) << "at most one frame per trigger";
  const std::int64_t period_ns = 100'000'000;
  for (std::size_t i = 0; i < d.seqs.size(); ++i) {
    // (pixel 0 / pixel 1 in the message where they differ)
    const auto drawn_for = [&](std::uint64_t seq) {  // the number the fake draws for trigger `seq`
      const auto n = std::uint8_t(10 + seq % 200);
      return d.first_pixels[i] == n || second_pixels[i] == n;
    };
    const bool its_own = drawn_for(d.seqs[i]);
    const bool drawn_at_its_edge = d.seqs[i] > 0 && drawn_for(d.seqs[i] - 1) &&
                                   drawn_before_edge_ns[i] >= 0 &&
                                   double(drawn_before_edge_ns[i]) <= drivers::EdgeFramePairer::kTakenEarlyFraction * double(period_ns);
    EXPECT_TRUE(its_own || drawn_at_its_edge)
        << "frame " << i << " carries another trigger's pixels, drawn " << drawn_before_edge_ns[i] / 1e6
        << " ms before its edge: " << got;
    if (i > 0) {
      EXPECT_GT(d.seqs[i], d.seqs[i - 1]) << got;
    }
  }
}

TEST(Aravis, ALostCameraIsReportedAndReopenedWhileTheLoopKeepsRunning) {
  test::ExternalFakeGigECamera fake;
  REQUIRE_FAKE(fake);
  drivers::aravis::AravisOptions o;
  o.stall_timeout_ms = 800;
  o.reopen_min_ms = 200;
  o.reopen_max_ms = 400;
  auto cam = make_camera("127.0.0.1", o);
  auto s = settings(10);
  ASSERT_EQ(cam->configure(s), "");
  ASSERT_EQ(cam->start(), "");
  // The first kSettleFrames frames teach the clock map; more edges (up to 60) until 4 frames
  // came, as a loaded machine makes the fake miss some.
  Delivered before = run_edges(*cam, 5 + drivers::EdgeFramePairer::kSettleFrames, 10, 0,
                               std::chrono::milliseconds(300), {}, {}, 4, 60);
  ASSERT_GE(before.seqs.size(), 4u) << before.edges << " edges, " << before.bad << " bad frames";
  fake.kill();
  const Delivered gone = run_edges(*cam, 25, 10, 20, std::chrono::milliseconds(0));
  bool disconnected = false;
  std::string gone_events;
  for (const auto& e : gone.events) {
    disconnected |= e.kind == CameraEventKind::kDisconnected;
    gone_events += e.message + "\n";
  }
  ASSERT_TRUE(disconnected) << "no frame for 800 ms while triggered: reported\n" << gone_events;
  ASSERT_TRUE(fake.start());
  // Reopening is the backend's own back-off (200-400 ms here) plus Aravis finding and opening
  // the restarted fake. Beside stress-ng, 6 s of edges (the old bound) once ended before the
  // reopen did (no event at all, no frame): wait for the first frame with a generous deadline.
  Delivered after;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  for (int round = 0; after.seqs.empty() && std::chrono::steady_clock::now() < deadline; ++round) {
    Delivered d = run_edges(*cam, 10, 10, 50 + 10 * round, std::chrono::milliseconds(0));
    after.seqs.insert(after.seqs.end(), d.seqs.begin(), d.seqs.end());
    after.events.insert(after.events.end(), d.events.begin(), d.events.end());
    after.bad += d.bad;
  }
  bool reconnected = false;
  std::string events;
  for (const auto& e : after.events) {
    reconnected |= e.kind == CameraEventKind::kReconnected;
    events += e.message + "\n";
  }
  EXPECT_TRUE(reconnected) << events;
  EXPECT_FALSE(after.seqs.empty()) << "frames flow again after the reopen (bad " << after.bad << ")\n" << events;
  EXPECT_GE(cam->health().reopens, 1u);
  cam->stop();
}

// The operator's first command on a new drone: every backend's devices, with the fake
// GigE camera among them.
TEST(Aravis, ListDevicesShowsTheCameraForEveryBackend) {
  test::ExternalFakeGigECamera fake;
  REQUIRE_FAKE(fake);
  FILE* p = ::popen((std::string(UVDAR_DAEMON_BIN) + " --list-devices 2>&1").c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  EXPECT_EQ(::pclose(p), 0);
  EXPECT_NE(out.find("Aravis-Fake-GV01: Aravis Fake, serial GV01, GigEVision at 127.0.0.1"), std::string::npos) << out;
  for (const char* section : {"camera backends:", "clock backends:", "  gpio: ", "v4l2 devices", "usb cameras", "gpio chips"})
    EXPECT_NE(out.find(section), std::string::npos) << section << "\n" << out;
}

TEST(Aravis, FreeRunFramesAreNumberedByTheCamerasFrameCounter) {
  test::ExternalFakeGigECamera fake;
  REQUIRE_FAKE(fake);
  auto cam = make_camera("127.0.0.1");
  auto s = settings(20, TriggerMode::kFreeRun);
  s.exposure_us = 10000;  // the fake's Mono8 ramp unscaled: pixel (0, 0) = frame id mod 255
  ASSERT_NE(cam->validate(s).status, drivers::Validation::Status::kInvalid);
  ASSERT_EQ(cam->configure(s), "");
  EXPECT_FALSE(cam->wants_clock()) << "free-run needs no trigger clock";
  ASSERT_EQ(cam->start(), "");
  // 20 frames, however long a loaded machine takes (beside stress-ng the fake, a process of
  // its own, once sent 11 in 1.5 s at 20 Hz); never more than the camera's rate allows.
  const auto t0 = std::chrono::steady_clock::now();
  const Delivered d = run_edges(*cam, 0, 20, 0, std::chrono::seconds(20), {}, {}, 20);
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  cam->stop();
  ASSERT_GE(d.seqs.size(), 20u) << "frames in " << elapsed_s << " s at 20 Hz, " << d.bad << " bad";
  EXPECT_LE(double(d.seqs.size()), 20 * elapsed_s * 1.3 + 10) << "in " << elapsed_s << " s at 20 Hz (plus the buffers queued)";
  // The number is the camera's own frame counter, which the fake also draws into the
  // frame: a frame lost on the way (or one the fake did not take on a loaded machine)
  // leaves a gap, and no number is ever a count of what arrived.
  for (std::size_t i = 0; i < d.seqs.size(); ++i) {
    if (i > 0) {
      EXPECT_GT(d.seqs[i], d.seqs[i - 1]) << "frame ids increase";
    }
    EXPECT_EQ(d.first_pixels[i], d.seqs[i] % 255) << "frame " << i << " is numbered " << d.seqs[i];
  }
}

// Aravis' fake draws Mono16 frames as a diagonal ramp: pixel (x, y) of frame f is
// (256 (x + y + f) mod 65535) times 1 + gain + log10(exposure / 10 ms), i.e. exactly the ramp
// at 10 ms and gain 0. The 8-bit pixel must be its top byte.
std::uint8_t fake_mono16_top_byte(int x, int y, std::uint64_t frame_id) {
  const std::uint64_t v = (256 * (std::uint64_t(x) + std::uint64_t(y) + frame_id)) % 65535;
  return std::uint8_t(v >> 8);
}

// Frames carry the edge's number, not the fake's frame id: find the id whose ramp the
// frame is (any), and count the pixels that are not that ramp's top byte (the fewest over
// every id whose first row matches).
std::size_t pixels_off_the_ramp(const pipeline::FrameView& v, std::string& first_wrong) {
  std::size_t best = std::size_t(v.width) * v.height + 1;
  for (std::uint64_t f = 0; f < 65535; ++f) {
    bool row_matches = true;
    for (int x = 0; x < v.width && row_matches; ++x) row_matches = v.data[x] == fake_mono16_top_byte(x, 0, f);
    if (!row_matches) continue;
    std::size_t wrong = 0;
    for (int y = 0; y < v.height; ++y)
      for (int x = 0; x < v.width; ++x) wrong += v.row(y)[x] != fake_mono16_top_byte(x, y, f);
    best = std::min(best, wrong);
  }
  if (best > std::size_t(v.width) * v.height)
    first_wrong = "no ramp explains the first row, which starts " + std::to_string(v.data[0]) + " " +
                  std::to_string(v.data[1]) + " " + std::to_string(v.data[2]);
  return best;
}

TEST(Aravis, SixteenBitFramesAreShiftedToEightBits) {
  test::ExternalFakeGigECamera fake;
  REQUIRE_FAKE(fake);
  auto cam = make_camera("127.0.0.1");
  // Free-run: a conversion test, not a pairing test. Triggered, under TSan on two busy cores
  // the pairer rightly made most frames gaps (the fake exposes 0-40 ms after a trigger and its
  // delivery delay swung by more than a quarter period, which re-settles the clock map): 5 of
  // 8 frames in CI (a040457), 2 of 60 edges here.
  auto s = settings(10, TriggerMode::kFreeRun);
  s.pixel_format = "Mono16";
  s.roi = {0, 0, 376, 240};  // not a bandwidth test: 180 KB frames
  s.exposure_us = 10000;     // the fake's ramp unscaled
  ASSERT_NE(cam->validate(s).status, drivers::Validation::Status::kInvalid);
  ASSERT_EQ(cam->configure(s), "");
  ASSERT_EQ(cam->start(), "");
  std::size_t checked = 0, wrong = 0;
  std::string first_wrong;  // why a frame matched no ramp
  // 6 frames, however long a loaded machine takes (up to 20 s).
  const Delivered d = run_edges(*cam, 0, 10, 0, std::chrono::seconds(20), {}, [&](const pipeline::FrameHandle& f) {
    ASSERT_EQ(f.view.width, 376);
    ASSERT_EQ(f.view.height, 240);
    wrong += pixels_off_the_ramp(f.view, first_wrong);
    ++checked;
  }, 6);
  cam->stop();
  EXPECT_GE(checked, 6u) << "in 20 s at 10 Hz; " << d.bad << " bad frames";
  EXPECT_EQ(wrong, 0u) << first_wrong;
}
