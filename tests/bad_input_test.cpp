// Bad input through the real binaries: a recording whose PGM header claims an absurd size,
// configs that --check-config must reject exactly as start-up does (exit 2, file:line),
// and non-finite numbers on the wire reaching uvdar-listen --json.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "daemon_process.hpp"
#include "protocol/wire.hpp"
#include "tools/frame_report_json.hpp"

using uvdar::test::DaemonProcess;
using namespace std::chrono_literals;

namespace {

// A recording directory with frames.csv listing `frames` (file names) and those files.
struct Recording {
  std::filesystem::path dir;
  explicit Recording(const std::string& name) : dir(uvdar::test::temp_path("rec-" + name)) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
  }
  ~Recording() { std::filesystem::remove_all(dir); }
  void frame(const std::string& file, const std::string& bytes) const { std::ofstream(dir / file, std::ios::binary) << bytes; }
  void csv(const std::vector<std::string>& files) const {
    std::ofstream out(dir / "frames.csv");
    out << "seq,t_trigger_ns,exposure_us,file\n";
    for (std::size_t i = 0; i < files.size(); ++i) out << i + 1 << "," << (i + 1) * 16'666'667 << ",1000," << files[i] << "\n";
  }
};

std::string good_pgm() { return "P5\n752 480\n255\n" + std::string(752 * 480, '\x06'); }

std::string replay_config(const Recording& rec, double speed = 0) {
  return "[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(uvdar::test::free_udp_port()) +
         "\n[[camera]]\nbackend = \"replay\"\ntrigger = \"free-run\"\n[camera.clock]\nbackend = \"none\"\n"
         "[camera.replay]\npath = \"" + rec.dir.string() + "\"\nspeed = " + std::to_string(speed) + "\n";
}

// Runs the daemon to its exit (30 s at most: these configs must end on their own).
int run_to_exit(DaemonProcess& d) {
  const int rc = d.wait_exit(30s);
  return rc;
}

}  // namespace

// Before the limit: std::bad_alloc from FramePool's constructor, SIGABRT (exit -1 here).
TEST(BadInput, HugePgmHeaderIsAConfigErrorNotAnAbort) {
  Recording rec("huge");
  rec.frame("f1.pgm", "P5\n1000000 1000000\n255\n");
  rec.csv({"f1.pgm"});
  for (const bool check : {true, false}) {
    DaemonProcess d(replay_config(rec), check ? std::vector<std::string>{"--check-config"} : std::vector<std::string>{});
    EXPECT_EQ(run_to_exit(d), 2) << (check ? "--check-config\n" : "start\n") << d.log();
    const std::string log = d.log();
    EXPECT_NE(log.find(".toml:10: 'camera[0].replay.path': " + (rec.dir / "f1.pgm").string() +
                       ": frame size 1000000x1000000 exceeds the limit (16384 pixels a side, 64 Mpx)"),
              std::string::npos)
        << log;
  }
}

// A damaged frame later in the recording is a bad frame, counted; the replay goes on to
// its end and the daemon exits normally.
TEST(BadInput, DamagedFrameInsideARecordingIsSkippedNotFatal) {
  Recording rec("damaged");
  rec.frame("ok.pgm", good_pgm());
  rec.frame("huge.pgm", "P5\n1000000 1000000\n255\n");
  rec.frame("junk.pgm", "P5\n752 480\n65535\n\x01\x02");  // truncated 16-bit
  rec.csv({"ok.pgm", "huge.pgm", "junk.pgm", "ok.pgm"});
  DaemonProcess d(replay_config(rec));
  EXPECT_EQ(run_to_exit(d), 0) << d.log();
  EXPECT_NE(d.log().find("every camera reached end of stream"), std::string::npos) << d.log();
  EXPECT_NE(d.log().find("bad 2"), std::string::npos) << d.log();
}

