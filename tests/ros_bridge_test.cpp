// The ROS bridge end to end: a real roscore on a free port, the real daemon on the fake
// camera, uvdar_ros_bridge, and a rospy probe (tests/ros_topic_probe.py) that decodes the
// published bytes itself. What reaches ROS must be what the daemon reported, frame by frame:
// the test is a subscriber of the daemon too and matches frames by their trigger stamp.
// A second pass, with talking fake transmitters, checks the received messages (RecMsg) the
// same way against the daemon's messages blocks. Also the bridge's measuredPoses building on
// its own (no roscore), for the cases the fake scene rarely shows.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "clients/ros/frame_messages.hpp"
#include "protocol/client.hpp"
#include "child_process.hpp"
#include "daemon_process.hpp"
#include "talking_transmitters.hpp"

using namespace uvdar;
using namespace std::chrono_literals;

namespace {

// UVDAR's message (uvdar_core and mrs_msgs generate the same md5sum) and std_msgs/Float32.
constexpr const char* kUvdarPointsMd5 = "2f80394ba17236fe2f5a874f644ea3a5";
constexpr const char* kFloat32Md5 = "73fcbf46b49191e672908e50842a83d4";
// mrs_msgs/PoseWithCovarianceArrayStamped, generated from the vendored verbatim definitions
// (uint64 id); the same as the one in mrs_msgs' own generated roseus and roslisp code.
constexpr const char* kMeasuredPosesMd5 = "3dc32bc5b82667712bb3f8fdf00477a4";
// uvdar_core/RecMsg: the same fields as UVDAR's own msg/RecMsg.msg, so UVDAR's md5sum.
constexpr const char* kRecMsgMd5 = "258207300cdd4b25d2db94483c10271b";
constexpr double kPi = 3.14159265358979323846;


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
    if (m.kind != "blinkers" && m.kind != "framerate" && m.kind != "bearings" && m.kind != "poses" &&
        m.kind != "messages")
      continue;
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

// What the bridge must publish for one drone record: id, position (body frame), yaw
// quaternion (x y z w), 6x6 covariance (the daemon's body-frame block, then roll, pitch and
// yaw variances), as the probe prints them.
std::vector<double> expected_pose(const protocol::DroneRecord& d) {
  const bool heading_known = (d.flags & protocol::kDroneHeadingKnown) != 0;
  const double yaw = heading_known ? double(d.heading_rad) : 0.0;
  std::vector<double> want = {double(d.target_id), d.position_body[0], d.position_body[1], d.position_body[2],
                              0.0, 0.0, std::sin(yaw / 2), std::cos(yaw / 2)};
  std::vector<double> cov(36, 0.0);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) cov[6 * r + c] = d.covariance_body[3 * r + c];
  cov[6 * 3 + 3] = cov[6 * 4 + 4] = 4 * kPi * kPi;  // roll, pitch: not estimated
  cov[6 * 5 + 5] = heading_known ? double(d.heading_sigma_rad) * d.heading_sigma_rad : 4 * kPi * kPi;
  want.insert(want.end(), cov.begin(), cov.end());
  return want;
}

// Equal within float rounding (the daemon sends float32, ROS carries float64): the first
// difference, or "" when there is none.
std::string first_difference(const std::vector<double>& got, const std::vector<double>& want) {
  if (got.size() != want.size())
    return std::to_string(got.size()) + " numbers, want " + std::to_string(want.size());
  for (std::size_t i = 0; i < got.size(); ++i)
    if (std::abs(got[i] - want[i]) > 1e-6 * std::max(1.0, std::abs(want[i])))
      return "number " + std::to_string(i) + " is " + std::to_string(got[i]) + ", want " + std::to_string(want[i]);
  return "";
}

