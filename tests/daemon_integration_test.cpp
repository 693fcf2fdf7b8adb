// End-to-end: the real uvdar-rx binary on the fakes, a real replay directory, real UDP on
// loopback through the client library, a real sd_notify socket.
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/un.h>

#include <cstring>
#include <set>

#include <cmath>
#include <functional>
#include <map>
#include <optional>
#include <random>

#include "daemon/config.hpp"
#include "daemon_process.hpp"
#include "drivers/recording.hpp"
#include "fakes/fake_camera.hpp"
#include "pipeline/tracker.hpp"
#include "protocol/client.hpp"

using namespace uvdar;
using test::DaemonProcess;

namespace {

std::string base_config(std::uint16_t port, const std::string& extra_daemon = "") {
  return "[daemon]\nwait_for_subscriber = true\nlog_level = \"debug\"\n" + extra_daemon +
         "[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) + "\n";
}

using Reports = std::vector<protocol::FrameReport>;

// Frame reports until `enough` says so or end of stream arrives, within a deadline
// generous enough for a loaded machine: a test waits on what it needs, never on a clock.
Reports collect_until(protocol::Client& client, const std::function<bool(const Reports&)>& enough,
                      std::chrono::milliseconds deadline_in = std::chrono::seconds(30), bool* saw_eos = nullptr) {
  Reports out;
  const auto deadline = std::chrono::steady_clock::now() + deadline_in;
  while (std::chrono::steady_clock::now() < deadline && !enough(out)) {
    auto ev = client.poll(std::chrono::milliseconds(50));
    if (!ev) continue;
    if (auto* r = std::get_if<protocol::FrameReport>(&*ev)) out.push_back(*r);
    if (std::get_if<protocol::EndOfStream>(&*ev)) {
      if (saw_eos) *saw_eos = true;
      break;
    }
  }
  return out;
}

double angle_deg(const std::array<float, 3>& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d v(a[0], a[1], a[2]);
  return std::acos(std::clamp(v.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

}  // namespace

// The first README command, as a test: every simulated LED's ID decoded within the first
// N + 3 frames that arrive in a row, N the samples a new ID needs (17 for the shipped L12
// book and id_false_alarm; a code may start dark for up to 3 frames), and its bearing within
// 0.2 deg of the truth.
TEST(DaemonIntegration, FakeSceneDecodesEveryLedWithAccurateBearings) {
  const auto config_for = [](std::uint16_t port) {
    return base_config(port) + "[[camera]]\nbackend = \"fake\"\n[camera.clock]\nrate_hz = 60\n";
  };
  test::ServingDaemon s = test::start_serving(config_for);
  ASSERT_TRUE(s) << s.why;
  DaemonProcess& d = *s.daemon;
  const std::string cfg = config_for(s.port);
  protocol::Client client(test::client_options(s.port));
  ASSERT_EQ(client.open(), "");
  // The truth: the same config, parsed the same way, gives the same scene and lens.
  const daemon::ConfigResult parsed = daemon::parse_config(cfg, "test");
  ASSERT_TRUE(parsed.ok());
  const auto& opt = std::any_cast<const fakes::FakeCameraOptions&>(parsed.config.cameras[0].spec.options);
  const int N = pipeline::Tracker(parsed.config.codes, parsed.config.tracker, parsed.config.decoder).confirm_samples();
  // Where every ID must have come: at the end of the first N + 3 consecutive trigger
  // sequence numbers all delivered (frames 0 to N + 2 when none is lost). A frame lost on
  // the way (the pipeline drops frames it cannot keep up with: a loaded machine starves the
  // daemon for a while, a sanitizer build is slower) is an erasure: the decoder reads around
  // it, but a code position it leaves unsampled comes round again only a period later, and
  // a gap longer than the hold (L) ends an ID that is not yet confirmed. After the gap the
  // tracks are where a start leaves them, so N + 3 frames without a loss suffice again.
  const auto clean_run_end = [N](const Reports& r) -> std::optional<std::uint64_t> {
    std::uint64_t run = 0;
    for (std::size_t i = 0; i < r.size(); ++i) {
      run = i > 0 && r[i].header.trigger_seq == r[i - 1].header.trigger_seq + 1 ? run + 1 : 1;
      if (run >= std::uint64_t(N + 3)) return r[i].header.trigger_seq;
    }
    return std::nullopt;
  };
  // 150 frames (2.5 s of the fake camera, however long the daemon took to start), and one
  // such run among them.
  const auto reports =
      collect_until(client, [&](const Reports& r) { return r.size() >= 150 && clean_run_end(r).has_value(); });
  ASSERT_GE(reports.size(), 150u) << d.log();
  ASSERT_TRUE(clean_run_end(reports).has_value()) << "never " << N + 3 << " frames in a row without a loss\n"
                                                  << d.log();
  const std::uint64_t id_deadline = *clean_run_end(reports);
  std::vector<fakes::LedTruth> truth;
  opt.scene->leds(0, truth);
  // signal -> frames delivered until its first ID, and its trigger sequence number.
  std::map<int, std::uint64_t> first_decoded, first_id_seq, lost_before;  // lost: seqs with no report
  std::map<int, double> worst_bearing;
  std::map<int, int> measured;  // reports where the LED was detected, not predicted
  int visible = 0;
  for (const auto& led : truth) visible += led.visible() && led.peak > 60;
  ASSERT_EQ(visible, 4) << "the built-in scene shows two arms of each of two drones";
  EXPECT_EQ(reports.front().header.trigger_seq, 0u) << "the cameras waited for the subscriber";
  std::uint64_t delivered = 0;
  for (const auto& r : reports) {
    ++delivered;
    opt.scene->leds(r.header.trigger_seq, truth);
    for (const auto& led : truth) {
      if (!(led.visible() && led.peak > 60)) continue;
      for (const auto& t : r.targets) {
        if (t.signal_id != led.signal) continue;
        if (!first_decoded.count(led.signal)) {
          first_decoded[led.signal] = delivered;
          first_id_seq[led.signal] = r.header.trigger_seq;
          lost_before[led.signal] = r.header.trigger_seq + 1 - delivered;
        }
        EXPECT_EQ(t.target_id, led.signal / 4);
        if (!(t.flags & protocol::kTargetPredicted)) {
          ++measured[led.signal];
          worst_bearing[led.signal] = std::max(worst_bearing[led.signal], angle_deg(t.bearing_camera, led.bearing));
        }
      }
    }
    for (const auto& t : r.targets) {
      if (t.signal_id < 0) continue;
      bool exists = false;
      for (const auto& led : truth) exists |= led.signal == t.signal_id && led.visible() && led.peak > 60;
      EXPECT_TRUE(exists) << "false ID " << t.signal_id << " at seq " << r.header.trigger_seq;
    }
  }
  for (const auto& led : truth) {
    if (!(led.visible() && led.peak > 60)) continue;
    ASSERT_TRUE(first_decoded.count(led.signal)) << "signal " << led.signal << " never decoded\n" << d.log();
    EXPECT_LE(first_id_seq[led.signal], id_deadline)
        << "signal " << led.signal << " (trigger seq; " << first_decoded[led.signal] << " frames delivered, "
        << lost_before[led.signal] << " lost before)";
    // A signal only ever predicted would keep a worst bearing of 0: its bearing must have
    // been measured, in about half of the frames (the LED blinks), to count as checked.
    EXPECT_GE(measured[led.signal], 20) << "signal " << led.signal << " was measured too rarely to check its bearing";
    EXPECT_LT(worst_bearing[led.signal], 0.2) << "signal " << led.signal;
  }
  EXPECT_EQ(client.stats().lost_datagrams, 0u);
  EXPECT_EQ(d.stop(), 0) << d.log();
}

// A recording the test makes (with a two-frame gap), replayed as fast as possible: the gap
// is flagged, the IDs survive it, end-of-stream arrives and the daemon exits 0.
TEST(DaemonIntegration, ReplayOfAGeneratedRecordingEndsCleanly) {
  const std::string dir = test::temp_path("recording");
  std::filesystem::remove_all(dir);
  {
    auto calib = pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "b");
    auto scene = std::make_shared<fakes::SceneModel>(fakes::builtin_scene(), pipeline::CodeBook::builtin_l12(),
                                                     pipeline::make_ocam(calib.calib));
    drivers::CameraSpec spec;
    spec.options = fakes::FakeCameraOptions{scene};
    std::string err;
    auto cam = fakes::make_fake_camera(spec, err);
    ASSERT_TRUE(cam);
    ASSERT_EQ(cam->configure({}), "");
    ASSERT_EQ(cam->start(), "");
    drivers::RecordingWriter w;
    ASSERT_EQ(w.open(dir), "");
    for (std::uint64_t seq = 0; seq < 80; ++seq) {
      if (seq == 40 || seq == 41) continue;
      cam->trigger({drivers::EdgeKind::kRising, std::int64_t(seq) * 16'666'667, seq});
      pipeline::FrameHandle f;
      drivers::CameraEvent ev;
      ASSERT_EQ(cam->acquire(f, ev), drivers::AcquireResult::kFrame);
      ASSERT_EQ(w.write(f.view, seq, 1'700'000'000'000'000'000 + std::int64_t(seq) * 16'666'667, 1000), "");
      f.release();
    }
  }
  test::ServingDaemon s = test::start_serving([&](std::uint16_t port) {
    return base_config(port) + "[[camera]]\nbackend = \"replay\"\n[camera.replay]\npath = \"" + dir + "\"\nspeed = 0\n";
  });
  ASSERT_TRUE(s) << s.why;
  DaemonProcess& d = *s.daemon;
  protocol::Client client(test::client_options(s.port));
  ASSERT_EQ(client.open(), "");
  bool eos = false;
  const auto reports = collect_until(client, [](const Reports&) { return false; }, std::chrono::seconds(30), &eos);
  EXPECT_TRUE(eos) << d.log();
  EXPECT_EQ(d.wait_exit(std::chrono::seconds(30)), 0) << d.log();
  ASSERT_EQ(reports.size(), 78u) << "every recorded frame, none dropped\n" << d.log();
  std::set<int> ids;
  int gaps = 0, wrong = 0;
  for (const auto& r : reports) {
    if (r.header.flags & protocol::kFrameGapBefore) {
      ++gaps;
      EXPECT_EQ(r.header.trigger_seq, 42u);
    }
    EXPECT_EQ(r.header.t_trigger_real_ns, 1'700'000'000'000'000'000 + std::int64_t(r.header.trigger_seq) * 16'666'667)
        << "the recorded trigger time is reported";
    for (const auto& t : r.targets) {
      if (t.signal_id >= 0) ids.insert(t.signal_id);
      wrong += t.signal_id >= 0 && t.signal_id != 0 && t.signal_id != 2 && t.signal_id != 4 && t.signal_id != 6;
    }
    if (r.header.trigger_seq > 42) {  // right after the gap, all four still decoded
      std::set<int> here;
      for (const auto& t : r.targets) here.insert(t.signal_id);
      EXPECT_TRUE(here.count(0) && here.count(2) && here.count(4) && here.count(6)) << "seq " << r.header.trigger_seq;
    }
  }
  EXPECT_EQ(gaps, 1);
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(ids, (std::set<int>{0, 2, 4, 6}));
  std::filesystem::remove_all(dir);
}

// Plays systemd: a notify socket receives READY=1, STATUS=... and WATCHDOG=1.
TEST(DaemonIntegration, NotifiesSystemdReadyStatusAndWatchdog) {
  const std::string sock_path = test::temp_path("notify.sock");
  ::unlink(sock_path.c_str());
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, sock_path.c_str(), sizeof addr.sun_path - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  test::ServingDaemon s = test::start_serving(
      [](std::uint16_t port) {
        return "[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) + "\n[[camera]]\nbackend = \"fake\"\n";
      },
      {}, {{"NOTIFY_SOCKET", sock_path}, {"WATCHDOG_USEC", "600000"}, {"WATCHDOG_PID", "$PID"}});
  ASSERT_TRUE(s) << s.why;
  DaemonProcess& d = *s.daemon;
  bool ready = false, status = false, watchdog = false;
  std::string last_status;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  bool streaming = false;
  while (std::chrono::steady_clock::now() < deadline && !(ready && streaming && watchdog)) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    char buf[4096];
    const ssize_t n = ::recv(fd, buf, sizeof buf - 1, 0);
    if (n <= 0) continue;
    const std::string msg(buf, std::size_t(n));
    ready |= msg.find("READY=1") != std::string::npos;
    watchdog |= msg.find("WATCHDOG=1") != std::string::npos;
    if (msg.find("STATUS=") != std::string::npos) {
      status = true;
      last_status = msg;
      streaming |= msg.find("streaming") != std::string::npos;
    }
  }
  EXPECT_TRUE(ready) << d.log();
  EXPECT_TRUE(status);
  EXPECT_TRUE(watchdog);
  EXPECT_TRUE(streaming) << "STATUS= reports the camera streaming; last: " << last_status;
  EXPECT_EQ(d.stop(), 0);
  ::close(fd);
  ::unlink(sock_path.c_str());
}

// Garbage, truncated and forged datagrams are dropped and counted; service goes on.
// Garbage, truncated and forged datagrams are dropped and counted; service goes on. The
// kernel may drop datagrams when the daemon's socket queue is full (a loaded machine):
// those never reached the daemon and are read from the kernel's own counter, so the
// daemon must have counted every other one.
TEST(DaemonIntegration, HostileDatagramsAreDroppedCountedAndHarmless) {
  test::ServingDaemon s = test::start_serving([](std::uint16_t port) {
    return "[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) +
           "\nstatus_interval_ms = 200\n[[camera]]\nbackend = \"fake\"\n";
  });
  ASSERT_TRUE(s) << s.why;
  DaemonProcess& d = *s.daemon;
  const std::uint16_t port = s.port;
  // A subscriber first: it watches the count and the frames.
  protocol::Client client(test::client_options(port));
  ASSERT_EQ(client.open(), "");
  const auto kernel_before = test::udp_socket_counters(port);
  ASSERT_TRUE(kernel_before) << "no socket on port " << port << " in /proc/net/udp";
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(port);
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::mt19937 rng(5);
  std::uint64_t sent = 0;
  protocol::Datagram valid;
  const std::size_t valid_len = protocol::encode(valid, 0, protocol::Confirm{1, 2, 3});  // forged cookie
  std::uint64_t malformed = 0;
  std::size_t frames = 0;
  const auto poll_once = [&](int ms) {
    auto ev = client.poll(std::chrono::milliseconds(ms));
    if (!ev) return false;
    if (std::get_if<protocol::FrameReport>(&*ev)) ++frames;
    if (auto* st = std::get_if<protocol::StatusReport>(&*ev)) malformed = std::max(malformed, st->header.malformed_datagrams);
    return true;
  };
  for (int i = 0; i < 3000; ++i) {
    // Up to 1500 bytes: some longer than any protocol datagram (1200).
    std::vector<std::uint8_t> junk(1 + rng() % 1500);
    for (auto& b : junk) b = std::uint8_t(rng());
    if (i % 3 == 0) junk.assign(valid.begin(), valid.begin() + long(1 + rng() % (valid_len - 1)));  // truncated
    if (i % 3 == 1 && junk.size() >= 4) std::memcpy(junk.data(), "UVDR", 4);
    sent += ::sendto(fd, junk.data(), junk.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to) > 0;
    if (i % 10 == 9) {
      // Stay inside the daemon's socket queue (wait, briefly, until it has read most of
      // what is queued) and keep the client's drained.
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
      while (std::chrono::steady_clock::now() < until) {
        const auto k = test::udp_socket_counters(port);
        if (!k || k->rx_queue_bytes < 32 * 1024) break;
        poll_once(1);
      }
      while (poll_once(0)) {
      }
    }
  }
  // Forged confirm (wrong cookie) is refused, never subscribed, and not malformed.
  ::sendto(fd, valid.data(), valid_len, 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
  ::close(fd);
  // Until the status has counted every datagram the kernel delivered, and frames kept coming.
  const auto kernel_drops = [&] {
    const auto k = test::udp_socket_counters(port);
    return k ? k->drops - kernel_before->drops : 0;
  };
  const std::size_t frames_before = frames;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < deadline && (frames < frames_before + 30 || malformed + kernel_drops() < sent))
    poll_once(50);
  const std::uint64_t dropped_by_kernel = kernel_drops();
  EXPECT_GE(frames, frames_before + 30) << "frames keep coming\n" << d.log();
  EXPECT_GE(malformed + dropped_by_kernel, sent)
      << "every hostile datagram that reached the daemon is counted in the status (" << malformed << " counted, "
      << dropped_by_kernel << " dropped by the kernel, " << sent << " sent)\n" << d.log();
  EXPECT_LE(malformed, sent) << "nothing else was malformed, the forged confirm included";
  EXPECT_LT(dropped_by_kernel, sent / 2) << "most datagrams reached the daemon: the test checked what it says";
  RecordProperty("kernel_drops", std::to_string(dropped_by_kernel));
  EXPECT_EQ(d.stop(), 0) << d.log();
}

TEST(DaemonIntegration, RefusesSubscribersBeyondTheLimit) {
  test::ServingDaemon s = test::start_serving([](std::uint16_t port) {
    return "[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) + "\nmax_subscribers = 1\n[[camera]]\nbackend = \"fake\"\n";
  });
  ASSERT_TRUE(s) << s.why;
  DaemonProcess& d = *s.daemon;
  protocol::Client first(test::client_options(s.port)), second(test::client_options(s.port));
  ASSERT_EQ(first.open(), "");
  bool first_ok = false;
  auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!first_ok && std::chrono::steady_clock::now() < deadline)
    if (auto ev = first.poll(std::chrono::milliseconds(50))) first_ok = std::get_if<protocol::Subscribed>(&*ev);
  ASSERT_TRUE(first_ok) << d.log();
  ASSERT_EQ(second.open(), "");
  bool refused = false;
  deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!refused && std::chrono::steady_clock::now() < deadline) {
    (void)first.poll(std::chrono::milliseconds(0));  // keep the first one's lease renewed
    if (auto ev = second.poll(std::chrono::milliseconds(50)))
      if (auto* f = std::get_if<protocol::Refused>(&*ev)) refused = f->reason == protocol::RefuseReason::kFull;
  }
  EXPECT_TRUE(refused);
  EXPECT_FALSE(second.subscribed());
}

