// Messages end to end (docs/com.md): the real uvdar-rx with the fake camera watching two
// transmitters, one talking UVDAR's framing and one ours, received over loopback with the
// protocol client library. Every message received must be one the scene sent, from its
// sender and (ours) its target; every message sent must arrive.
#include <gtest/gtest.h>

#include <any>
#include <chrono>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "daemon/config.hpp"
#include "daemon_process.hpp"
#include "fakes/fake_camera.hpp"
#include "fakes/scene.hpp"
#include "protocol/client.hpp"
#include "talking_transmitters.hpp"

using namespace uvdar;
using namespace std::chrono_literals;

namespace {

// The wire form of what a transmitter sends (what MessageRecord should say on receipt).
protocol::MessageRecord expected(const pipeline::com::UvdarMessage& u) {
  protocol::MessageRecord m;
  m.framing = protocol::MessageFraming::kUvdar;
  m.sender = u.uav_id & 3;
  switch (u.kind) {
    case pipeline::com::UvdarKind::kStatus:
      m.uvdar_kind = protocol::UvdarFrameKind::kStatus;
      m.uvdar_enable = u.enable ? 1 : 0;
      m.uvdar_angle_code = u.angle_code & 15;
      break;
    case pipeline::com::UvdarKind::kOnePayload:
      m.uvdar_kind = protocol::UvdarFrameKind::kOnePayload;
      m.type = u.msg_type & 3;
      m.uvdar_value = u.value & 15;
      break;
    case pipeline::com::UvdarKind::kTwoPayloads:
      m.uvdar_kind = protocol::UvdarFrameKind::kTwoPayloads;
      m.uvdar_azimuth = u.azimuth & 15;
      m.uvdar_velocity = u.velocity & 15;
      break;
  }
  return m;
}
protocol::MessageRecord expected(const pipeline::com::OursMessage& o) {
  protocol::MessageRecord m;
  m.framing = protocol::MessageFraming::kOurs;
  m.sender = o.sender;
  m.type = o.type;
  m.length = o.length;
  for (int i = 0; i < o.length; ++i) m.payload[std::size_t(i)] = o.payload[std::size_t(i)];
  return m;
}

// The fields the sender chose (not where or by how many LEDs the receiver saw it).
std::string content(const protocol::MessageRecord& m) {
  std::string s = std::to_string(int(m.framing)) + "/" + std::to_string(m.sender) + "/" + std::to_string(m.type);
  if (m.framing == protocol::MessageFraming::kOurs) {
    s += "/payload";
    for (int i = 0; i < m.length; ++i) s += " " + std::to_string(m.payload[std::size_t(i)]);
  } else {
    s += "/kind " + std::to_string(int(m.uvdar_kind)) + " " + std::to_string(m.uvdar_enable) + " " +
         std::to_string(m.uvdar_angle_code) + " " + std::to_string(m.uvdar_value) + " " +
         std::to_string(m.uvdar_azimuth) + " " + std::to_string(m.uvdar_velocity);
  }
  return s;
}

}  // namespace

TEST(DaemonMessages, WhatTheFakeTransmittersSendIsWhatTheClientReceives) {
  // What the scene sends: the daemon's own config loader builds the same scene.
  const daemon::ConfigResult cfg = daemon::parse_config(test::talking_transmitters_config(1), "messages.toml");
  ASSERT_TRUE(cfg.ok());
  const auto& opt = std::any_cast<const fakes::FakeCameraOptions&>(cfg.config.cameras.at(0).spec.options);
  const auto& txs = opt.scene->scene().transmitters;
  ASSERT_EQ(txs.size(), 2u);
  std::set<std::string> sent_uvdar, sent_ours;
  for (const auto& u : txs[0].messages.uvdar) sent_uvdar.insert(content(expected(u)));
  for (const auto& o : txs[1].messages.ours) sent_ours.insert(content(expected(o)));
  ASSERT_EQ(sent_uvdar.size(), 3u) << "three distinct UVDAR messages";
  ASSERT_EQ(sent_ours.size(), 3u);

  test::ServingDaemon s = test::start_serving(test::talking_transmitters_config);
  ASSERT_TRUE(s) << s.why;
  protocol::ClientOptions o;
  o.daemon_host = "127.0.0.1";
  o.daemon_port = s.port;
  protocol::Client client(o);
  ASSERT_EQ(client.open(), "");
  std::set<std::string> got_uvdar, got_ours;
  std::map<std::string, int> wrong;
  int reports = 0, messages = 0, ours_without_target = 0;
  // Each message is sent in turn, looped: UVDAR's 3 take about 3 s, ours' 3 about 8.4 s. A
  // loaded machine or a sanitizer build renders more slowly: a generous deadline (ctest
  // gives daemon_integration_test 300 s a test).
#if defined(__SANITIZE_THREAD__)
  const auto deadline = std::chrono::steady_clock::now() + 45s;  // threads, not figures: below
#else
  const auto deadline = std::chrono::steady_clock::now() + 200s;
#endif
  while (std::chrono::steady_clock::now() < deadline &&
         (got_uvdar.size() < sent_uvdar.size() || got_ours.size() < sent_ours.size())) {
    const auto ev = client.poll(200ms);
    if (!ev) continue;
    const auto* r = std::get_if<protocol::FrameReport>(&*ev);
    if (!r) continue;
    ++reports;
    EXPECT_EQ(r->messages.size(), r->header.total_messages);
    for (const protocol::MessageRecord& m : r->messages) {
      ++messages;
      const std::string c = content(m);
      if (m.framing == protocol::MessageFraming::kUvdar) {
        EXPECT_EQ(m.flags, protocol::kMessageParityChecked);
        if (sent_uvdar.count(c)) got_uvdar.insert(c);
        else ++wrong[c];
      } else if (m.framing == protocol::MessageFraming::kOurs) {
        EXPECT_EQ(m.flags, protocol::kMessageCrcChecked);
        // Ours keeps the IDs: signals 4-7 are target 1 (codes.ids_per_target = 4).
        if (m.target_id != 1) ++ours_without_target;
        if (sent_ours.count(c)) got_ours.insert(c);
        else ++wrong[c];
      } else {
        ADD_FAILURE() << "framing " << int(m.framing);
      }
      EXPECT_GE(m.leds, 1);
    }
  }
#if defined(__SANITIZE_THREAD__)
  // Under TSan the fake camera renders too slowly for the codes to decode (half the frames
  // broken, about 30 fps; UVDAR's parity lets a corrupted frame through): the run checks the
  // threads and the wire, not the messages.
  EXPECT_GT(reports, 0);
  EXPECT_EQ(client.stats().malformed, 0u);
  return;
#endif
  std::string wrong_list;
  for (const auto& [c, n] : wrong) wrong_list += "  " + c + " x" + std::to_string(n) + "\n";
  EXPECT_TRUE(wrong.empty()) << "messages no transmitter sent:\n" << wrong_list;
  EXPECT_EQ(got_uvdar, sent_uvdar) << reports << " reports, " << messages << " messages";
  EXPECT_EQ(got_ours, sent_ours) << reports << " reports, " << messages << " messages";
  EXPECT_EQ(ours_without_target, 0);
  EXPECT_EQ(client.stats().malformed, 0u);
}