// Each of these passed --check-config (exit 0) and then failed at start (exit 1, or 2 with
// no line), or started and misbehaved (NaN). Now both reject it with exit 2 on its line.
TEST(BadInput, CheckConfigRejectsWhatStartUpRejects) {
  Recording rec("ok");
  rec.frame("ok.pgm", good_pgm());
  rec.csv({"ok.pgm"});
  const std::string head = "[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(uvdar::test::free_udp_port()) + "\n";
  struct Case {
    std::string what, body;  // body starts on line 4
    int line;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"missing replay path", "[[camera]]\nbackend = \"replay\"\n[camera.replay]\npath = \"/nonexistent/flight\"\n", 7,
       "'camera[0].replay.path': /nonexistent/flight/frames.csv: cannot open"},
      {"unknown clock backend", "[[camera]]\nbackend = \"fake\"\n[camera.clock]\nbackend = \"gpoi\"\n", 7,
       "'camera[0].clock.backend' = 'gpoi' is not a clock backend"},
      {"unknown camera backend", "[[camera]]\nbackend = \"aravsi\"\n", 5,
       "'camera[0].backend' = 'aravsi' is not a camera backend"},
      {"exposure nan", "[[camera]]\nbackend = \"fake\"\nexposure_us = nan\n", 6,
       "'camera[0].exposure_us' = nan is not a finite number"},
      {"gate nan", "[tracker]\ngate_px = nan\n[[camera]]\nbackend = \"fake\"\n", 5,
       "'tracker.gate_px' = nan is not a finite number"},
      {"replay speed nan",
       "[[camera]]\nbackend = \"replay\"\n[camera.replay]\npath = \"" + rec.dir.string() + "\"\nspeed = nan\n", 8,
       "'camera[0].replay.speed' = nan is not a finite number"},
      {"intrinsics nan",
       "[[camera]]\nbackend = \"fake\"\n[camera.calibration]\nmodel = \"pinhole\"\nintrinsics = [500, nan, 376, 240]\n", 8,
       "'camera[0].calibration.intrinsics[1]' = nan is not a finite number"},
      {"output trigger without clock",
       "[[camera]]\nbackend = \"none\"\ntrigger = \"output\"\n[camera.clock]\nbackend = \"none\"\n"
       "[camera.trigger_output]\nline = 3\n",
       6, "trigger = \"output\" times its pulses from the clock"},
  };
  for (const Case& c : cases)
    for (const bool check : {true, false}) {
      DaemonProcess d(head + c.body, check ? std::vector<std::string>{"--check-config"} : std::vector<std::string>{});
      const std::string mode = check ? " (--check-config)" : " (start)";
      EXPECT_EQ(run_to_exit(d), 2) << c.what << mode << "\n" << d.log();
      const std::string log = d.log();
      EXPECT_NE(log.find(".toml:" + std::to_string(c.line) + ": " + c.message), std::string::npos)
          << c.what << mode << "\n" << log;
    }
}

TEST(BadInput, CheckConfigStillAcceptsAGoodReplayConfig) {
  Recording rec("good");
  rec.frame("ok.pgm", good_pgm());
  rec.csv({"ok.pgm"});
  DaemonProcess d(replay_config(rec), {"--check-config"});
  EXPECT_EQ(run_to_exit(d), 0) << d.log();
}

namespace {

uvdar::protocol::TargetRecord non_finite_target() {
  uvdar::protocol::TargetRecord t;
  t.track_id = 7;
  t.signal_id = 2;
  t.target_id = -1;
  t.x = std::nanf("");
  t.y = 12.5f;
  t.bearing_camera = {0.f, 0.f, 1.f};
  t.bearing_body = {INFINITY, -INFINITY, 0.25f};
  t.confidence = std::nanf("");
  t.peak = 200;
  t.age_frames = 3;
  return t;
}

}  // namespace