// A static destination gets the frame reports without subscribing: consecutive frames
// of camera 0 carrying the built-in scene's four IDs at plausible places.
TEST(DaemonIntegration, StaticDestinationReceivesWithoutSubscribing) {
  protocol::ClientOptions o;
  o.subscribe = false;
  o.listen_address = "127.0.0.1";
  o.listen_port = 0;  // the kernel picks a free one: no race
  protocol::Client listener(o);
  ASSERT_EQ(listener.open(), "");
  const std::uint16_t listen_port = listener.local_port();
  ASSERT_NE(listen_port, 0);
  const auto config_for = [&](std::uint16_t port) {
    return "[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) + "\nstatic_destinations = [\"127.0.0.1:" +
           std::to_string(listen_port) + "\"]\n[[camera]]\nbackend = \"fake\"\n";
  };
  test::ServingDaemon s = test::start_serving(config_for);
  ASSERT_TRUE(s) << s.why;
  DaemonProcess& d = *s.daemon;
  const daemon::ConfigResult parsed = daemon::parse_config(config_for(s.port), "test");
  ASSERT_TRUE(parsed.ok());
  const pipeline::CameraModel& lens = *parsed.config.cameras[0].model;
  const std::set<int> scene_ids{0, 2, 4, 6};
  const auto ids_in = [](const Reports& r) {
    std::set<int> ids;
    for (const auto& f : r)
      for (const auto& t : f.targets)
        if (t.signal_id >= 0) ids.insert(t.signal_id);
    return ids;
  };
  // Until 30 reports have come and every ID was seen (counted from the first report, not
  // from the daemon's start).
  const auto reports = collect_until(listener, [&](const Reports& r) { return r.size() >= 30 && ids_in(r) == scene_ids; });
  ASSERT_GE(reports.size(), 30u) << d.log();
  EXPECT_EQ(ids_in(reports), scene_ids) << d.log();
  EXPECT_FALSE(listener.subscribed());
  for (std::size_t i = 0; i < reports.size(); ++i) {
    const auto& r = reports[i];
    EXPECT_EQ(r.header.camera_id, 0);
    if (i > 0) {
      EXPECT_GT(r.header.trigger_seq, reports[i - 1].header.trigger_seq) << "frames in order";
    }
    EXPECT_EQ(r.targets.size(), r.header.total_targets);
    for (const auto& t : r.targets) {
      EXPECT_TRUE(t.signal_id == protocol::kUnknownId || scene_ids.count(t.signal_id)) << "false ID " << t.signal_id;
      if (t.signal_id >= 0) {
        EXPECT_EQ(t.target_id, t.signal_id / 4);
      }
      EXPECT_TRUE(t.x >= 0 && t.x < 752 && t.y >= 0 && t.y < 480) << t.x << "," << t.y;
      const double norm = std::hypot(t.bearing_camera[0], t.bearing_camera[1], t.bearing_camera[2]);
      EXPECT_NEAR(norm, 1.0, 1e-3) << "a unit bearing";
      EXPECT_LT(angle_deg(t.bearing_camera, lens.pixel_to_ray(t.x, t.y)), 0.01)
          << "the bearing is the lens's ray through the reported pixel " << t.x << "," << t.y;
    }
  }
  EXPECT_EQ(listener.stats().lost_datagrams, 0u);
}

TEST(DaemonIntegration, ListenToolPrintsJsonFrameReports) {
  test::ServingDaemon s = test::start_serving([](std::uint16_t port) { return base_config(port) + "[[camera]]\nbackend = \"fake\"\n"; });
  ASSERT_TRUE(s) << s.why;
  DaemonProcess& d = *s.daemon;
  // 120 reports, not 30: the first ID needs L = 12 frames in a row, and beside a CPU hog the
  // fake camera's frames come with gaps (stress-ng --cpu 2 once left signal 0 decoded in 1
  // of the first 30 frames). Two seconds of frames at 60 Hz, still well past the first ID.
  constexpr int kLines = 120;
  const std::string out = test::temp_path("listen.json");
  const std::string cmd = std::string(UVDAR_LISTEN_BIN) + " --port " + std::to_string(s.port) +
                          " --json --count " + std::to_string(kLines) + " --duration 120 > " + out + " 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << d.log();
  std::ifstream in(out);
  std::string line;
  int lines = 0, with_ids = 0;
  while (std::getline(in, line)) {
    ++lines;
    for (const char* key : {"\"camera\":", "\"seq\":", "\"t_trigger_ns\":", "\"targets\":["})
      EXPECT_NE(line.find(key), std::string::npos) << key << " in " << line;
    with_ids += line.find("\"id\":0,") != std::string::npos;
  }
  EXPECT_EQ(lines, kLines);
  EXPECT_GT(with_ids, 5) << "signal 0 decoded within the first " << kLines << " frames";
  std::filesystem::remove(out);
}

// Two cameras, each with its own pipeline; camera 1 records its frames while running.
TEST(DaemonIntegration, TwoCamerasAndRecordingWhileRunning) {
  const std::string dir = test::temp_path("live-recording");
  std::filesystem::remove_all(dir);
  test::ServingDaemon s = test::start_serving([&](std::uint16_t port) {
    return base_config(port) + "[[camera]]\nid = 0\nbackend = \"fake\"\n[[camera]]\nid = 1\nbackend = \"fake\"\nrecord = \"" + dir +
           "\"\n[camera.fake]\nseed = 7\n[[camera.fake.transmitter]]\nlateral_m = 0.5\ndistance_m = 8.0\nsignals = [8, 9, 10, 11]\n";
  });
  ASSERT_TRUE(s) << s.why;
  DaemonProcess& d = *s.daemon;
  protocol::Client client(test::client_options(s.port));
  ASSERT_EQ(client.open(), "");
  // Until both cameras show their IDs (under a loaded sanitizer build two rendering fake
  // cameras and the recorder drop frames, so this may take several seconds).
  std::map<std::uint16_t, std::set<int>> ids;
  const auto both_seen = [&](const Reports& reports) {
    for (const auto& r : reports)
      for (const auto& t : r.targets)
        if (t.signal_id >= 0) ids[r.header.camera_id].insert(t.signal_id);
    return ids[0] == std::set<int>{0, 2, 4, 6} && ids[1] == std::set<int>{8, 9};
  };
  (void)collect_until(client, [&](const Reports& r) { return !r.empty() && both_seen({r.back()}); }, std::chrono::seconds(60));
  // Let the recorder write a while: until it has more than 20 frames on disk.
  const auto recorded = [&] {
    std::size_t n = 0;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(dir, ec)) n += e.path().extension() == ".pgm";
    return n;
  };
  (void)collect_until(client, [&](const Reports&) { return recorded() > 21; });
  EXPECT_EQ(ids[0], (std::set<int>{0, 2, 4, 6})) << d.log();
  EXPECT_EQ(ids[1], (std::set<int>{8, 9})) << "camera 1 sees its own scene\n" << d.log();
  EXPECT_EQ(d.stop(), 0) << d.log();
  drivers::RecordingReader rec;
  ASSERT_EQ(rec.open(dir), "") << d.log();
  EXPECT_GT(rec.entries().size(), 20u);
  std::vector<std::uint8_t> px(752 * 480);
  EXPECT_EQ(rec.read_frame(rec.entries().size() / 2, px.data(), 752, 480), "");
  for (std::size_t i = 1; i < rec.entries().size(); ++i)
    EXPECT_GT(rec.entries()[i].seq, rec.entries()[i - 1].seq);
  std::filesystem::remove_all(dir);
}

TEST(DaemonIntegration, CheckConfigReportsFileAndLine) {
  DaemonProcess d("[[camera]]\nbackend = \"fake\"\n[camera.detector]\nthreshold = 999\n", {"--check-config"});
  EXPECT_EQ(d.wait_exit(std::chrono::seconds(30)), 2);
  EXPECT_NE(d.log().find(".toml:4: 'camera[0].detector.threshold'"), std::string::npos) << d.log();
}