// What the bridge must publish for one message record (uvdar_core/RecMsg in the layout
// UVDAR's legacy receiver fills, docs/com.md "On the wire"), as the probe prints it:
// pl_carrying, uav_id, heading, msg_type, payload size, payload. Written from the docs, not
// with the bridge's fill_received_message, so that a fault there shows.
std::vector<double> expected_received(const protocol::MessageRecord& m) {
  bool pl_carrying = false;
  float heading = 0;
  int msg_type = 0;
  std::vector<float> payload;
  if (m.framing == protocol::MessageFraming::kOurs) {
    msg_type = m.type;
    for (int i = 0; i < m.length; ++i) payload.push_back(float(m.payload[std::size_t(i)]));
    pl_carrying = !payload.empty();
  } else if (m.uvdar_kind == protocol::UvdarFrameKind::kStatus) {
    heading = 22.5f * float(m.uvdar_angle_code);  // degrees, UVDAR's 16 sectors
    msg_type = m.uvdar_enable;
  } else if (m.uvdar_kind == protocol::UvdarFrameKind::kOnePayload) {
    pl_carrying = true;
    msg_type = m.type;
    payload = {float(m.uvdar_value)};
  } else {
    pl_carrying = true;
    payload = {22.5f * float(m.uvdar_azimuth), 0.1f * float(m.uvdar_velocity)};
  }
  std::vector<double> want = {pl_carrying ? 1.0 : 0.0, double(m.sender), double(heading), double(msg_type),
                              double(payload.size())};
  want.insert(want.end(), payload.begin(), payload.end());
  return want;
}

// A readable form of a message record, for failure messages.
std::string describe(const protocol::MessageRecord& m) {
  std::ostringstream o;
  o << (m.framing == protocol::MessageFraming::kOurs ? "ours" : "uvdar") << " sender " << m.sender << " kind "
    << int(m.uvdar_kind) << " type " << int(m.type) << " length " << int(m.length) << " enable "
    << int(m.uvdar_enable) << " angle " << int(m.uvdar_angle_code) << " value " << int(m.uvdar_value) << " az "
    << int(m.uvdar_azimuth) << " vel " << int(m.uvdar_velocity);
  return o.str();
}

// A roscore on a free port, its environment for every ROS process (logs under `tmp`,
// loopback only), and its temporary directory, removed at the end.
struct RosMaster {
  std::filesystem::path tmp;
  std::vector<std::pair<std::string, std::string>> env;
  std::unique_ptr<test::ChildProcess> roscore;
  std::uint16_t port = 0;

  explicit RosMaster(const std::string& name) : tmp(test::temp_path(name)) {
    std::filesystem::remove_all(tmp);
    std::filesystem::create_directories(tmp / "log");
    port = test::free_port(SOCK_STREAM);
    env = {{"ROS_MASTER_URI", "http://127.0.0.1:" + std::to_string(port)},
           {"ROS_IP", "127.0.0.1"},
           {"ROS_HOSTNAME", "127.0.0.1"},
           {"ROS_HOME", (tmp / "home").string()},
           {"ROS_LOG_DIR", (tmp / "log").string()},
           {"PYTHONUNBUFFERED", "1"}};
    roscore = std::make_unique<test::ChildProcess>(
        std::vector<std::string>{UVDAR_ROSCORE_BIN, "-p", std::to_string(port)}, env, (tmp / "roscore.out").string());
  }
  ~RosMaster() {
    roscore->stop(SIGINT, 20s);
    std::filesystem::remove_all(tmp);
  }
  // roslaunch takes seconds to bring the master up (more on a loaded machine).
  bool up() {
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (!tcp_accepts(port) && roscore->running() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(50ms);
    return tcp_accepts(port);
  }
};

}  // namespace

