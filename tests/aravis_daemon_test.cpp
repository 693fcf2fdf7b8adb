// The whole chain over a real GenICam stream: Aravis' fake GigE camera in this process
// draws each frame with the scene renderer (two drones blinking L12 codes); the real
// uvdar-rx binary opens it over GigE Vision on loopback (backend "aravis", software
// trigger on its fake 30 Hz clock), decodes, and streams to this test's UDP client.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>

#include "daemon/config.hpp"
#include "daemon_process.hpp"
#include "drivers/time_util.hpp"
#include "fake_gige_camera.hpp"
#include "fakes/fake_camera.hpp"
#include "fakes/frame_renderer.hpp"
#include "protocol/client.hpp"

using namespace uvdar;

namespace {
// The daemon on an Aravis camera at 127.0.0.1 with a fake clock; `extra_network` and
// `extra_aravis` are appended to those tables.
std::string aravis_config(std::uint16_t port, double rate_hz, const std::string& extra_network = "",
                          const std::string& extra_aravis = "") {
  return "[daemon]\nwait_for_subscriber = true\n[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) +
         "\n" + extra_network + "[[camera]]\nbackend = \"aravis\"\ntrigger = \"software\"\nroi = [0, 0, 752, 480]\n" +
         "exposure_us = 1000\n[camera.clock]\nbackend = \"fake\"\nrate_hz = " + std::to_string(rate_hz) +
         // 16000-byte packets: loopback charges an 8000-byte one a 16 KiB block, which
         // matters where Aravis reads the stream through its UDP socket (no CAP_NET_RAW).
         "\n[camera.aravis]\ndevice = \"127.0.0.1\"\npacket_size = 16000\n" + extra_aravis;
}
}  // namespace

TEST(AravisDaemon, DecodesTheRightIdsFromAGigEVisionCamera) {
  // The scene the fake default renders, from the same config parser.
  const daemon::ConfigResult fake_cfg = daemon::parse_config("[[camera]]\nbackend = \"fake\"\n", "scene");
  ASSERT_TRUE(fake_cfg.ok());
  const auto& opt = std::any_cast<const fakes::FakeCameraOptions&>(fake_cfg.config.cameras[0].spec.options);
  fakes::FrameRenderer renderer(opt.scene);
  std::vector<fakes::LedTruth> truth;
  // The LEDs blink on a clock, as real ones do: each frame shows them at the moment the
  // camera took it. The daemon's fake 30 Hz clock puts its edges on whole multiples of the
  // period of CLOCK_MONOTONIC, so the LED bit changes half a period after each edge. A
  // trigger the camera missed or a frame taken late then looks to the daemon as it would on
  // a drone, not as a code that skipped a bit.
  const std::int64_t bit_ns = std::llround(1e9 / 30);
  std::int64_t first_bit = -1;  // the fill callback runs on the camera's one thread
  test::InProcessFakeGigECamera camera("UVDAR1", [&](std::uint8_t* data, int w, int h, std::uint64_t) {
    const std::int64_t now = drivers::mono_ns();
    const std::int64_t bit = (now + bit_ns / 2) / bit_ns;
    if (first_bit < 0) first_bit = bit;  // the scene's time starts with the first frame
    if (w == renderer.width() && h == renderer.height()) renderer.render(std::uint64_t(bit - first_bit), data, truth);
  });
  ASSERT_TRUE(camera.running()) << "the in-process fake GigE camera could not bind 127.0.0.1:3956";

  const std::uint16_t port = test::free_udp_port();
  test::DaemonProcess d(aravis_config(port, 30));
  protocol::Client client(test::client_options(port));
  ASSERT_EQ(client.open(), "");

  std::vector<fakes::LedTruth> leds;
  opt.scene->leds(0, leds);
  std::set<int> visible;
  for (const auto& led : leds)
    if (led.visible() && led.peak > 60) visible.insert(led.signal);
  ASSERT_EQ(visible.size(), 4u);

  std::map<int, int> decoded;  // signal -> frames reporting it
  std::set<int> wrong;
  std::string wrong_text;  // frame, track, signal: for the failure message
  std::size_t reports = 0;
  protocol::CameraStatus status{};
  // A generous deadline, which the loop leaves as soon as it has what it needs (about 3 s
  // on a quiet machine): beside stress-ng the in-process fake, starved, once drew 10 frames
  // in 8 s, and another run's daemon reopened the camera after 2 s without a frame.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < deadline) {
    auto ev = client.poll(std::chrono::milliseconds(50));
    if (!ev) continue;
    if (auto* st = std::get_if<protocol::StatusReport>(&*ev); st && !st->cameras.empty()) status = st->cameras[0];
    auto* r = std::get_if<protocol::FrameReport>(&*ev);
    if (!r) continue;
    ++reports;
    for (const auto& t : r->targets) {
      if (t.signal_id < 0) continue;
      if (!visible.count(t.signal_id) || t.target_id != t.signal_id / 4) {
        wrong.insert(t.signal_id);
        wrong_text += "seq " + std::to_string(r->header.trigger_seq) + " track " + std::to_string(t.track_id) + " signal " +
                      std::to_string(t.signal_id) + "\n";
      } else {
        ++decoded[t.signal_id];
      }
    }
    // Until every LED has been decoded for a while (a loaded machine costs gaps, and every
    // gap delays a decode), or the deadline.
    if (std::all_of(visible.begin(), visible.end(), [&](int sig) { return decoded[sig] > 10; }) && reports > 90) break;
  }
  // Where the frames went, for every failure below: a loaded machine costs frames in the
  // camera's thread, on loopback, or in the daemon, and each has its own counter.
  const std::string counts = "camera drew " + std::to_string(camera.frames()) + " frames; daemon (last status): frames " +
                             std::to_string(status.frames) + ", triggers " + std::to_string(status.triggers) + ", missed " +
                             std::to_string(status.missed_triggers) + ", bad " + std::to_string(status.bad_frames) +
                             ", frames without edge " + std::to_string(status.frames_without_edge) + ", edges without frame " +
                             std::to_string(status.edges_without_frame) + ", reopens " + std::to_string(status.reopens) +
                             "; reports " + std::to_string(reports) + "\n";
  EXPECT_GT(reports, 60u) << "frames over GigE Vision at 30 Hz\n" << counts << d.log();
  EXPECT_GT(camera.frames(), 60u) << "frames the camera drew";
  for (int s : visible) EXPECT_GT(decoded[s], 10) << "signal " << s << " decoded\n" << counts << d.log();
  EXPECT_TRUE(wrong.empty()) << "false IDs: " << wrong.size() << "\n" << wrong_text << counts << d.log();
  EXPECT_EQ(status.state, protocol::CameraState::kStreaming) << counts;
  EXPECT_EQ(d.stop(), 0) << d.log();
}

