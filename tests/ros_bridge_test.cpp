// The ROS bridge end to end: a real roscore on a free port, the real daemon on the fake
// camera, uvdar_ros_bridge, and a rospy probe (tests/ros_topic_probe.py) that decodes the
// published bytes itself. What reaches ROS must be what the daemon reported, frame by frame:
// the test is a subscriber of the daemon too and matches frames by their trigger stamp.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "protocol/client.hpp"
#include "child_process.hpp"
#include "daemon_process.hpp"

using namespace uvdar;
using namespace std::chrono_literals;

namespace {

// UVDAR's message (uvdar_core and mrs_msgs generate the same md5sum) and std_msgs/Float32.
constexpr const char* kUvdarPointsMd5 = "2f80394ba17236fe2f5a874f644ea3a5";
constexpr const char* kFloat32Md5 = "73fcbf46b49191e672908e50842a83d4";


bool tcp_accepts(std::uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

// One line of the probe, split into words.
struct ProbeMessage {
  std::string kind, topic, type, md5;
  std::vector<std::string> words;  // the rest
  std::int64_t stamp_ns() const { return std::stoll(words.at(0)) * 1'000'000'000LL + std::stoll(words.at(1)); }
};

// Only complete lines: the test reads the probe's output file while the probe writes it,
// and Python writes a line longer than its 8 KiB buffer in more than one write(2). Beside
// stress-ng a read once ended inside a line, after its four header words (words.at(0)
// threw); a cut inside a number would have given a wrong one.
std::vector<ProbeMessage> parse_probe(const std::string& text) {
  std::vector<ProbeMessage> out;
  const std::size_t end = text.rfind('\n');
  std::istringstream lines(end == std::string::npos ? std::string() : text.substr(0, end + 1));
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream w(line);
    ProbeMessage m;
    if (!(w >> m.kind >> m.topic >> m.type >> m.md5)) continue;  // "subscribed", a warning
    if (m.kind != "blinkers" && m.kind != "framerate" && m.kind != "bearings") continue;
    for (std::string word; w >> word;) m.words.push_back(word);
    out.push_back(std::move(m));
  }
  return out;
}

// The numbers among the probe's words, from index `from` on.
std::vector<double> numbers(const std::vector<std::string>& words, std::size_t from) {
  std::vector<double> out;
  for (std::size_t i = from; i < words.size(); ++i) out.push_back(std::stod(words[i]));
  return out;
}

}  // namespace

TEST(RosBridge, PublishesTheDaemonsIds) {
  const std::filesystem::path tmp = test::temp_path("ros");
  std::filesystem::remove_all(tmp);
  std::filesystem::create_directories(tmp / "log");
  struct RemoveDir {
    std::filesystem::path p;
    ~RemoveDir() { std::filesystem::remove_all(p); }
  } remove_tmp{tmp};

  // The ROS environment of every ROS process here: our master, logs under tmp, loopback.
  const std::uint16_t master_port = test::free_port(SOCK_STREAM);  // for the ROS master
  const std::vector<std::pair<std::string, std::string>> ros_env = {
      {"ROS_MASTER_URI", "http://127.0.0.1:" + std::to_string(master_port)},
      {"ROS_IP", "127.0.0.1"},
      {"ROS_HOSTNAME", "127.0.0.1"},
      {"ROS_HOME", (tmp / "home").string()},
      {"ROS_LOG_DIR", (tmp / "log").string()},
      {"PYTHONUNBUFFERED", "1"}};

  test::ChildProcess roscore({UVDAR_ROSCORE_BIN, "-p", std::to_string(master_port)}, ros_env,
                             (tmp / "roscore.out").string());
  // roslaunch takes seconds to bring the master up (more on a loaded machine).
  const auto master_deadline = std::chrono::steady_clock::now() + 60s;
  while (!tcp_accepts(master_port) && roscore.running() && std::chrono::steady_clock::now() < master_deadline)
    std::this_thread::sleep_for(50ms);
  ASSERT_TRUE(tcp_accepts(master_port)) << "the ROS master did not come up on port " << master_port << ":\n"
                                        << roscore.output();

  const auto config_for = [](std::uint16_t port) {
    return "[daemon]\nwait_for_subscriber = true\n[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) +
           "\nstatus_interval_ms = 250\n[[camera]]\nbackend = \"fake\"\n[camera.clock]\nrate_hz = 60\n";
  };
  test::ServingDaemon s = test::start_serving(config_for);
  ASSERT_TRUE(s) << s.why;

  // The truth: this test subscribes before the bridge, so it sees every frame the bridge sees.
  protocol::Client client(test::client_options(s.port));
  ASSERT_EQ(client.open(), "");

  // UVDAR's default names for camera 0 (left) with a uav name; one topic and the frame ids
  // set, as a launch file would.
  const std::string blinkers_topic = "/uavtest/uvdar/blinkers_seen_left";
  const std::string framerate_topic = "/uavtest/uvdar/estimated_framerate_left";
  const std::string bearings_topic = "/test/bearings_front";
  const std::string params_path = (tmp / "bridge.yaml").string();
  std::ofstream(params_path) << "daemon_port: " << s.port
                             << "\nuav_name: uavtest\ncamera_ids: [0]\nneighbour_bearings_topics: [" << bearings_topic
                             << "]\ncamera_frame_ids: [uavtest/uvcam_front]\nimage_width: 752\nimage_height: 480\n";
  test::ChildProcess rosparam({UVDAR_ROSPARAM_BIN, "load", params_path, "/uvdar_ros_bridge"}, ros_env,
                              (tmp / "rosparam.out").string());
  ASSERT_EQ(rosparam.wait_exit(60s), 0) << rosparam.output();

  // A bad parameter stops a bridge (here one named bad_bridge) with its name and exit code 2.
  test::ChildProcess set_bad({UVDAR_ROSPARAM_BIN, "set", "/bad_bridge/camera_ids", "[0, 0]"}, ros_env,
                             (tmp / "rosparam-bad.out").string());
  ASSERT_EQ(set_bad.wait_exit(60s), 0) << set_bad.output();
  test::ChildProcess bad_bridge({UVDAR_ROS_BRIDGE_BIN, "__name:=bad_bridge"}, ros_env, (tmp / "bad-bridge.out").string());
  EXPECT_EQ(bad_bridge.wait_exit(60s), 2) << bad_bridge.output();
  EXPECT_NE(bad_bridge.output().find("parameter /bad_bridge/camera_ids lists camera 0 twice"), std::string::npos)
      << bad_bridge.output();

  test::ChildProcess probe({UVDAR_ROS_PYTHON, UVDAR_ROS_PROBE, "--blinkers", blinkers_topic, "--framerate",
                            framerate_topic, "--bearings", bearings_topic},
                           ros_env, (tmp / "probe.out").string());
  test::ChildProcess bridge({UVDAR_ROS_BRIDGE_BIN}, ros_env, (tmp / "bridge.out").string());

  std::map<std::int64_t, protocol::FrameReport> reports;  // by trigger stamp, camera 0
  std::set<float> status_rates;
  std::vector<ProbeMessage> seen;
  std::size_t blinkers = 0, matched_blinkers = 0, matched_bearings = 0, framerates = 0;
  std::set<int> ids;
  const auto tally = [&] {
    seen = parse_probe(probe.output());
    blinkers = matched_blinkers = matched_bearings = framerates = 0;
    ids.clear();
    for (const auto& m : seen) {
      blinkers += m.kind == "blinkers";
      if (m.kind == "framerate") ++framerates;
      if (m.kind == "framerate" || !reports.count(m.stamp_ns())) continue;
      (m.kind == "blinkers" ? matched_blinkers : matched_bearings)++;
      if (m.kind == "blinkers")
        for (std::size_t i = 5 + 2; i < m.words.size(); i += 3) ids.insert(static_cast<int>(std::stod(m.words[i])));
    }
  };
  const std::set<int> truth_ids = {-2, 0, 2, 4, 6};  // the fake camera's default scene, and undecoded tracks
  const auto enough = [&] {
    std::set<int> decoded(ids.begin(), ids.end());
    decoded.erase(-2);
    return matched_blinkers >= 60 && matched_bearings >= 60 && framerates >= 1 &&
           decoded == std::set<int>{0, 2, 4, 6};
  };
  const auto deadline = std::chrono::steady_clock::now() + 90s;
  auto next_tally = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() < deadline && bridge.running() && probe.running()) {
    if (auto ev = client.poll(50ms)) {
      if (auto* r = std::get_if<protocol::FrameReport>(&*ev); r && r->header.camera_id == 0)
        reports[r->header.t_trigger_real_ns] = *r;
      if (auto* st = std::get_if<protocol::StatusReport>(&*ev))
        for (const auto& c : st->cameras)
          if (c.camera_id == 0) status_rates.insert(c.frame_rate_hz);
    }
    if (std::chrono::steady_clock::now() >= next_tally) {
      tally();
      const bool unexpected_id = std::any_of(ids.begin(), ids.end(), [&](int id) { return !truth_ids.count(id); });
      // Hundreds of frames on ROS and none with a daemon frame's stamp: the stamps are wrong.
      const bool stamps_wrong = blinkers > 300 && matched_blinkers == 0;
      if (enough() || unexpected_id || stamps_wrong) break;
      next_tally = std::chrono::steady_clock::now() + 250ms;
    }
  }
  tally();
  const std::string logs = "\n--- bridge:\n" + bridge.output() + "\n--- probe (first 2000 chars):\n" +
                           probe.output().substr(0, 2000) + "\n--- daemon:\n" + s.daemon->log();
  ASSERT_TRUE(enough()) << matched_blinkers << " of " << blinkers << " blinkers and " << matched_bearings
                        << " bearings messages matched a daemon frame, " << framerates
                        << " framerates; ids seen " << ids.size() << logs;

