// The Wireshark dissector (clients/wireshark/uvdar.lua) against the real daemon: dumpcap (or
// tcpdump) captures loopback while uvdar-listen is subscribed, tshark decodes the capture
// with the dissector, and every field must match what uvdar-listen printed for the same
// frame. Datagrams of a newer minor version (built here from the reference encoder) must be
// decoded field by field with their unknown parts and trailers shown, never a Lua error.
// Protocol 1.2: the same with an authenticating daemon, whose every datagram ends with the
// authentication trailer (shown as its own subtree, the body ending where it starts).
// Skipped only where tshark is not installed (apt-get install tshark).
#include <gtest/gtest.h>

// json_parser includes boost/bind.hpp, which otherwise warns about its global placeholders.
#define BOOST_BIND_GLOBAL_PLACEHOLDERS
#include <boost/property_tree/json_parser.hpp>
#include <boost/property_tree/ptree.hpp>
#include <cmath>
#include <cstring>
#include <map>
#include <random>
#include <set>

#include "daemon_process.hpp"
#include "loopback_capture.hpp"
#include "protocol/auth.hpp"
#include "protocol/wire.hpp"

using namespace uvdar;
using namespace uvdar::test;
using boost::property_tree::ptree;
using namespace std::chrono_literals;

namespace {

const std::string kDissector = std::string(UVDAR_SOURCE_DIR) + "/clients/wireshark/uvdar.lua";

// ---- tshark's JSON -----------------------------------------------------------------------

// A field's value (tshark prints every value as a JSON string), or "" if absent; key ""
// is the node's own value (an array element).
std::string val(const ptree& t, const std::string& key) {
  if (key.empty()) return t.data();
  const auto it = t.find(key);
  return it == t.not_found() ? "" : it->second.data();
}
double num(const ptree& t, const std::string& key) {
  const std::string v = val(t, key);
  return v.empty() || v == "null" ? std::nan("") : std::stod(v);  // null: uvdar-listen's non-finite
}
long long integer(const ptree& t, const std::string& key) {
  const std::string v = val(t, key);
  return v.empty() ? -999999 : std::stoll(v, nullptr, 0);
}
// Every child with this key, in order (tshark repeats a key for repeated items).
std::vector<const ptree*> all(const ptree& t, const std::string& key) {
  std::vector<const ptree*> out;
  for (const auto& [k, v] : t)
    if (k == key) out.push_back(&v);
  return out;
}
const ptree& child(const ptree& t, const std::string& key) {
  static const ptree empty;
  const auto it = t.find(key);
  return it == t.not_found() ? empty : it->second;
}
bool contains_key(const ptree& t, const std::string& key) {
  for (const auto& [k, v] : t)
    if (k == key || contains_key(v, key)) return true;
  return false;
}

struct Packet {
  long frame = 0;
  std::uint16_t src = 0, dst = 0;
  const ptree* uvdar = nullptr;
  [[nodiscard]] long type() const { return integer(*uvdar, "uvdar.type"); }
};

std::vector<Packet> packets(const ptree& root) {
  std::vector<Packet> out;
  for (const auto& [k, p] : root) {
    const ptree& layers = child(child(p, "_source"), "layers");
    Packet pk;
    pk.frame = integer(child(layers, "frame"), "frame.number");
    pk.src = std::uint16_t(integer(child(layers, "udp"), "udp.srcport"));
    pk.dst = std::uint16_t(integer(child(layers, "udp"), "udp.dstport"));
    const auto it = layers.find("uvdar");
    if (it == layers.not_found()) continue;
    pk.uvdar = &it->second;
    out.push_back(pk);
  }
  return out;
}

// tshark prints a float with 6 significant digits, uvdar-listen with `decimals` decimals:
// the two agree within both roundings.
void expect_same_float(double dissected, double listened, int decimals, const std::string& what) {
  if (!std::isfinite(listened)) {
    EXPECT_FALSE(std::isfinite(dissected)) << what;
    return;
  }
  const double tolerance = 0.5 * std::pow(10.0, -decimals) + 5e-6 * std::fabs(listened) + 1e-9;
  EXPECT_NEAR(dissected, listened, tolerance) << what;
}

// One target as the dissector shows it and as uvdar-listen printed it (JSON).
void expect_target_matches(const ptree& dissected, const ptree& listened, const std::string& where) {
  SCOPED_TRACE(where);
  EXPECT_EQ(integer(dissected, "uvdar.target.track_id"), integer(listened, "track"));
  const auto id = [](const ptree& l, const char* k) { return val(l, k) == "null" ? -1LL : integer(l, k); };
  EXPECT_EQ(integer(dissected, "uvdar.target.signal_id"), id(listened, "id"));
  EXPECT_EQ(integer(dissected, "uvdar.target.target_id"), id(listened, "target"));
  // uvdar-listen prints x, y and confidence with 3 decimals, bearings with 6.
  expect_same_float(num(dissected, "uvdar.target.x"), num(listened, "x"), 3, "x");
  expect_same_float(num(dissected, "uvdar.target.y"), num(listened, "y"), 3, "y");
  expect_same_float(num(dissected, "uvdar.target.confidence"), num(listened, "confidence"), 3, "confidence");
  const char* axes[] = {"x", "y", "z"};
  for (const auto& [field, key] : {std::pair{"uvdar.target.bearing_camera", "bearing"}, std::pair{"uvdar.target.bearing_body", "bearing_body"}}) {
    const ptree& v = child(dissected, field);
    int i = 0;
    for (const auto& [k, component] : child(listened, key)) {
      expect_same_float(num(v, std::string(field) + "." + axes[i]), num(component, ""), 6,
                        std::string(field) + "." + axes[i]);
      ++i;
    }
    EXPECT_EQ(i, 3);
  }
  EXPECT_EQ(integer(dissected, "uvdar.target.peak"), integer(listened, "peak"));
  EXPECT_EQ(integer(dissected, "uvdar.target.age_frames"), integer(listened, "age"));
  EXPECT_EQ(val(child(dissected, "uvdar.target.flags_tree"), "uvdar.target.flags.predicted") == "1",
            val(listened, "predicted") == "true");
}

// One drone (1.3's drones block) as the dissector shows it and as uvdar-listen printed it.
void expect_drone_matches(const ptree& dissected, const ptree& listened, const std::string& where) {
  SCOPED_TRACE(where);
  EXPECT_EQ(integer(dissected, "uvdar.drone.target_id"), integer(listened, "target"));
  const char* axes[] = {"x", "y", "z"};
  for (const auto& [field, key] : {std::pair{"uvdar.drone.position_camera", "position"},
                                   std::pair{"uvdar.drone.position_body", "position_body"}}) {
    const ptree& v = child(dissected, field);
    int i = 0;
    for (const auto& [k, component] : child(listened, key)) {
      if (i >= 3) break;
      expect_same_float(num(v, std::string(field) + "." + axes[i]), num(component, ""), 6, std::string(field) + "." + axes[i]);
      ++i;
    }
    EXPECT_EQ(i, 3) << key;
  }
  expect_same_float(num(dissected, "uvdar.drone.distance_m"), num(listened, "distance"), 3, "distance");
  const ptree& flags = child(dissected, "uvdar.drone.flags_tree");
  EXPECT_EQ(val(flags, "uvdar.drone.flags.heading_known") == "1", val(listened, "heading") != "null");
  EXPECT_EQ(val(flags, "uvdar.drone.flags.measured") == "1", val(listened, "measured") == "true");
  if (val(listened, "heading") != "null")
    expect_same_float(num(dissected, "uvdar.drone.heading_deg"), num(listened, "heading"), 2, "heading");
  EXPECT_EQ(integer(dissected, "uvdar.drone.led_count") > 0, !child(listened, "leds").empty());
}

// The frame reports from the daemon's `port` to uvdar-listen's, per trigger sequence number
// and part, compared field by field with what uvdar-listen printed for the same frame
// (`listened`, by trigger sequence number); split frames also as reassembled.
struct FramesCompared {
  long missing = 0;  // frames uvdar-listen printed that the capture does not hold whole
  long lost = 0;     // sequence gaps the dissector showed
  long split = 0;    // frames of more than one part, compared reassembled too
  long drones = 0;   // drone records compared (1.3's drones block)
  std::map<std::uint64_t, std::map<long, const Packet*>> parts;  // seq -> part index -> packet
};
void compare_frames_into(FramesCompared& out, const std::vector<Packet>& all_packets, std::uint16_t port,
                         std::uint16_t listen_port, const std::map<std::uint64_t, ptree>& listened) {
  std::map<std::uint64_t, std::map<long, const Packet*>>& parts = out.parts;  // seq -> part index -> packet
  long& lost = out.lost;
  long& split = out.split;
  for (const Packet& p : all_packets) {
    if (p.src != port || p.dst != listen_port || p.type() != 16) continue;
    const ptree& u = *p.uvdar;
    if (const std::string gap = val(u, "uvdar.lost_before"); !gap.empty()) lost += std::stol(gap);
    parts[std::stoull(val(u, "uvdar.frame.trigger_seq"))][integer(u, "uvdar.frame.part_index")] = &p;
  }
  // Failures before this comparison do not cut it short: only its own.
  const auto failures = [] { return ::testing::UnitTest::GetInstance()->current_test_info()->result()->total_part_count(); };
  const int failures_before = failures();
  long frames_compared_after_failure = 0;
  long& missing = out.missing;
  for (const auto& [seq, line] : listened) {
    SCOPED_TRACE("trigger seq " + std::to_string(seq));
    if (failures() > failures_before && ++frames_compared_after_failure > 3) {
      ADD_FAILURE() << "the remaining frames are not compared: the first differences are above";
      break;
    }
    const auto it = parts.find(seq);
    if (it == parts.end()) {
      ++missing;
      continue;
    }
    const ptree& first = *it->second.begin()->second->uvdar;
    const long count = integer(first, "uvdar.frame.part_count");
    if (long(it->second.size()) != count) {
      ++missing;
      continue;
    }
    const auto targets_listened = all(child(line, "targets"), "");
    const auto drones_listened = all(child(line, "drones"), "");
    std::vector<const ptree*> targets_dissected, drones_dissected;
    for (const auto& [index, p] : it->second) {
      const ptree& u = *p->uvdar;
      EXPECT_EQ(integer(u, "uvdar.frame.camera_id"), integer(line, "camera"));
      EXPECT_EQ(val(u, "uvdar.frame.t_trigger_real_ns"), val(line, "t_trigger_ns"));
      EXPECT_EQ(val(u, "uvdar.frame.t_trigger_mono_ns"), val(line, "t_trigger_mono_ns"));
      EXPECT_EQ(val(child(u, "uvdar.frame.flags_tree"), "uvdar.frame.flags.gap_before") == "1", val(line, "gap") == "true");
      EXPECT_EQ(integer(u, "uvdar.frame.total_targets"), long(targets_listened.size()));
      EXPECT_EQ(val(child(u, "uvdar.flags_tree"), "uvdar.flags.more_parts") == "1", index + 1 < count);
      const auto here = all(u, "uvdar.target");
      EXPECT_EQ(integer(u, "uvdar.frame.targets_in_part"), long(here.size()));
      targets_dissected.insert(targets_dissected.end(), here.begin(), here.end());
      for (const ptree* block : all(u, "uvdar.block")) {
        const auto drones = all(*block, "uvdar.drone");
        EXPECT_EQ(integer(*block, "uvdar.drones.total"), long(drones_listened.size()));
        drones_dissected.insert(drones_dissected.end(), drones.begin(), drones.end());
      }
    }
    ASSERT_EQ(targets_dissected.size(), targets_listened.size());
    for (std::size_t i = 0; i < targets_listened.size(); ++i)
      expect_target_matches(*targets_dissected[i], *targets_listened[i], "target " + std::to_string(i));
    ASSERT_EQ(drones_dissected.size(), drones_listened.size());
    out.drones += long(drones_listened.size());
    for (std::size_t i = 0; i < drones_listened.size(); ++i)
      expect_drone_matches(*drones_dissected[i], *drones_listened[i], "drone " + std::to_string(i));
    if (count < 2) continue;
    // The part completing the frame shows every target, reassembled; every part links to it.
    ++split;
    const Packet& last = *it->second.rbegin()->second;
    for (const auto& [index, p] : it->second)
      EXPECT_EQ(integer(*p->uvdar, "uvdar.reassembled_in"), last.frame) << "part " << index;
    const ptree& whole = child(*last.uvdar, "uvdar.reassembled");
    EXPECT_EQ(integer(whole, "uvdar.reassembled.targets"), long(targets_listened.size()));
    EXPECT_EQ(long(all(whole, "uvdar.reassembled.part").size()), count);
    const auto reassembled = all(whole, "uvdar.target");
    ASSERT_EQ(reassembled.size(), targets_listened.size());
    for (std::size_t i = 0; i < targets_listened.size(); ++i)
      expect_target_matches(*reassembled[i], *targets_listened[i], "reassembled target " + std::to_string(i));
  }
}
FramesCompared compare_frames(const std::vector<Packet>& all_packets, std::uint16_t port, std::uint16_t listen_port,
                              const std::map<std::uint64_t, ptree>& listened) {
  FramesCompared out;
  compare_frames_into(out, all_packets, port, listen_port, listened);
  return out;
}

// ---- Datagrams of a newer minor version (what a 1.x sender with x > 1 may send) ---------

std::vector<std::uint8_t> bytes(const std::uint8_t* p, std::size_t n) { return {p, p + n}; }
void put_u16(std::vector<std::uint8_t>& d, std::size_t at, std::uint16_t v) {
  d[at] = std::uint8_t(v);
  d[at + 1] = std::uint8_t(v >> 8);
}

// A 1.0 frame report grown the way a newer minor grows it: `header_extra` bytes appended to
// the header, `body_extra` to the body header, `record_extra` to each record, and a trailer
// of unknown bytes after the records (flags bit 1 clear: not 1.2's), every size field updated.
std::vector<std::uint8_t> grown_frame_report(const protocol::FrameReportHeader& h, const std::vector<protocol::TargetRecord>& t,
                                             std::size_t header_extra, std::size_t body_extra, std::size_t record_extra,
                                             std::size_t trailer) {
  protocol::Datagram d;
  const std::size_t n = protocol::encode_frame_report_part(d, 3, h, t, 0);
  const std::size_t H = protocol::kHeaderSize, B = protocol::kFrameReportBodyHeaderSize, R = protocol::kTargetRecordSize;
  std::vector<std::uint8_t> out(d.begin(), d.begin() + H);
  out.insert(out.end(), header_extra, 0xA1);
  out.insert(out.end(), d.begin() + H, d.begin() + H + B);
  out.insert(out.end(), body_extra, 0xB2);
  for (std::size_t i = 0; i < t.size(); ++i) {
    out.insert(out.end(), d.begin() + H + B + i * R, d.begin() + H + B + (i + 1) * R);
    out.insert(out.end(), record_extra, 0xC3);
  }
  EXPECT_EQ(H + B + t.size() * R, n);
  // Since 1.3 what follows the records is blocks: a newer minor's unknown block (type and
  // size 0xd4d4 patched below), skipped by its size.
  out.insert(out.end(), trailer, 0xD4);
  if (trailer >= protocol::kBlockHeaderSize) put_u16(out, out.size() - trailer + 2, std::uint16_t(trailer));
  out[5] = 7;                                                                      // minor 1.7
  put_u16(out, 8, std::uint16_t(out.size()));                                      // length
  put_u16(out, 10, std::uint16_t(H + header_extra));                               // header_length
  put_u16(out, H + header_extra, std::uint16_t(B + body_extra));                   // body_header_size
  put_u16(out, H + header_extra + 8, std::uint16_t(R + record_extra));             // target_record_size
  return out;
}

// A datagram no dissector claims, unique to this run.
std::vector<std::uint8_t> probe(const std::string& what) {
  const std::string text = "uvdar-wireshark-test " + what + " " + std::to_string(std::random_device{}()) + "-" +
                           std::to_string(::getpid());
  return {text.begin(), text.end()};
}

std::string daemon_config(std::uint16_t port) {
  // The built-in two drones and 24 steady glints: 28 tracks, more than one datagram holds
  // (20; 21 before 1.2), so every frame report is split in two parts.
  std::string c = "[daemon]\nwait_for_subscriber = true\n[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) +
                  "\n[[camera]]\nbackend = \"fake\"\n[camera.clock]\nrate_hz = 60\n";
  for (int i = 0; i < 24; ++i)
    c += "[[camera.fake.glint]]\npixel = [" + std::to_string(60 + (i % 8) * 90) + ".0, " + std::to_string(60 + (i / 8) * 170) +
         ".0]\npeak = 200.0\n";
  return c;
}

}  // namespace