// The camera disappears (its process killed) and comes back: the daemon keeps serving its
// subscribers throughout, says "error" while it is gone, and streams again after the
// reopen, which the status message counts.
TEST(AravisDaemon, KeepsServingWhileTheCameraIsLostAndReopensIt) {
  test::ExternalFakeGigECamera camera;
  ASSERT_TRUE(camera.running()) << "arv-fake-gv-camera-0.8 did not start (install aravis-tools)";
  const std::uint16_t port = test::free_udp_port();
  test::DaemonProcess d(aravis_config(port, 10, "status_interval_ms = 200\n",
                                      "stall_timeout_ms = 800\nreopen_min_ms = 200\nreopen_max_ms = 500\n"));
  protocol::Client client(test::client_options(port));
  ASSERT_EQ(client.open(), "");
  // Waits for a status whose camera record satisfies `pred`; counts statuses on the way.
  int statuses = 0;
  auto wait_status = [&](auto pred, std::chrono::seconds limit) {
    const auto deadline = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < deadline) {
      auto ev = client.poll(std::chrono::milliseconds(50));
      if (!ev) continue;
      auto* st = std::get_if<protocol::StatusReport>(&*ev);
      if (!st || st->cameras.empty()) continue;
      ++statuses;
      if (pred(st->cameras[0])) return true;
    }
    return false;
  };
  ASSERT_TRUE(wait_status([](const protocol::CameraStatus& c) { return c.state == protocol::CameraState::kStreaming && c.frames > 5; },
                          std::chrono::seconds(10)))
      << d.log();
  camera.kill();
  const int before = statuses;
  ASSERT_TRUE(wait_status([](const protocol::CameraStatus& c) { return c.state == protocol::CameraState::kError; },
                          std::chrono::seconds(10)))
      << "the loss is reported\n" << d.log();
  ASSERT_TRUE(camera.start());
  ASSERT_TRUE(wait_status(
      [](const protocol::CameraStatus& c) { return c.state == protocol::CameraState::kStreaming && c.reopens >= 1; },
      std::chrono::seconds(20)))
      << d.log();
  EXPECT_GT(statuses - before, 5) << "status kept coming while the camera was gone";
  std::uint64_t frames_then = 0;
  ASSERT_TRUE(wait_status([&](const protocol::CameraStatus& c) { frames_then = c.frames; return true; }, std::chrono::seconds(3)));
  // A generous deadline: beside stress-ng the restarted fake (a process of its own, starved
  // by the hogs) once stalled for 800 ms and then left a trigger command unacknowledged
  // through all of Aravis' retries, so the daemon reopened it twice more, and the 5 s this
  // wait had ended before frames came (the reopens were reported, as they should be).
  ASSERT_TRUE(wait_status([&](const protocol::CameraStatus& c) { return c.frames > frames_then + 5; }, std::chrono::seconds(30)))
      << "frames flow again\n" << d.log();
  EXPECT_EQ(d.stop(), 0) << d.log();
}