TEST(RosBridge, PublishesTheDaemonsIds) {
  RosMaster ros("ros");
  ASSERT_TRUE(ros.up()) << "the ROS master did not come up on port " << ros.port << ":\n" << ros.roscore->output();
  const std::filesystem::path& tmp = ros.tmp;
  const std::vector<std::pair<std::string, std::string>>& ros_env = ros.env;

  const auto config_for = [](std::uint16_t port) {
    return "[daemon]\nwait_for_subscriber = true\n[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) +
           "\nstatus_interval_ms = 250\n[[camera]]\nbackend = \"fake\"\n[camera.clock]\nrate_hz = 60\n"
           // Positions (docs/pose.md): the fake camera's photometry, so that one LED gives one
           // too; and a camera off the body's centre (UVDAR's left camera), so that the body
           // frame is not only the optical frame's axes.
           "[camera.pose]\nintensity_at_1m = 24000\ndark_level = 6\n"
           "[camera.extrinsics]\nposition_m = [0.03, 0.10, 0.06]\n";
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
  const std::string poses_topic = "/uavtest/uvdar/measuredPoses";  // the default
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
                            framerate_topic, "--bearings", bearings_topic, "--poses", poses_topic},
                           ros_env, (tmp / "probe.out").string());
  test::ChildProcess bridge({UVDAR_ROS_BRIDGE_BIN}, ros_env, (tmp / "bridge.out").string());

  std::map<std::int64_t, protocol::FrameReport> reports;  // by trigger stamp, camera 0
  std::set<float> status_rates;
  std::vector<ProbeMessage> seen;
  std::size_t blinkers = 0, matched_blinkers = 0, matched_bearings = 0, matched_poses = 0, framerates = 0;
  std::set<int> ids;
  const auto tally = [&] {
    seen = parse_probe(probe.output());
    blinkers = matched_blinkers = matched_bearings = matched_poses = framerates = 0;
    ids.clear();
    for (const auto& m : seen) {
      blinkers += m.kind == "blinkers";
      if (m.kind == "framerate") ++framerates;
      if (m.kind == "framerate" || !reports.count(m.stamp_ns())) continue;
      (m.kind == "blinkers" ? matched_blinkers : m.kind == "bearings" ? matched_bearings : matched_poses)++;
      if (m.kind == "blinkers")
        for (std::size_t i = 5 + 2; i < m.words.size(); i += 3) ids.insert(static_cast<int>(std::stod(m.words[i])));
    }
  };
  const std::set<int> truth_ids = {-2, 0, 2, 4, 6};  // the fake camera's default scene, and undecoded tracks
  const auto enough = [&] {
    std::set<int> decoded(ids.begin(), ids.end());
    decoded.erase(-2);
    return matched_blinkers >= 60 && matched_bearings >= 60 && matched_poses >= 30 && framerates >= 1 &&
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
                        << " bearings and " << matched_poses << " poses messages matched a daemon frame, " << framerates
                        << " framerates; ids seen " << ids.size() << logs;

  std::size_t rates_from_status = 0;
  std::set<int> pose_ids;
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
    } else if (m.kind == "poses") {
      EXPECT_EQ(m.topic, poses_topic);
      EXPECT_EQ(m.type, "mrs_msgs/PoseWithCovarianceArrayStamped");
      EXPECT_EQ(m.md5, kMeasuredPosesMd5) << "UVDAR's filter would refuse the connection";
      ASSERT_GE(m.words.size(), 4u);
      EXPECT_EQ(m.words[2], "uavtest/fcu") << "the body frame";
      // Published only for a frame with a target, one pose per drone record.
      EXPECT_FALSE(r.drones.empty()) << "trigger seq " << r.header.trigger_seq;
      EXPECT_EQ(m.words[3], std::to_string(r.drones.size())) << "trigger seq " << r.header.trigger_seq;
      std::vector<double> want;
      for (const auto& d : r.drones) {
        const std::vector<double> one = expected_pose(d);
        want.insert(want.end(), one.begin(), one.end());
        pose_ids.insert(d.target_id);
      }
      EXPECT_EQ(first_difference(numbers(m.words, 4), want), "") << "trigger seq " << r.header.trigger_seq;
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
  if (!::testing::Test::HasFailure()) {  // (the loop above stops at the first wrong message)
    EXPECT_EQ(pose_ids, (std::set<int>{0, 1})) << "the fake scene's two drones";
  }
  for (int id : ids) EXPECT_TRUE(truth_ids.count(id)) << "the bridge published value " << id << logs;

  // The documented way to look at the topics: rostopic echo with the generated Python
  // messages on PYTHONPATH decodes every message type.
  auto echo_env = ros_env;
  echo_env.emplace_back("PYTHONPATH", UVDAR_ROS_PYTHONPATH);
  for (const auto& [topic, wanted] : {std::pair<std::string, std::string>{blinkers_topic, "image_width: 752"},
                                      {bearings_topic, "frame_id: \"uavtest/uvcam_front\""},
                                      {poses_topic, "frame_id: \"uavtest/fcu\""},
                                      {poses_topic, "orientation: "}}) {
    test::ChildProcess echo({UVDAR_ROSTOPIC_BIN, "echo", "-n", "1", topic}, echo_env, (tmp / "echo.out").string());
    EXPECT_EQ(echo.wait_exit(60s), 0) << echo.output();
    EXPECT_NE(echo.output().find(wanted), std::string::npos) << "rostopic echo " << topic << ":\n" << echo.output();
  }

  // A clean stop: SIGINT makes the bridge unsubscribe and exit 0.
  EXPECT_EQ(bridge.stop(SIGINT, 15s), 0) << logs;
  probe.stop(SIGINT, 15s);
}