TEST(WiresharkDissector, DecodesTheDaemonsTrafficAsUvdarListenDoes) {
  const std::string tshark = find_program("tshark");
  if (tshark.empty()) GTEST_SKIP() << "tshark is not installed (apt-get install tshark): the dissector is not tested";
  TempDir tmp;
  ASSERT_FALSE(tmp.path.empty());

  test::ServingDaemon s = test::start_serving(daemon_config);
  ASSERT_TRUE(s) << s.why;
  const std::uint16_t port = s.port;
  UdpSender crafted;  // newer-minor datagrams to the sink, and a bad Confirm to the daemon
  // The sink's port stays bound (nothing reads it) so that no other process on this machine
  // takes it and adds its own traffic to the capture.
  const UdpSender sink_socket;
  const std::uint16_t sink = sink_socket.port();

  Capture capture(tmp / "capture.pcap", tmp / "capture.log",
                  "udp port " + std::to_string(port) + " or udp port " + std::to_string(sink));
  ASSERT_TRUE(capture.have_tool()) << "neither dumpcap (package wireshark-common, a dependency of tshark) nor tcpdump found";
  ASSERT_EQ(capture.sent_and_captured(crafted, sink, probe("start"), tmp / "capture.pcap", 30s), "");

  // A Subscribe with an 8-byte trailer inside its length (as an authenticated datagram of a
  // later minor would carry), a frame report grown in every block, an end of stream from
  // the reference encoder, and a datagram with bytes beyond its length field.
  std::vector<std::uint8_t> subscribe_with_trailer;
  {
    protocol::Datagram d;
    const std::size_t n = protocol::encode(d, 0, protocol::Subscribe{0x0123456789abcdefULL, 4321});
    subscribe_with_trailer = bytes(d.data(), n);
    subscribe_with_trailer.insert(subscribe_with_trailer.end(), {0xde, 0xad, 0xbe, 0xef, 0x01, 0x02, 0x03, 0x04});
    put_u16(subscribe_with_trailer, 8, std::uint16_t(subscribe_with_trailer.size()));
    crafted.send(sink, subscribe_with_trailer);
  }
  protocol::FrameReportHeader grown_header;
  grown_header.camera_id = 7;
  grown_header.trigger_seq = 987654321012ULL;
  grown_header.total_targets = 2;
  grown_header.flags = protocol::kFrameGapBefore;
  grown_header.t_trigger_real_ns = 1'765'000'000'123'456'789;
  std::vector<protocol::TargetRecord> grown_targets(2);
  grown_targets[0] = {11, 6, 1, 0.75f, 123.25f, 45.5f, {0.6f, 0.0f, 0.8f}, {0.8f, -0.6f, 0.0f}, 777, 0, 99};
  grown_targets[1] = {12, -1, -1, 0.0f, 700.5f, 470.125f, {0.0f, 0.6f, 0.8f}, {0.8f, 0.0f, -0.6f}, 55, protocol::kTargetPredicted, 3};
  crafted.send(sink, grown_frame_report(grown_header, grown_targets, 4, 8, 12, 16));
  {
    protocol::Datagram d;
    const std::size_t n = protocol::encode(d, 41, protocol::EndOfStream{7, 555, 556});
    std::vector<std::uint8_t> eos = bytes(d.data(), n);
    eos.insert(eos.end(), {0x99, 0x98, 0x97});  // beyond the length field: not part of the datagram
    crafted.send(sink, eos);
  }
  // 1.4's messages block from the reference encoder: one message of each framing.
  std::vector<protocol::MessageRecord> crafted_messages(2);
  crafted_messages[0].framing = protocol::MessageFraming::kOurs;
  crafted_messages[0].flags = protocol::kMessageCrcChecked;
  crafted_messages[0].target_id = 3;
  crafted_messages[0].sender = 513;
  crafted_messages[0].leds = 4;
  crafted_messages[0].track_id = 77;
  crafted_messages[0].x = 321.5f;
  crafted_messages[0].type = 9;
  crafted_messages[0].length = 3;
  crafted_messages[0].payload = {0xca, 0xfe, 0x42};
  crafted_messages[1].flags = protocol::kMessageParityChecked;
  crafted_messages[1].sender = 2;
  crafted_messages[1].leds = 1;
  crafted_messages[1].uvdar_kind = protocol::UvdarFrameKind::kTwoPayloads;
  crafted_messages[1].uvdar_azimuth = 11;
  crafted_messages[1].uvdar_velocity = 6;
  {
    protocol::FrameReportHeader h;
    h.camera_id = 5;
    h.trigger_seq = 4242;
    h.messages_dropped = 1;
    protocol::Datagram d;
    const std::size_t n = protocol::encode_frame_report_part(d, 42, h, {}, {}, crafted_messages, 0);
    crafted.send(sink, bytes(d.data(), n));
  }
  // Every truncation of a grown frame report and of a Status (length field matching): the
  // dissector says what is missing, and never fails.
  std::size_t truncations = 0;
  {
    const std::vector<std::uint8_t> whole = grown_frame_report(grown_header, grown_targets, 4, 8, 12, 16);
    protocol::Datagram d;
    protocol::CameraStatus cam;
    cam.camera_id = 3;
    const std::size_t n = protocol::encode_status(d, 50, protocol::StatusHeader{1, 1, 8, 60, 2}, {&cam, 1});
    for (const std::vector<std::uint8_t>& full : {whole, bytes(d.data(), n)})
      for (std::size_t len = protocol::kHeaderSize; len < full.size(); ++len) {
        std::vector<std::uint8_t> cut(full.begin(), full.begin() + len);
        put_u16(cut, 8, std::uint16_t(len));
        crafted.send(sink, cut);
        ++truncations;
      }
  }
  // A Confirm with a cookie the daemon never issued: it answers Refused (bad cookie).
  {
    protocol::Datagram d;
    const std::size_t n = protocol::encode(d, 0, protocol::Confirm{0xfeedfacefeedfaceULL, 0x1234, 0});
    crafted.send(port, bytes(d.data(), n));
  }

  // uvdar-listen subscribes, prints 150 frame reports (2.5 s: at least one Status) and
  // unsubscribes.
  Child listen({UVDAR_LISTEN_BIN, "--port", std::to_string(port), "--json", "--count", "150", "--duration", "60"},
               tmp / "listen.json", tmp / "listen.log");
  ASSERT_EQ(listen.wait(90s), 0) << listen.err() << s.daemon->log();

  // A sentinel after everything: once it is in the file, so is all that came before.
  const std::uint64_t sentinel_seq = std::mt19937_64(std::random_device{}())();
  {
    protocol::Datagram d;
    const std::size_t n = protocol::encode(d, 0, protocol::EndOfStream{9, sentinel_seq, 1});
    ASSERT_EQ(capture.sent_and_captured(crafted, sink, bytes(d.data(), n), tmp / "capture.pcap", 30s), "");
  }
  const long dropped = capture.stop();
  ASSERT_GE(dropped, 0) << "the capture tool did not report its drops:\n" << capture.log();
  EXPECT_EQ(s.daemon->stop(), 0) << s.daemon->log();

  // The dissector finds the daemon on its non-default port by the heuristic.
  ASSERT_EQ(run({tshark, "-X", "lua_script:" + kDissector, "-r", tmp / "capture.pcap", "-2", "-T", "json", "-J", "frame udp uvdar"},
                tmp / "tshark.json", tmp / "tshark.log"),
            0)
      << read_file(tmp / "tshark.log");
  const std::string json_text = read_file(tmp / "tshark.json");
  EXPECT_EQ(json_text.find("Lua Error"), std::string::npos) << "the dissector raised a Lua error";
  ptree root;
  {
    std::istringstream in(json_text);
    ASSERT_NO_THROW(boost::property_tree::read_json(in, root)) << json_text.substr(0, 2000);
  }
  EXPECT_FALSE(contains_key(root, "_ws.lua.error"));
  const std::vector<Packet> all_packets = packets(root);

  // What uvdar-listen printed, per trigger sequence number.
  std::map<std::uint64_t, ptree> listened;
  std::set<long long> listened_ids;
  {
    std::istringstream lines(read_file(tmp / "listen.json"));
    std::string line;
    while (std::getline(lines, line)) {
      ptree l;
      std::istringstream in(line);
      ASSERT_NO_THROW(boost::property_tree::read_json(in, l)) << line;
      for (const auto& [k, t] : child(l, "targets"))
        if (val(t, "id") != "null") listened_ids.insert(integer(t, "id"));
      listened[std::stoull(val(l, "seq"))] = l;
    }
  }
  ASSERT_EQ(listened.size(), 150u);
  EXPECT_EQ(listened_ids, (std::set<long long>{0, 2, 4, 6})) << "the fake scene's four LEDs were decoded";

  // The subscription, as the dissector shows it: Subscribe, Challenge, Confirm echoing the
  // Challenge's cookie (linked to it), Subscribed; Unsubscribe at the end.
  std::uint16_t listen_port = 0;
  std::map<long, const Packet*> by_frame;
  for (const Packet& p : all_packets) by_frame[p.frame] = &p;
  std::map<long, std::string> challenge_cookie;  // frame -> cookie
  long long last_status_frames = 0, last_status_state = -1;
  double best_status_rate = 0;  // the highest frame rate a Status gave
  int subscribes = 0, confirms = 0, subscribed = 0, unsubscribes = 0, refused = 0, statuses = 0;
  for (const Packet& p : all_packets) {
    const ptree& u = *p.uvdar;
    if (p.dst == port && p.type() == 1) {
      ++subscribes;
      listen_port = p.src;
      EXPECT_EQ(integer(u, "uvdar.lease_ms"), 10000) << "uvdar-listen asks for protocol::Client's 10 s lease";
    }
    if (p.src == port && p.type() == 2) {
      EXPECT_EQ(integer(u, "uvdar.cookie_lifetime_ms"), 30000);
      challenge_cookie[p.frame] = val(u, "uvdar.cookie");
    }
    if (p.dst == port && p.type() == 3 && p.src != crafted.port()) {
      ++confirms;
      const long from = integer(u, "uvdar.challenge_in");
      ASSERT_TRUE(challenge_cookie.count(from)) << "Confirm in frame " << p.frame << " not linked to a Challenge";
      EXPECT_EQ(val(u, "uvdar.cookie"), challenge_cookie[from]);
      EXPECT_EQ(val(u, "uvdar.client_nonce"), val(*by_frame[from]->uvdar, "uvdar.client_nonce"));
    }
    if (p.src == port && p.type() == 4) {
      ++subscribed;
      EXPECT_EQ(integer(u, "uvdar.lease_ms"), 10000) << "the lease asked for (within network.max_lease_ms)";
      EXPECT_EQ(integer(u, "uvdar.subscribers"), 1);
      EXPECT_EQ(integer(u, "uvdar.max_subscribers"), 8);
      EXPECT_EQ(val(u, "uvdar.session"), "0") << "1.2's session field, 0 without authentication";
    }
    if (p.dst == port && p.type() == 6) {
      ++unsubscribes;
      EXPECT_NE(val(u, "uvdar.challenge_in"), "") << "the Unsubscribe's cookie is one a Challenge gave";
    }
    if (p.src == port && p.dst == crafted.port()) {
      ++refused;
      EXPECT_EQ(p.type(), 5);
      EXPECT_EQ(integer(u, "uvdar.refuse_reason"), 2) << "bad cookie";
      EXPECT_EQ(val(u, "uvdar.client_nonce"), "0xfeedfacefeedface");
      EXPECT_EQ(integer(u, "uvdar.max_subscribers"), 8);
    }
    if (p.src == port && p.type() == 17) {
      ++statuses;
      EXPECT_EQ(integer(u, "uvdar.status.camera_count"), 1);
      EXPECT_EQ(integer(u, "uvdar.status.camera_record_size"), 104);
      EXPECT_EQ(integer(u, "uvdar.subscribers"), 1);
      EXPECT_EQ(integer(u, "uvdar.max_subscribers"), 8);
      EXPECT_NE(val(u, "uvdar.status.malformed_datagrams"), "");
      EXPECT_EQ(val(u, "uvdar.status.auth_rejects"), "0") << "1.2's body header field, 0 without authentication";
      const auto cams = all(u, "uvdar.camera");
      ASSERT_EQ(cams.size(), 1u);
      EXPECT_EQ(integer(*cams[0], "uvdar.camera.id"), 0);
      last_status_state = integer(*cams[0], "uvdar.camera.state");
      EXPECT_TRUE(last_status_state == 1 || last_status_state == 2) << "starting or streaming";
      EXPECT_GE(integer(*cams[0], "uvdar.camera.triggers"), integer(*cams[0], "uvdar.camera.frames"));
      for (const char* counter : {"missed_triggers", "drops_capture", "drops_detect", "drops_report", "bad_frames",
                                  "points_truncated", "active_tracks", "reopens", "usb_resets", "frames_without_edge"})
        EXPECT_NE(val(*cams[0], std::string("uvdar.camera.") + counter), "") << counter;
      EXPECT_NE(val(*cams[0], "uvdar.camera.edges_without_frame"), "") << "the 1.1 counters are shown";
      EXPECT_GE(integer(*cams[0], "uvdar.camera.frames"), last_status_frames) << "a counter never goes back";
      last_status_frames = integer(*cams[0], "uvdar.camera.frames");
      const double rate = num(*cams[0], "uvdar.camera.frame_rate_hz");
      EXPECT_GE(rate, 0.0);
      EXPECT_LE(rate, 240.0) << "a measured rate of the 60 Hz clock (a misread float is far off)";
      best_status_rate = std::max(best_status_rate, rate);
    }
  }
  ASSERT_NE(listen_port, 0) << "no Subscribe from uvdar-listen decoded";
  for (const Packet& p : all_packets)
    if (p.src == port || p.dst == port) {
      EXPECT_EQ(val(child(*p.uvdar, "uvdar.flags_tree"), "uvdar.flags.authenticated"), "0") << "frame " << p.frame;
      EXPECT_FALSE(contains_key(*p.uvdar, "uvdar.auth")) << "frame " << p.frame;
      EXPECT_FALSE(contains_key(*p.uvdar, "uvdar.trailer")) << "frame " << p.frame << ": every byte is a known field";
    }
  EXPECT_GE(subscribes, 1);
  EXPECT_GE(confirms, 1);
  EXPECT_GE(subscribed, 1);
  EXPECT_EQ(unsubscribes, 1);
  EXPECT_EQ(refused, 1);
  EXPECT_GE(statuses, 1);
  // uvdar-listen ran 2.5 s: the last Status (at least 1 s after the first frame) counts frames
  // of the 60 Hz fake clock.
  EXPECT_GT(last_status_frames, 0);
  EXPECT_EQ(last_status_state, 2) << "streaming";
  // The rate is frames since the Status before over the time since it: beside stress-ng the
  // last Status once covered an interval with no frame (0 Hz, truthfully). Some Status of the
  // run must show frames flowing.
  EXPECT_GT(best_status_rate, 0.0) << "no Status gave a frame rate";

  const FramesCompared c = compare_frames(all_packets, port, listen_port, listened);
  // Only the capture may lose what uvdar-listen received (and it says how much it dropped).
  EXPECT_LE(c.missing, dropped) << "frames uvdar-listen printed that the dissector did not show whole";
  EXPECT_GE(c.split, 150 - dropped - 5) << "28 targets do not fit one datagram: (nearly) every frame is split";
  EXPECT_GT(c.drones, 100) << "the built-in drones' positions (1.3's drones block) were compared";
  EXPECT_LE(c.lost, dropped) << "sequence gaps the dissector shows: only what the capture dropped";

  // The crafted datagrams of a newer minor version.
  std::vector<const Packet*> to_sink;
  for (const Packet& p : all_packets)
    if (p.dst == sink && p.src == crafted.port()) to_sink.push_back(&p);
  ASSERT_GE(to_sink.size(), 5u)
      << "Subscribe with trailer, grown frame report, end of stream, messages, sentinel (maybe resent)";
  std::size_t sentinels = 0;
  while (sentinels < to_sink.size() && val(*to_sink[to_sink.size() - 1 - sentinels]->uvdar, "uvdar.eos.last_seq") ==
                                          std::to_string(sentinel_seq))
    ++sentinels;
  EXPECT_GE(sentinels, 1u);
  // The truncated ones, each shown as UVDAR with what is missing (no Lua error: above).
  const std::size_t truncated = to_sink.size() - 4 - sentinels;
  EXPECT_LE(truncated, truncations);
  EXPECT_GE(long(truncated), long(truncations) - dropped);
  for (std::size_t i = 4; i < 4 + truncated; ++i) {
    const ptree& u = *to_sink[i]->uvdar;
    const long type = to_sink[i]->type();
    EXPECT_TRUE(type == 16 || type == 17) << "frame " << to_sink[i]->frame;
    // Cut inside its blocks: flagged. Cut in the frame report's trailer: both targets shown.
    EXPECT_TRUE(contains_key(u, "uvdar.truncated") || (type == 16 && all(u, "uvdar.target").size() == 2))
        << "frame " << to_sink[i]->frame << " (" << integer(u, "uvdar.length") << " bytes)";
  }
  {
    const ptree& u = *to_sink[0]->uvdar;
    EXPECT_EQ(to_sink[0]->type(), 1);
    EXPECT_EQ(val(u, "uvdar.client_nonce"), "0x0123456789abcdef");
    EXPECT_EQ(integer(u, "uvdar.lease_ms"), 4321);
    EXPECT_EQ(val(u, "uvdar.trailer"), "de:ad:be:ef:01:02:03:04") << "the unparsed trailer";
    EXPECT_FALSE(contains_key(u, "_ws.malformed"));
  }
  {
    const ptree& u = *to_sink[1]->uvdar;
    EXPECT_EQ(to_sink[1]->type(), 16);
    EXPECT_EQ(integer(u, "uvdar.version.minor"), 7);
    EXPECT_EQ(val(u, "uvdar.header.unknown"), "a1:a1:a1:a1");
    EXPECT_EQ(val(u, "uvdar.frame.unknown"), "b2:b2:b2:b2:b2:b2:b2:b2");
    EXPECT_EQ(integer(u, "uvdar.frame.camera_id"), 7);
    EXPECT_EQ(val(u, "uvdar.frame.trigger_seq"), "987654321012");
    EXPECT_EQ(val(u, "uvdar.frame.t_trigger_real_ns"), "1765000000123456789");
    EXPECT_EQ(val(child(u, "uvdar.frame.flags_tree"), "uvdar.frame.flags.gap_before"), "1");
    std::string unknown = "d4";
    for (int i = 1; i < 12; ++i) unknown += ":d4";
    EXPECT_EQ(val(child(u, "uvdar.block"), "uvdar.block.unknown"), unknown) << "the newer minor's block after the records";
    EXPECT_EQ(integer(child(u, "uvdar.block"), "uvdar.block.type"), 0xd4d4);
    EXPECT_FALSE(contains_key(u, "uvdar.trailer"));
    const auto t = all(u, "uvdar.target");
    ASSERT_EQ(t.size(), 2u);
    for (std::size_t i = 0; i < 2; ++i) {
      const protocol::TargetRecord& want = grown_targets[i];
      EXPECT_EQ(integer(*t[i], "uvdar.target.track_id"), want.track_id);
      EXPECT_EQ(integer(*t[i], "uvdar.target.signal_id"), want.signal_id);
      EXPECT_EQ(integer(*t[i], "uvdar.target.target_id"), want.target_id);
      EXPECT_FLOAT_EQ(float(num(*t[i], "uvdar.target.x")), want.x);
      EXPECT_FLOAT_EQ(float(num(*t[i], "uvdar.target.y")), want.y);
      EXPECT_FLOAT_EQ(float(num(*t[i], "uvdar.target.confidence")), want.confidence);
      EXPECT_FLOAT_EQ(float(num(child(*t[i], "uvdar.target.bearing_body"), "uvdar.target.bearing_body.y")), want.bearing_body[1]);
      EXPECT_FLOAT_EQ(float(num(child(*t[i], "uvdar.target.bearing_camera"), "uvdar.target.bearing_camera.z")), want.bearing_camera[2]);
      EXPECT_EQ(integer(*t[i], "uvdar.target.peak"), want.peak);
      EXPECT_EQ(integer(*t[i], "uvdar.target.age_frames"), want.age_frames);
      EXPECT_EQ(val(child(*t[i], "uvdar.target.flags_tree"), "uvdar.target.flags.predicted") == "1",
                (want.flags & protocol::kTargetPredicted) != 0);
      EXPECT_EQ(val(*t[i], "uvdar.target.unknown"), "c3:c3:c3:c3:c3:c3:c3:c3:c3:c3:c3:c3");
    }
    EXPECT_FALSE(contains_key(u, "_ws.malformed"));
  }
  {
    const ptree& u = *to_sink[2]->uvdar;
    EXPECT_EQ(to_sink[2]->type(), 18);
    EXPECT_EQ(integer(u, "uvdar.sequence"), 41);
    EXPECT_EQ(integer(u, "uvdar.lost_before"), 37) << "the grown report before it had sequence 3";
    EXPECT_EQ(integer(u, "uvdar.eos.camera_id"), 7);
    EXPECT_EQ(val(u, "uvdar.eos.last_seq"), "555");
    EXPECT_EQ(val(u, "uvdar.eos.frames"), "556");
    EXPECT_EQ(val(u, "uvdar.trailer"), "99:98:97") << "bytes beyond the length field";
    EXPECT_TRUE(contains_key(u, "uvdar.length_mismatch")) << "the daemon would drop it: flagged";
  }
  {
    const ptree& u = *to_sink[3]->uvdar;
    EXPECT_EQ(to_sink[3]->type(), 16);
    EXPECT_EQ(val(u, "uvdar.frame.trigger_seq"), "4242");
    const ptree& block = child(u, "uvdar.block");
    EXPECT_EQ(integer(block, "uvdar.block.type"), 2);
    EXPECT_EQ(integer(block, "uvdar.messages.in_part"), 2);
    EXPECT_EQ(integer(block, "uvdar.messages.total"), 2);
    EXPECT_EQ(integer(block, "uvdar.messages.dropped"), 1);
    const auto m = all(block, "uvdar.message");
    ASSERT_EQ(m.size(), 2u);
    EXPECT_EQ(integer(*m[0], "uvdar.message.framing"), 1);
    EXPECT_EQ(val(child(*m[0], "uvdar.message.flags_tree"), "uvdar.message.flags.crc_checked"), "1");
    EXPECT_EQ(integer(*m[0], "uvdar.message.target_id"), 3);
    EXPECT_EQ(integer(*m[0], "uvdar.message.sender"), 513);
    EXPECT_EQ(integer(*m[0], "uvdar.message.leds"), 4);
    EXPECT_EQ(integer(*m[0], "uvdar.message.track_id"), 77);
    EXPECT_FLOAT_EQ(float(num(*m[0], "uvdar.message.x")), 321.5f);
    EXPECT_EQ(integer(*m[0], "uvdar.message.type"), 9);
    EXPECT_EQ(val(*m[0], "uvdar.message.payload"), "ca:fe:42");
    EXPECT_EQ(integer(*m[1], "uvdar.message.framing"), 0);
    EXPECT_EQ(val(child(*m[1], "uvdar.message.flags_tree"), "uvdar.message.flags.parity_checked"), "1");
    EXPECT_EQ(integer(*m[1], "uvdar.message.target_id"), -1);
    EXPECT_EQ(integer(*m[1], "uvdar.message.sender"), 2);
    EXPECT_EQ(integer(*m[1], "uvdar.message.uvdar_kind"), 2);
    EXPECT_EQ(integer(*m[1], "uvdar.message.uvdar_azimuth"), 11);
    EXPECT_EQ(integer(*m[1], "uvdar.message.uvdar_velocity"), 6);
    EXPECT_FALSE(contains_key(*m[1], "uvdar.message.payload"));
    EXPECT_FALSE(contains_key(u, "uvdar.trailer"));
    EXPECT_FALSE(contains_key(u, "_ws.malformed"));
  }

  // "Decode As" (the daemon's port given by hand, the heuristic off) decodes the same.
  ASSERT_EQ(run({tshark, "-X", "lua_script:" + kDissector, "-r", tmp / "capture.pcap", "--disable-heuristic", "uvdar_udp",
                 "-d", "udp.port==" + std::to_string(port) + ",uvdar", "-T", "fields", "-e", "uvdar.type", "-Y", "uvdar"},
                tmp / "decode-as.txt", tmp / "decode-as.log"),
            0)
      << read_file(tmp / "decode-as.log");
  std::size_t from_daemon_port = 0;
  for (const Packet& p : all_packets) from_daemon_port += p.src == port || p.dst == port;
  std::istringstream lines(read_file(tmp / "decode-as.txt"));
  std::string line;
  std::size_t decoded = 0;
  while (std::getline(lines, line)) decoded += !line.empty();
  EXPECT_EQ(decoded, from_daemon_port);
}