  std::size_t rates_from_status = 0;
  for (const auto& m : seen) {
    if (::testing::Test::HasFailure()) break;  // the first wrong message says it; no flood
    SCOPED_TRACE(m.kind + " " + m.topic);
    if (m.kind == "framerate") {
      EXPECT_EQ(m.type, "std_msgs/Float32");
      EXPECT_EQ(m.md5, kFloat32Md5);
      const float rate = std::stof(m.words.at(0));
      EXPECT_GT(rate, 1.0f);
      EXPECT_LT(rate, 200.0f);
      rates_from_status += status_rates.count(rate);
      continue;
    }
    auto it = reports.find(m.stamp_ns());
    if (it == reports.end()) continue;  // a frame this test's own socket missed
    const protocol::FrameReport& r = it->second;
    if (m.kind == "blinkers") {
      EXPECT_EQ(m.topic, blinkers_topic);
      EXPECT_EQ(m.type, "uvdar_core/ImagePointsWithFloatStamped");
      EXPECT_EQ(m.md5, kUvdarPointsMd5) << "UVDAR's nodes would refuse the connection";
      std::vector<double> want = {480, 752, static_cast<double>(r.targets.size())};
      for (const auto& t : r.targets) want.insert(want.end(), {t.x, t.y, t.signal_id >= 0 ? t.signal_id * 1.0 : -2.0});
      EXPECT_EQ(numbers(m.words, 2), want) << "trigger seq " << r.header.trigger_seq;
    } else {
      EXPECT_EQ(m.topic, bearings_topic);
      EXPECT_EQ(m.type, "uvdar_rx/NeighbourBearings");
      ASSERT_GE(m.words.size(), 8u);
      EXPECT_EQ(m.words[2], "uavtest/uvcam_front");
      EXPECT_EQ(m.words[3], "uavtest/fcu");
      EXPECT_EQ(m.words[4], "0");
      EXPECT_EQ(m.words[5], std::to_string(r.header.trigger_seq));
      EXPECT_EQ(m.words[6], (r.header.flags & protocol::kFrameGapBefore) ? "1" : "0");
      std::vector<double> want = {static_cast<double>(r.targets.size())};
      for (const auto& t : r.targets)
        want.insert(want.end(), {double(t.track_id), double(t.signal_id), double(t.target_id), t.confidence, t.x, t.y,
                                 t.bearing_camera[0], t.bearing_camera[1], t.bearing_camera[2], t.bearing_body[0],
                                 t.bearing_body[1], t.bearing_body[2], double(t.peak),
                                 (t.flags & protocol::kTargetPredicted) ? 1.0 : 0.0, double(t.age_frames)});
      EXPECT_EQ(numbers(m.words, 7), want) << "trigger seq " << r.header.trigger_seq;
    }
  }
  EXPECT_GT(rates_from_status, 0u) << "the framerate is the daemon's measured frame rate";
  for (int id : ids) EXPECT_TRUE(truth_ids.count(id)) << "the bridge published value " << id << logs;

  // The documented way to look at the topics: rostopic echo with the generated Python
  // messages on PYTHONPATH decodes both message types.
  auto echo_env = ros_env;
  echo_env.emplace_back("PYTHONPATH", UVDAR_ROS_PYTHONPATH);
  for (const auto& [topic, wanted] : {std::pair<std::string, std::string>{blinkers_topic, "image_width: 752"},
                                      {bearings_topic, "frame_id: \"uavtest/uvcam_front\""}}) {
    test::ChildProcess echo({UVDAR_ROSTOPIC_BIN, "echo", "-n", "1", topic}, echo_env, (tmp / "echo.out").string());
    EXPECT_EQ(echo.wait_exit(60s), 0) << echo.output();
    EXPECT_NE(echo.output().find(wanted), std::string::npos) << "rostopic echo " << topic << ":\n" << echo.output();
  }

  // A clean stop: SIGINT makes the bridge unsubscribe and exit 0.
  EXPECT_EQ(bridge.stop(SIGINT, 15s), 0) << logs;
  probe.stop(SIGINT, 15s);
  roscore.stop(SIGINT, 20s);
}