// The received messages on ROS: the daemon on a fake camera watching two talking transmitters
// (as DaemonMessages: one UVDAR's framing, three messages of its three kinds in turn; one
// ours, three 2-byte messages), the bridge, and the probe on UVDAR-COM's topic. Every RecMsg
// must be what the bridge makes of a message record the daemon reported; with no datagram
// lost to this test's subscription, the RecMsgs are, in order, a run of the daemon's records
// without a gap (none dropped, none doubled).
TEST(RosBridge, PublishesTheDaemonsMessages) {
  RosMaster ros("ros-messages");
  ASSERT_TRUE(ros.up()) << "the ROS master did not come up on port " << ros.port << ":\n" << ros.roscore->output();

  test::ServingDaemon s = test::start_serving(test::talking_transmitters_config);
  ASSERT_TRUE(s) << s.why;
  protocol::Client client(test::client_options(s.port));  // before the bridge: every record it gets
  ASSERT_EQ(client.open(), "");

  const std::string messages_topic = "/uavtest/uvdar_communication/recieved_msgs";  // the default, UVDAR-COM's spelling
  const std::string params_path = (ros.tmp / "bridge.yaml").string();
  std::ofstream(params_path) << "daemon_port: " << s.port << "\nuav_name: uavtest\ncamera_ids: [0]\n";
  test::ChildProcess rosparam({UVDAR_ROSPARAM_BIN, "load", params_path, "/uvdar_ros_bridge"}, ros.env,
                              (ros.tmp / "rosparam.out").string());
  ASSERT_EQ(rosparam.wait_exit(60s), 0) << rosparam.output();
  test::ChildProcess probe({UVDAR_ROS_PYTHON, UVDAR_ROS_PROBE, "--messages", messages_topic}, ros.env,
                           (ros.tmp / "probe.out").string());
  test::ChildProcess bridge({UVDAR_ROS_BRIDGE_BIN}, ros.env, (ros.tmp / "bridge.out").string());

  std::vector<protocol::MessageRecord> records;  // the daemon's, in order
  const auto receive = [&](std::chrono::milliseconds timeout) {
    if (auto ev = client.poll(timeout))
      if (auto* r = std::get_if<protocol::FrameReport>(&*ev))
        records.insert(records.end(), r->messages.begin(), r->messages.end());
  };
  // The RecMsgs the probe printed, each matched to a record's expected numbers (or not).
  std::vector<ProbeMessage> seen;
  std::size_t matched = 0;
  std::set<std::string> kinds_seen;  // "uvdar <kind>" or "ours": every path through the layout
  const auto tally = [&](const std::string& text) {
    seen = parse_probe(text);
    matched = 0;
    kinds_seen.clear();
    for (const auto& m : seen) {
      const std::vector<double> got = numbers(m.words, 0);
      for (const auto& rec : records)
        if (first_difference(got, expected_received(rec)).empty()) {
          ++matched;
          kinds_seen.insert(rec.framing == protocol::MessageFraming::kOurs ? "ours"
                                                                            : "uvdar " + std::to_string(int(rec.uvdar_kind)));
          break;
        }
    }
  };
  // UVDAR's three messages take about 3 s, one of ours 2.8 s (docs/com.md): the three UVDAR
  // kinds and ours at least once each, and at least kMinMessages in all. DaemonMessages gets
  // every one of them within its run; a loaded machine renders more slowly.
  constexpr std::size_t kMinMessages = 6;
  const auto enough = [&] { return matched >= kMinMessages && kinds_seen.size() == 4; };
#if defined(__SANITIZE_THREAD__)
  // Under TSan the fake camera renders too slowly for the messages to decode (DaemonMessages):
  // what arrives is checked, not how many.
  const auto deadline = std::chrono::steady_clock::now() + 45s;
#else
  const auto deadline = std::chrono::steady_clock::now() + 90s;
#endif
  auto next_tally = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() < deadline && bridge.running() && probe.running()) {
    receive(50ms);
    if (std::chrono::steady_clock::now() >= next_tally) {
      tally(probe.output());
      if (enough() || matched < seen.size()) break;  // (a RecMsg that matches no record: below)
      next_tally = std::chrono::steady_clock::now() + 250ms;
    }
  }
  // The probe's output first, then the daemon's records a while longer: the record of every
  // RecMsg printed is then here (the test and the bridge get the same datagram).
  const std::string text = probe.output();
  for (const auto until = std::chrono::steady_clock::now() + 1s; std::chrono::steady_clock::now() < until;)
    receive(50ms);
  tally(text);
  std::string record_list;
  for (const auto& r : records) record_list += "  " + describe(r) + "\n";
  const std::string logs = "\n--- daemon's records:\n" + record_list + "--- bridge:\n" + bridge.output() +
                           "\n--- probe (first 4000 chars):\n" + text.substr(0, 4000) + "\n--- daemon:\n" + s.daemon->log();
  std::cout << seen.size() << " RecMsgs on ROS, " << matched << " matched; the daemon reported " << records.size()
            << " messages (datagrams lost here: " << client.stats().lost_datagrams << ")\n";