// Protocol 1.2: an authenticating daemon ([auth] key_file) and uvdar-listen --key-file. Every
// datagram between them is sealed; the dissector shows the trailer (key id, session, tag)
// as its own subtree, parses each body up to where the trailer starts (nothing shown as
// unknown or unparsed), and the frames match what uvdar-listen printed.
TEST(WiresharkDissector, DecodesAnAuthenticatingDaemonsSealedTrafficAsUvdarListenDoes) {
  const std::string tshark = find_program("tshark");
  if (tshark.empty()) GTEST_SKIP() << "tshark is not installed (apt-get install tshark): the dissector is not tested";
  TempDir tmp;
  ASSERT_FALSE(tmp.path.empty());
  const std::string key_file = tmp / "swarm.key";
  ASSERT_EQ(protocol::generate_key_file(key_file), "");  // mode 0600, as the daemon demands
  protocol::AuthKey key;
  ASSERT_EQ(protocol::load_key_file(key_file, key), "");

  test::ServingDaemon s = test::start_serving(
      [&](std::uint16_t port) { return daemon_config(port) + "[auth]\nkey_file = \"" + key_file + "\"\n"; });
  ASSERT_TRUE(s) << s.why;
  const std::uint16_t port = s.port;
  // The key id the daemon prints, which must be the one protocol::make_key computes.
  char key_id_hex[16];
  std::snprintf(key_id_hex, sizeof key_id_hex, "%08x", key.id);
  // (Waited for: the daemon prints it after the "serving" line start_serving waits for, and
  // the pipe may not have delivered it yet; beside stress-ng it had not, 1 run of 20.)
  ASSERT_TRUE(s.daemon->wait_for_log(std::string("(key id ") + key_id_hex + ")", 10s)) << s.daemon->log();

  UdpSender crafted;  // an unsealed Confirm to the daemon, and the sentinels to the sink
  const UdpSender sink_socket;
  const std::uint16_t sink = sink_socket.port();
  Capture capture(tmp / "capture.pcap", tmp / "capture.log",
                  "udp port " + std::to_string(port) + " or udp port " + std::to_string(sink));
  ASSERT_TRUE(capture.have_tool()) << "neither dumpcap (package wireshark-common, a dependency of tshark) nor tcpdump found";
  ASSERT_EQ(capture.sent_and_captured(crafted, sink, probe("start"), tmp / "capture.pcap", 30s), "");

  // An unsealed Confirm: refused with reason 4 (authentication required), unsealed, and
  // counted in the status reports' auth_rejects.
  {
    protocol::Datagram d;
    const std::size_t n = protocol::encode(d, 0, protocol::Confirm{0xfeedfacefeedfaceULL, 0x1234, 0});
    crafted.send(port, bytes(d.data(), n));
  }
  // Sealed datagrams of other layouts, to the sink: a Subscribed with 1.1's 16-byte body (no
  // session field: the trailer's bytes must not be read as one), a Subscribe with 4 bytes of
  // a newer minor between its body and the trailer (shown as unparsed, the trailer after
  // them), and an EndOfStream with the flag set but no room for a trailer (malformed).
  const std::uint64_t crafted_session = 0x1122334455667788ULL;
  {
    protocol::Datagram d;
    std::size_t n = protocol::encode(d, 0, protocol::Subscribed{0x0123456789abcdefULL, 5000, 2, 8, 0});
    n = protocol::kHeaderSize + 16;
    d[8] = std::uint8_t(n);
    d[9] = 0;
    n = protocol::seal(d, n, key, crafted_session);
    ASSERT_NE(n, 0u);
    crafted.send(sink, bytes(d.data(), n));
  }
  {
    protocol::Datagram d;
    std::size_t n = protocol::encode(d, 0, protocol::Subscribe{0x0123456789abcdefULL, 4321});
    for (int i = 0; i < 4; ++i) d[n++] = 0xe5;
    d[8] = std::uint8_t(n);
    d[9] = std::uint8_t(n >> 8);
    n = protocol::seal(d, n, key, crafted_session);
    ASSERT_NE(n, 0u);
    crafted.send(sink, bytes(d.data(), n));
  }
  {
    protocol::Datagram d;
    const std::size_t n = protocol::encode(d, 0, protocol::EndOfStream{7, 555, 556});
    d[7] |= protocol::kFlagAuthenticated;
    crafted.send(sink, bytes(d.data(), n));
  }
  // Every truncation of a sealed frame report and a sealed Status (length field matching,
  // flag kept): the last 44 bytes are taken as the trailer, so the body is short, and the
  // dissector says so (or that there is no room for a trailer), never failing.
  std::size_t truncations = 0;
  {
    protocol::FrameReportHeader h;
    h.camera_id = 7;
    h.trigger_seq = 42;
    h.total_targets = 2;
    std::vector<protocol::TargetRecord> t(2);
    t[0] = {11, 6, 1, 0.75f, 123.25f, 45.5f, {0.6f, 0.0f, 0.8f}, {0.8f, -0.6f, 0.0f}, 777, 0, 99};
    t[1] = {12, -1, -1, 0.0f, 700.5f, 470.125f, {0.0f, 0.6f, 0.8f}, {0.8f, 0.0f, -0.6f}, 55, protocol::kTargetPredicted, 3};
    protocol::Datagram report, status;
    const std::size_t rn = protocol::seal(report, protocol::encode_frame_report_part(report, 3, h, t, 0), key, crafted_session);
    protocol::CameraStatus cam;
    cam.camera_id = 3;
    const std::size_t sn = protocol::seal(
        status, protocol::encode_status(status, 50, protocol::StatusHeader{1, 1, 8, 60, 2}, {&cam, 1}), key, crafted_session);
    ASSERT_NE(rn, 0u);
    ASSERT_NE(sn, 0u);
    for (const std::vector<std::uint8_t>& full : {bytes(report.data(), rn), bytes(status.data(), sn)})
      for (std::size_t len = protocol::kHeaderSize; len < full.size(); ++len) {
        std::vector<std::uint8_t> cut(full.begin(), full.begin() + len);
        put_u16(cut, 8, std::uint16_t(len));
        crafted.send(sink, cut);
        ++truncations;
      }
  }
  Child listen({UVDAR_LISTEN_BIN, "--port", std::to_string(port), "--key-file", key_file, "--json", "--count", "150",
                "--duration", "60"},
               tmp / "listen.json", tmp / "listen.log");
  ASSERT_EQ(listen.wait(90s), 0) << listen.err() << s.daemon->log();
  const std::uint64_t sentinel_seq = std::mt19937_64(std::random_device{}())();
  {
    protocol::Datagram d;
    const std::size_t n = protocol::encode(d, 0, protocol::EndOfStream{9, sentinel_seq, 1});
    ASSERT_EQ(capture.sent_and_captured(crafted, sink, bytes(d.data(), n), tmp / "capture.pcap", 30s), "");
  }
  const long dropped = capture.stop();
  ASSERT_GE(dropped, 0) << "the capture tool did not report its drops:\n" << capture.log();
  EXPECT_EQ(s.daemon->stop(), 0) << s.daemon->log();

  ASSERT_EQ(run({tshark, "-X", "lua_script:" + kDissector, "-r", tmp / "capture.pcap", "-2", "-T", "json", "-J", "frame udp uvdar"},
                tmp / "tshark.json", tmp / "tshark.log"),
            0)
      << read_file(tmp / "tshark.log");
  const std::string json_text = read_file(tmp / "tshark.json");
  EXPECT_EQ(json_text.find("Lua Error"), std::string::npos) << "the dissector raised a Lua error";
  ptree root;
  {
    std::istringstream in(json_text);
    ASSERT_NO_THROW(boost::property_tree::read_json(in, root)) << json_text.substr(0, 2000);
  }
  EXPECT_FALSE(contains_key(root, "_ws.lua.error"));
  const std::vector<Packet> all_packets = packets(root);

  std::map<std::uint64_t, ptree> listened;
  {
    std::istringstream lines(read_file(tmp / "listen.json"));
    std::string line;
    while (std::getline(lines, line)) {
      ptree l;
      std::istringstream in(line);
      ASSERT_NO_THROW(boost::property_tree::read_json(in, l)) << line;
      listened[std::stoull(val(l, "seq"))] = l;
    }
  }
  ASSERT_EQ(listened.size(), 150u);

  std::vector<const Packet*> to_sink;
  for (const Packet& p : all_packets)
    if (p.dst == sink && p.src == crafted.port()) to_sink.push_back(&p);
  ASSERT_GE(to_sink.size(), 4u) << "three crafted datagrams and the sentinel";
  {
    SCOPED_TRACE("sealed 1.1 Subscribed");
    const ptree& u = *to_sink[0]->uvdar;
    EXPECT_EQ(to_sink[0]->type(), 4);
    EXPECT_EQ(integer(u, "uvdar.lease_ms"), 5000);
    EXPECT_EQ(integer(u, "uvdar.subscribers"), 2);
    EXPECT_EQ(val(u, "uvdar.session"), "") << "a 16-byte body has no session field";
    EXPECT_EQ(integer(child(u, "uvdar.auth"), "uvdar.auth.key_id"), key.id);
    EXPECT_EQ(val(child(u, "uvdar.auth"), "uvdar.auth.session"), std::to_string(crafted_session));
    EXPECT_FALSE(contains_key(u, "uvdar.trailer"));
    EXPECT_FALSE(contains_key(u, "uvdar.truncated"));
  }
  {
    SCOPED_TRACE("sealed Subscribe with a newer minor's 4 bytes");
    const ptree& u = *to_sink[1]->uvdar;
    EXPECT_EQ(to_sink[1]->type(), 1);
    EXPECT_EQ(integer(u, "uvdar.lease_ms"), 4321);
    EXPECT_EQ(val(u, "uvdar.trailer"), "e5:e5:e5:e5") << "unparsed: what lies between the body and the trailer";
    EXPECT_EQ(integer(child(u, "uvdar.auth"), "uvdar.auth.key_id"), key.id);
    EXPECT_EQ(val(child(u, "uvdar.auth"), "uvdar.auth.session"), std::to_string(crafted_session));
  }
  std::size_t sentinels = 0;  // resent until captured
  while (sentinels < to_sink.size() && val(*to_sink[to_sink.size() - 1 - sentinels]->uvdar, "uvdar.eos.last_seq") ==
                                          std::to_string(sentinel_seq))
    ++sentinels;
  EXPECT_GE(sentinels, 1u);
  const std::size_t truncated = to_sink.size() - 3 - sentinels;
  EXPECT_LE(truncated, truncations);
  EXPECT_GE(long(truncated), long(truncations) - dropped);
  for (std::size_t i = 3; i < 3 + truncated; ++i) {
    const ptree& u = *to_sink[i]->uvdar;
    const long type = to_sink[i]->type();
    EXPECT_TRUE(type == 16 || type == 17) << "frame " << to_sink[i]->frame;
    EXPECT_TRUE(contains_key(u, "uvdar.truncated") || contains_key(u, "uvdar.auth.short"))
        << "frame " << to_sink[i]->frame << " (" << integer(u, "uvdar.length") << " bytes)";
  }
  {
    SCOPED_TRACE("EndOfStream flagged sealed, too short for a trailer");
    const ptree& u = *to_sink[2]->uvdar;
    EXPECT_EQ(to_sink[2]->type(), 18);
    EXPECT_TRUE(contains_key(u, "uvdar.auth.short"));
    EXPECT_FALSE(contains_key(u, "uvdar.auth"));
    EXPECT_EQ(val(u, "uvdar.eos.last_seq"), "555");
  }

  // The frames, field by field, with the bodies ending where the trailer starts. 28
  // targets: 20 fit a sealed part, so every frame is split.
  std::uint16_t listen_port = 0;
  for (const Packet& p : all_packets)
    if (p.dst == port && p.type() == 1 && p.src != crafted.port()) listen_port = p.src;
  ASSERT_NE(listen_port, 0) << "no Subscribe from uvdar-listen decoded";
  const FramesCompared c = compare_frames(all_packets, port, listen_port, listened);
  EXPECT_LE(c.missing, dropped) << "frames uvdar-listen printed that the dissector did not show whole";
  EXPECT_GE(c.split, 150 - dropped - 5) << "(nearly) every frame is split";
  EXPECT_GT(c.drones, 100) << "the drones block, sealed";
  EXPECT_LE(c.lost, dropped) << "sequence gaps the dissector shows: only what the capture dropped";
  for (const auto& [seq, by_part] : c.parts)
    for (const auto& [index, p] : by_part)
      if (index == 0) {
        EXPECT_EQ(integer(*p->uvdar, "uvdar.frame.targets_in_part"),
                  std::min(20LL, integer(*p->uvdar, "uvdar.frame.total_targets")))
            << "seq " << seq << ": a sealed part holds 20 targets";
      }

  // Every datagram between the daemon and uvdar-listen: flag set, trailer with the daemon's
  // key id, and every byte a known field. The daemon's replies (Challenge, Subscribed) carry
  // session 0; its stream one session, the one Subscribed named; uvdar-listen's requests
  // its own session.
  std::set<std::string> stream_sessions, subscribed_sessions, request_sessions;
  int sealed = 0, streamed = 0, statuses = 0, refused = 0;
  long long last_auth_rejects = -1;
  for (const Packet& p : all_packets) {
    const ptree& u = *p.uvdar;
    if (p.src == port && p.dst == crafted.port()) {
      ++refused;
      EXPECT_EQ(p.type(), 5);
      EXPECT_EQ(integer(u, "uvdar.refuse_reason"), 4) << "authentication required";
      EXPECT_EQ(val(u, "uvdar.client_nonce"), "0xfeedfacefeedface");
      EXPECT_EQ(val(child(u, "uvdar.flags_tree"), "uvdar.flags.authenticated"), "0") << "a keyless client can read it";
      EXPECT_FALSE(contains_key(u, "uvdar.auth"));
      EXPECT_FALSE(contains_key(u, "uvdar.trailer"));
      continue;
    }
    const bool from_daemon = p.src == port && p.dst == listen_port, to_daemon = p.src == listen_port && p.dst == port;
    if (!from_daemon && !to_daemon) continue;
    SCOPED_TRACE("frame " + std::to_string(p.frame) + ", type " + std::to_string(p.type()));
    ++sealed;
    EXPECT_EQ(val(child(u, "uvdar.flags_tree"), "uvdar.flags.authenticated"), "1");
    const ptree& auth = child(u, "uvdar.auth");
    EXPECT_EQ(integer(auth, "uvdar.auth.key_id"), key.id);
    EXPECT_EQ(val(auth, "uvdar.auth.tag").size(), 32u * 3 - 1) << "32 bytes, as aa:bb:...";
    const std::string session = val(auth, "uvdar.auth.session");
    EXPECT_NE(session, "");
    EXPECT_FALSE(contains_key(u, "uvdar.trailer")) << "the trailer is not shown as unparsed";
    EXPECT_FALSE(contains_key(u, "uvdar.truncated"));
    for (const char* unknown : {"uvdar.header.unknown", "uvdar.frame.unknown", "uvdar.target.unknown", "uvdar.status.unknown",
                                "uvdar.camera.unknown"})
      EXPECT_FALSE(contains_key(u, unknown)) << unknown << ": the trailer is not read as a newer minor's fields";
    if (to_daemon) {
      request_sessions.insert(session);
    } else if (p.type() == 2 || p.type() == 4) {
      EXPECT_EQ(session, "0") << "replies to requests carry session 0";
      if (p.type() == 4) subscribed_sessions.insert(val(u, "uvdar.session"));
    } else {
      ++streamed;
      stream_sessions.insert(session);
      if (p.type() == 17) {
        ++statuses;
        EXPECT_EQ(integer(u, "uvdar.status.body_header_size"), 32);
        EXPECT_EQ(integer(u, "uvdar.status.camera_count"), 1);
        EXPECT_EQ(long(all(u, "uvdar.camera").size()), 1);
        last_auth_rejects = integer(u, "uvdar.status.auth_rejects");
      }
    }
  }
  EXPECT_EQ(refused, 1);
  // Reason 4 by name, as the Info column shows it.
  ASSERT_EQ(run({tshark, "-X", "lua_script:" + kDissector, "-r", tmp / "capture.pcap", "-2", "-Y", "uvdar.refuse_reason == 4",
                 "-T", "fields", "-e", "_ws.col.Info"},
                tmp / "refused.txt", tmp / "refused.log"),
            0)
      << read_file(tmp / "refused.log");
  EXPECT_EQ(read_file(tmp / "refused.txt"), "Refused: authentication required\n");
  EXPECT_GE(statuses, 1);
  EXPECT_GE(last_auth_rejects, 1) << "the unsealed Confirm, counted";
  EXPECT_GE(streamed, 150);
  EXPECT_GE(sealed, streamed + 4) << "Subscribe, Challenge, Confirm, Subscribed, Unsubscribe";
  ASSERT_EQ(stream_sessions.size(), 1u) << "one session for a subscriber's stream";
  EXPECT_NE(*stream_sessions.begin(), "0");
  EXPECT_EQ(subscribed_sessions, stream_sessions) << "Subscribed names the stream's session";
  ASSERT_EQ(request_sessions.size(), 1u) << "uvdar-listen seals every request with its own session";
  EXPECT_NE(*request_sessions.begin(), "0");
}