TEST(ListenJson, NonFiniteNumbersAreNull) {
  uvdar::protocol::FrameReport r;
  r.header.camera_id = 1;
  r.header.trigger_seq = 42;
  r.header.t_trigger_real_ns = -5;
  r.header.t_trigger_mono_ns = 9;
  r.header.flags = uvdar::protocol::kFrameGapBefore;
  r.targets.push_back(non_finite_target());
  EXPECT_EQ(uvdar::tools::frame_report_json(r),
            "{\"camera\":1,\"seq\":42,\"t_trigger_ns\":-5,\"t_trigger_mono_ns\":9,\"gap\":true,\"targets\":["
            "{\"track\":7,\"id\":2,\"target\":null,\"x\":null,\"y\":12.500,\"bearing\":[0.000000,0.000000,1.000000],"
            "\"bearing_body\":[null,null,0.250000],\"confidence\":null,\"peak\":200,\"age\":3,\"predicted\":false}],"
            "\"drones\":[],\"messages\":[]}");
  // And a drone (1.3) of non-finite numbers: null wherever one was, distance included.
  uvdar::protocol::DroneRecord d;
  d.target_id = 2;
  d.flags = uvdar::protocol::kDroneHeadingKnown;
  d.leds = 0b11;
  d.position_camera = {std::nanf(""), 1.f, INFINITY};
  d.position_body = {INFINITY, 0.f, 0.f};
  d.covariance_camera[0] = -INFINITY;
  d.heading_rad = std::nanf("");
  r.targets.clear();
  r.drones.push_back(d);
  EXPECT_EQ(uvdar::tools::frame_report_json(r),
            "{\"camera\":1,\"seq\":42,\"t_trigger_ns\":-5,\"t_trigger_mono_ns\":9,\"gap\":true,\"targets\":[],"
            "\"drones\":[{\"target\":2,\"position\":[null,1.000000,null],\"position_body\":[null,0.000000,0.000000],"
            "\"distance\":null,\"covariance\":[null,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000],"
            "\"covariance_body\":[0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000,0.000000],"
            "\"heading\":null,\"heading_sigma\":0.00,\"leds\":[0,1],\"measured\":false,\"single_led\":false}],"
            "\"messages\":[]}");
  // And messages (1.4), one per framing and UVDAR kind: a non-finite position is null.
  r.drones.clear();
  uvdar::protocol::MessageRecord ours;
  ours.framing = uvdar::protocol::MessageFraming::kOurs;
  ours.flags = uvdar::protocol::kMessageCrcChecked;
  ours.target_id = 3;
  ours.sender = 0xBEEF;
  ours.leds = 4;
  ours.track_id = 11;
  ours.x = std::nanf("");
  ours.y = 2.5f;
  ours.type = 5;
  ours.length = 2;
  ours.payload = {0xAB, 0x01, 0xFF};  // byte 2 lies past the length: not printed
  uvdar::protocol::MessageRecord status;
  status.flags = uvdar::protocol::kMessageParityChecked;
  status.sender = 1;
  status.leds = 1;
  status.x = INFINITY;
  status.uvdar_enable = 1;
  status.uvdar_angle_code = 8;
  uvdar::protocol::MessageRecord one = status, two = status;
  one.uvdar_kind = uvdar::protocol::UvdarFrameKind::kOnePayload;
  one.type = 2;
  one.uvdar_value = 9;
  two.uvdar_kind = uvdar::protocol::UvdarFrameKind::kTwoPayloads;
  two.uvdar_azimuth = 3;
  two.uvdar_velocity = 15;
  r.messages = {ours, status, one, two};
  EXPECT_EQ(uvdar::tools::frame_report_json(r),
            "{\"camera\":1,\"seq\":42,\"t_trigger_ns\":-5,\"t_trigger_mono_ns\":9,\"gap\":true,\"targets\":[],"
            "\"drones\":[],\"messages\":["
            "{\"framing\":\"ours\",\"target\":3,\"sender\":48879,\"track\":11,\"leds\":4,\"x\":null,\"y\":2.500,"
            "\"crc_checked\":true,\"type\":5,\"payload\":[171,1]},"
            "{\"framing\":\"uvdar\",\"target\":null,\"sender\":1,\"track\":0,\"leds\":1,\"x\":null,\"y\":0.000,"
            "\"crc_checked\":false,\"kind\":\"status\",\"enable\":true,\"angle_code\":8},"
            "{\"framing\":\"uvdar\",\"target\":null,\"sender\":1,\"track\":0,\"leds\":1,\"x\":null,\"y\":0.000,"
            "\"crc_checked\":false,\"kind\":\"one_payload\",\"msg_type\":2,\"value\":9},"
            "{\"framing\":\"uvdar\",\"target\":null,\"sender\":1,\"track\":0,\"leds\":1,\"x\":null,\"y\":0.000,"
            "\"crc_checked\":false,\"kind\":\"two_payloads\",\"azimuth\":3,\"velocity\":15}]}");
  std::string out;
  uvdar::tools::append_json_number(out, 3.4e38, 3);  // the largest float magnitude fits the buffer
  EXPECT_EQ(out.substr(0, 4), "3399");
  EXPECT_EQ(out.substr(out.size() - 4), ".000");
}

// The real uvdar-listen, fed a frame report with NaN and infinities from a forged sender:
// its JSON line has null where they were (it printed bare nan/inf before).
TEST(ListenJson, ListenBinaryNeverPrintsNonFiniteNumbers) {
  const std::uint16_t port = uvdar::test::free_udp_port();
  const std::string cmd = std::string(UVDAR_LISTEN_BIN) + " --listen-only --listen-port " + std::to_string(port) +
                          " --json --count 1 --duration 30 2>/dev/null";
  std::FILE* out = ::popen(cmd.c_str(), "r");
  ASSERT_NE(out, nullptr);

  uvdar::protocol::FrameReportHeader h;
  h.camera_id = 3;
  h.trigger_seq = 99;
  const std::vector<uvdar::protocol::TargetRecord> targets{non_finite_target()};
  h.total_targets = 1;
  uvdar::protocol::Datagram d;
  const std::size_t n = uvdar::protocol::encode_frame_report_part(d, 1, h, targets, 0);
  ASSERT_GT(n, 0u);
  // Sent until the listener has printed its line (it may not have bound its port yet).
  std::atomic<bool> done{false};
  std::thread sender([&] {
    const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(port);
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const auto deadline = std::chrono::steady_clock::now() + 30s;
    while (!done && std::chrono::steady_clock::now() < deadline) {
      (void)::sendto(fd, d.data(), n, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
      std::this_thread::sleep_for(50ms);  // a resend period, not a wait for a result
    }
    ::close(fd);
  });
  char buf[4096] = {};
  const bool got = std::fgets(buf, sizeof buf, out) != nullptr;
  done = true;
  sender.join();
  const int status = ::pclose(out);
  ASSERT_TRUE(got) << "uvdar-listen printed nothing";
  const std::string line(buf);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_NE(line.find("\"camera\":3,\"seq\":99"), std::string::npos) << line;
  EXPECT_NE(line.find("\"x\":null"), std::string::npos) << line;
  EXPECT_NE(line.find("\"bearing_body\":[null,null,0.250000]"), std::string::npos) << line;
  EXPECT_EQ(line.find("nan"), std::string::npos) << line;
  EXPECT_EQ(line.find("inf"), std::string::npos) << line;
}