#if !defined(__SANITIZE_THREAD__)
  // (A RecMsg that matches no record is named by the loop below.)
  ASSERT_TRUE(enough() || matched < seen.size()) << matched << " of " << seen.size() << " RecMsgs matched one of the daemon's "
                        << records.size() << " records; kinds " << kinds_seen.size() << logs;
#endif

  for (const auto& m : seen) {
    if (::testing::Test::HasFailure()) break;  // the first wrong message says it; no flood
    EXPECT_EQ(m.topic, messages_topic);
    EXPECT_EQ(m.type, "uvdar_core/RecMsg");
    EXPECT_EQ(m.md5, kRecMsgMd5) << "UVDAR-COM's nodes would refuse the connection";
    const std::vector<double> got = numbers(m.words, 0);
    const bool known = std::any_of(records.begin(), records.end(),
                                   [&](const auto& r) { return first_difference(got, expected_received(r)).empty(); });
    std::string got_text;
    for (const auto& w : m.words) got_text += " " + w;
    EXPECT_TRUE(known) << "RecMsg" << got_text << " is no record the daemon reported" << logs;
  }
  // In order and without a gap: the RecMsgs are records[i, i + n) for some i. Only when this
  // test's subscription lost nothing (else a record may be missing here, not there).
  const protocol::ClientStats stats = client.stats();
  if (!::testing::Test::HasFailure() && stats.lost_datagrams == 0 && stats.incomplete_frames == 0) {
    bool run_found = false;
    for (std::size_t i = 0; !run_found && i + seen.size() <= records.size(); ++i) {
      run_found = true;
      for (std::size_t k = 0; run_found && k < seen.size(); ++k)
        run_found = first_difference(numbers(seen[k].words, 0), expected_received(records[i + k])).empty();
    }
    EXPECT_TRUE(run_found) << "the " << seen.size() << " RecMsgs are not, in order, a run of the daemon's "
                           << records.size() << " records" << logs;
  }

  // rostopic echo with the generated Python messages decodes it (once a message was sent).
  if (!seen.empty()) {
    auto echo_env = ros.env;
    echo_env.emplace_back("PYTHONPATH", UVDAR_ROS_PYTHONPATH);
    test::ChildProcess echo({UVDAR_ROSTOPIC_BIN, "echo", "-n", "1", messages_topic}, echo_env,
                            (ros.tmp / "echo.out").string());
    EXPECT_EQ(echo.wait_exit(60s), 0) << echo.output();
    for (const char* wanted : {"pl_carrying: ", "uav_id: ", "heading: ", "msg_type: ", "payload: "})
      EXPECT_NE(echo.output().find(wanted), std::string::npos) << "rostopic echo " << messages_topic << ":\n"
                                                                << echo.output();
  }

  EXPECT_EQ(bridge.stop(SIGINT, 15s), 0) << logs;
  probe.stop(SIGINT, 15s);
}

// fill_measured_poses on drone records the fake scene seldom or never gives: a heading not
// known, a negative target id, no drone at all.
TEST(RosBridge, MeasuredPosesFromADronesBlock) {
  protocol::FrameReport r;
  r.header.t_trigger_real_ns = 1'700'000'000'123'456'789;
  protocol::DroneRecord known;
  known.target_id = 3;
  known.flags = protocol::kDroneHeadingKnown | protocol::kDroneMeasured;
  known.position_camera = {9.f, 9.f, 9.f};
  known.position_body = {12.f, -0.5f, 0.25f};
  known.covariance_camera = {9.f, 0, 0, 0, 9.f, 0, 0, 0, 9.f};
  known.covariance_body = {0.4f, 0.01f, -0.02f, 0.01f, 0.03f, 0.005f, -0.02f, 0.005f, 0.02f};
  known.heading_rad = 2.5f;
  known.heading_sigma_rad = 0.1f;
  protocol::DroneRecord unknown = known;
  unknown.target_id = 0;
  unknown.flags = protocol::kDroneMeasured | protocol::kDroneSingleLed;
  unknown.heading_rad = 0;
  unknown.heading_sigma_rad = 0;
  protocol::DroneRecord no_id = known;
  no_id.target_id = -1;
  r.drones = {known, no_id, unknown};

  ros_bridge::MeasuredPosesMsg msg;
  ASSERT_TRUE(ros_bridge::fill_measured_poses(r, "uav7/fcu", msg));
  EXPECT_EQ(msg.header.frame_id, "uav7/fcu");
  EXPECT_EQ(msg.header.stamp.toNSec(), 1'700'000'000'123'456'789ULL);
  ASSERT_EQ(msg.poses.size(), 2u) << "the record without a target id is left out";
  for (std::size_t i = 0; i < 2; ++i) {
    const protocol::DroneRecord& d = i == 0 ? known : unknown;
    const auto& p = msg.poses[i];
    std::vector<double> got = {double(p.id), p.pose.position.x, p.pose.position.y, p.pose.position.z,
                               p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z, p.pose.orientation.w};
    got.insert(got.end(), p.covariance.begin(), p.covariance.end());
    EXPECT_EQ(first_difference(got, expected_pose(d)), "") << "pose " << i;
  }
  // A heading not known: the identity, and a yaw variance UVDAR's filter reads as none.
  EXPECT_EQ(msg.poses[1].pose.orientation.w, 1.0);
  EXPECT_GT(msg.poses[1].covariance[35], (kPi / 3) * (kPi / 3));
  EXPECT_NEAR(msg.poses[0].covariance[35], 0.01, 1e-7);

  // No drone (or none with an id): nothing to publish, and no stale pose left behind.
  r.drones = {no_id};
  EXPECT_FALSE(ros_bridge::fill_measured_poses(r, "uav7/fcu", msg));
  EXPECT_TRUE(msg.poses.empty());
  r.drones.clear();
  EXPECT_FALSE(ros_bridge::fill_measured_poses(r, "uav7/fcu", msg));
}
