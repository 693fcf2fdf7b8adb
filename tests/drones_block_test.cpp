// Protocol 1.3's drones block (docs/protocol.md "Drones block"): round trip, how parts split
// when many drones are in view, 1.2 readers skipping it, the 1.3 client reading 1.2 reports,
// and malformed block lengths dropped and counted, never read past or crashed on.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <memory>
#include <random>
#include <vector>

#include "protocol/auth.hpp"
#include "protocol/byte_io.hpp"
#include "protocol/client.hpp"
#include "protocol/wire.hpp"
#include "loopback_sender.hpp"

using namespace uvdar::protocol;

namespace {

TargetRecord make_target(std::uint32_t i) {
  TargetRecord t;
  t.track_id = 100 + i;
  t.signal_id = std::int16_t(i);
  t.target_id = std::int16_t(i / 4);
  t.x = float(i);
  t.peak = std::uint16_t(100 + i);
  return t;
}

DroneRecord make_drone(int i) {
  DroneRecord d;
  d.target_id = std::int16_t(i);
  d.flags = std::uint16_t(i % 2 ? kDroneHeadingKnown | kDroneMeasured : kDroneSingleLed | kDroneMeasured);
  d.leds = std::uint16_t(0x5 + i);
  d.led_count = std::uint8_t(1 + i % 4);
  d.position_camera = {0.5f + float(i), -0.25f, 12.0f + float(i)};
  d.position_body = {12.0f + float(i), -0.5f - float(i), 0.25f};
  // Symmetric: the wire carries the upper triangle.
  d.covariance_camera = {0.04f, 0.001f, -0.002f, 0.001f, 0.05f, 0.003f, -0.002f, 0.003f, 0.9f + float(i)};
  d.covariance_body = {0.9f, 0.002f, 0.003f, 0.002f, 0.04f, -0.001f, 0.003f, -0.001f, 0.05f};
  d.heading_rad = i % 2 ? 0.1f * float(i) : 0.f;
  d.heading_sigma_rad = i % 2 ? 0.05f : 0.f;
  return d;
}

bool same(const DroneRecord& a, const DroneRecord& b) {
  return a.target_id == b.target_id && a.flags == b.flags && a.leds == b.leds && a.led_count == b.led_count &&
         a.position_camera == b.position_camera && a.position_body == b.position_body &&
         a.covariance_camera == b.covariance_camera && a.covariance_body == b.covariance_body &&
         a.heading_rad == b.heading_rad && a.heading_sigma_rad == b.heading_sigma_rad;
}

// Encodes every part of a frame; each datagram is checked to leave room for the trailer.
std::vector<std::vector<std::uint8_t>> encode_all(const std::vector<TargetRecord>& t, const std::vector<DroneRecord>& d) {
  std::vector<std::vector<std::uint8_t>> out;
  FrameReportHeader h;
  h.camera_id = 3;
  h.trigger_seq = 77;
  const std::size_t parts = frame_report_parts(t.size(), d.size());
  for (std::size_t part = 0; part < parts; ++part) {
    Datagram buf;
    const std::size_t n = encode_frame_report_part(buf, std::uint32_t(part), h, t, d, part);
    EXPECT_GT(n, 0u) << "part " << part;
    EXPECT_LE(n + kAuthTrailerSize, kMaxDatagram) << "part " << part << " leaves no room for the trailer";
    out.emplace_back(buf.begin(), buf.begin() + long(n));
  }
  Datagram buf;
  EXPECT_EQ(encode_frame_report_part(buf, 0, h, t, d, parts), 0u) << "a part past the last";
  return out;
}

struct Decoded {
  std::vector<TargetRecord> targets;
  std::vector<DroneRecord> drones;
  std::size_t parts = 0;
};

Decoded decode_all(const std::vector<std::vector<std::uint8_t>>& datagrams) {
  Decoded out;
  for (const auto& v : datagrams) {
    Parsed p;
    EXPECT_EQ(parse_header(v, p), ParseError::kNone);
    EXPECT_EQ(p.header.minor, kVersionMinor);
    FrameReportHeader h;
    std::array<TargetRecord, kMaxTargetsInReceivedPart> t;
    std::array<DroneRecord, kMaxDronesInReceivedPart> d;
    EXPECT_EQ(decode_frame_report(p, h, t, d), ParseError::kNone);
    out.targets.insert(out.targets.end(), t.begin(), t.begin() + h.targets_in_part);
    out.drones.insert(out.drones.end(), d.begin(), d.begin() + h.drones_in_part);
    ++out.parts;
  }
  return out;
}

}  // namespace

TEST(DronesBlock, RoundTripsWithTheTargetsOfItsFrame) {
  std::vector<TargetRecord> targets;
  for (std::uint32_t i = 0; i < 12; ++i) targets.push_back(make_target(i));
  std::vector<DroneRecord> drones;
  for (int i = 0; i < 3; ++i) drones.push_back(make_drone(i));
  const auto datagrams = encode_all(targets, drones);
  ASSERT_EQ(datagrams.size(), 1u) << "12 tracks and 3 drones share one datagram";
  EXPECT_EQ(datagrams[0].size(),
            kHeaderSize + kFrameReportBodyHeaderSize + 12 * kTargetRecordSize + kDronesBlockOverhead + 3 * kDroneRecordSize);
  const Decoded d = decode_all(datagrams);
  ASSERT_EQ(d.targets.size(), 12u);
  ASSERT_EQ(d.drones.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(same(d.drones[std::size_t(i)], drones[std::size_t(i)])) << i;
  // The drones block's layout, byte by byte as docs/protocol.md gives it.
  const std::uint8_t* b = datagrams[0].data() + kHeaderSize + kFrameReportBodyHeaderSize + 12 * kTargetRecordSize;
  ByteReader r({b, kDronesBlockOverhead + 3 * kDroneRecordSize});
  EXPECT_EQ(r.u16(), 1);                                          // type: drones
  EXPECT_EQ(r.u16(), kDronesBlockOverhead + 3 * kDroneRecordSize); // block size
  EXPECT_EQ(r.u16(), 8);                                          // drones header size
  EXPECT_EQ(r.u16(), 88);                                         // record size
  EXPECT_EQ(r.u16(), 3);                                          // in this part
  EXPECT_EQ(r.u16(), 3);                                          // in the frame
  EXPECT_EQ(r.i16(), 0);                                          // target
  EXPECT_EQ(r.u16(), kDroneSingleLed | kDroneMeasured);
  EXPECT_EQ(r.u16(), 5);   // leds
  EXPECT_EQ(r.u8(), 1);    // led_count
  r.skip(1);
  EXPECT_EQ(r.f32(), 0.5f);  // position_camera.x at record offset 8
  r.skip(8 + 12);
  EXPECT_EQ(r.f32(), 0.04f);   // covariance_camera xx at 32
  EXPECT_EQ(r.f32(), 0.001f);  // xy
  EXPECT_EQ(r.f32(), -0.002f); // xz
  EXPECT_EQ(r.f32(), 0.05f);   // yy
  EXPECT_EQ(r.f32(), 0.003f);  // yz
  EXPECT_EQ(r.f32(), 0.9f);    // zz
  EXPECT_TRUE(r.ok());
}

// Parts hold 20 target records; a drone record (88 bytes) goes where the records leave
// room, and what does not fit goes into parts of drones alone, 12 each, all under 1200
// bytes sealed.
TEST(DronesBlock, ManyDronesSpillIntoPartsOfTheirOwn) {
  EXPECT_EQ(kDronesPerDatagram, 12u);
  EXPECT_EQ(frame_report_parts(0, 0), 1u);
  EXPECT_EQ(frame_report_parts(12, 3), 1u);
  EXPECT_EQ(frame_report_parts(20, 0), 1u);
  EXPECT_EQ(frame_report_parts(20, 1), 2u);   // 20 records leave 44 bytes: no drone fits
  EXPECT_EQ(frame_report_parts(0, 13), 2u);
  EXPECT_EQ(frame_report_parts(25, 10), 3u);  // 20 records; 5 records and 9 drones; the 10th drone
  for (const auto& [nt, nd] : {std::pair{20, 1}, {0, 13}, {25, 10}, {128, 32}, {45, 100}, {7, 0}}) {
    std::vector<TargetRecord> targets;
    for (int i = 0; i < nt; ++i) targets.push_back(make_target(std::uint32_t(i)));
    std::vector<DroneRecord> drones;
    for (int i = 0; i < nd; ++i) drones.push_back(make_drone(i));
    const auto datagrams = encode_all(targets, drones);
    EXPECT_EQ(datagrams.size(), frame_report_parts(targets.size(), drones.size()));
    const Decoded d = decode_all(datagrams);
    ASSERT_EQ(d.targets.size(), targets.size()) << nt << "/" << nd;
    ASSERT_EQ(d.drones.size(), drones.size()) << nt << "/" << nd;
    for (std::size_t i = 0; i < drones.size(); ++i) EXPECT_TRUE(same(d.drones[i], drones[i])) << i;
  }
}

// A 1.2 reader (the decoder without blocks) reads a 1.3 report's targets as before.
TEST(DronesBlock, A12ReaderReadsTheTargetsAndSkipsTheBlock) {
  std::vector<TargetRecord> targets;
  for (std::uint32_t i = 0; i < 12; ++i) targets.push_back(make_target(i));
  const auto datagrams = encode_all(targets, {make_drone(0), make_drone(1)});
  Parsed p;
  ASSERT_EQ(parse_header(datagrams[0], p), ParseError::kNone);
  FrameReportHeader h;
  std::array<TargetRecord, kMaxTargetsInReceivedPart> t;
  ASSERT_EQ(decode_frame_report(p, h, t), ParseError::kNone);
  EXPECT_EQ(h.targets_in_part, 12);
  EXPECT_EQ(h.drones_in_part, 0);
  for (std::size_t i = 0; i < 12; ++i) EXPECT_EQ(t[i].track_id, targets[i].track_id);
}

namespace {

// Sends whole datagrams from a vector.
struct Sender : uvdar::test::LoopbackSender {
  using LoopbackSender::LoopbackSender;
  void send(const std::vector<std::uint8_t>& d) const { LoopbackSender::send(d.data(), d.size()); }
};

Client listening_client() {
  ClientOptions o;
  o.subscribe = false;
  o.listen_address = "127.0.0.1";
  return Client(o);
}

// The next frame report, or nullopt after a generous deadline.
std::optional<FrameReport> next_report(Client& c) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline)
    if (auto ev = c.poll(std::chrono::milliseconds(100)))
      if (auto* r = std::get_if<FrameReport>(&*ev)) return *r;
  return std::nullopt;
}

// A frame report of `targets` target records with raw bytes appended after the records
// (and the length fixed), as a sender of another minor might send it.
std::vector<std::uint8_t> report_with_tail(std::uint8_t minor, std::uint64_t seq, std::size_t targets,
                                           const std::vector<std::uint8_t>& tail) {
  std::vector<TargetRecord> t;
  for (std::uint32_t i = 0; i < targets; ++i) t.push_back(make_target(i));
  FrameReportHeader h;
  h.trigger_seq = seq;
  Datagram d;
  const std::size_t n = encode_frame_report_part(d, std::uint32_t(seq), h, t, 0);
  std::vector<std::uint8_t> v(d.begin(), d.begin() + long(n));
  v.insert(v.end(), tail.begin(), tail.end());
  v[5] = minor;
  v[8] = std::uint8_t(v.size() & 0xff);
  v[9] = std::uint8_t(v.size() >> 8);
  return v;
}

std::vector<std::uint8_t> block(std::uint16_t type, std::uint16_t size, std::size_t payload) {
  std::vector<std::uint8_t> b(4 + payload, 0);
  b[0] = std::uint8_t(type & 0xff);
  b[1] = std::uint8_t(type >> 8);
  b[2] = std::uint8_t(size & 0xff);
  b[3] = std::uint8_t(size >> 8);
  return b;
}

// The drones block of `drones` encoded by the library (type, size, header, records).
std::vector<std::uint8_t> drones_block(const std::vector<DroneRecord>& drones) {
  Datagram d;
  const std::size_t n = encode_frame_report_part(d, 0, FrameReportHeader{}, {}, drones, 0);
  return {d.begin() + long(kHeaderSize + kFrameReportBodyHeaderSize), d.begin() + long(n)};
}

}  // namespace

// The 1.3 client reads a 1.2 daemon's report (no block: no drones) and a 1.3 report whose
// drones block follows a block type it does not know (skipped).
TEST(ClientCompat, Reads12ReportsAndSkipsUnknownBlocks) {
  Client client = listening_client();
  ASSERT_EQ(client.open(), "");
  const Sender daemon(client.local_port());
  daemon.send(report_with_tail(2, 1, 5, {}));
  auto r = next_report(client);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->targets.size(), 5u);
  EXPECT_TRUE(r->drones.empty());

  std::vector<std::uint8_t> tail = block(99, 4 + 10, 10);  // a newer minor's block
  const auto drones = drones_block({make_drone(4), make_drone(5)});
  tail.insert(tail.end(), drones.begin(), drones.end());
  daemon.send(report_with_tail(4, 2, 3, tail));
  r = next_report(client);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->targets.size(), 3u);
  ASSERT_EQ(r->drones.size(), 2u);
  EXPECT_TRUE(same(r->drones[1], make_drone(5)));
  EXPECT_EQ(client.stats().malformed, 0u);
}

// A block whose length is wrong makes the datagram malformed: dropped, counted, and the
// next good report still arrives.
TEST(DronesBlock, MalformedBlockLengthsAreDroppedAndCounted) {
  std::vector<std::vector<std::uint8_t>> bad_tails;
  bad_tails.push_back(block(1, 2, 0));         // size below the block header
  bad_tails.push_back(block(1, 3, 0));
  bad_tails.push_back(block(99, 200, 10));     // past the body's end
  bad_tails.push_back({1, 0});                 // 2 stray bytes: no room for a block header
  {
    auto t = drones_block({make_drone(0), make_drone(1)});
    t[2] = std::uint8_t(t[2] - 1);             // block one byte short of its records
    t.pop_back();
    bad_tails.push_back(t);
  }
  {
    auto t = drones_block({make_drone(0)});
    t[6] = 87;                                 // record size below 88
    bad_tails.push_back(t);
  }
  {
    auto t = drones_block({make_drone(0)});
    t[8] = 2;                                  // says 2 drones, holds 1
    t[10] = 2;
    bad_tails.push_back(t);
  }
  {
    auto t = drones_block({make_drone(0)});
    t[10] = 0;                                 // more in this part than in the frame
    bad_tails.push_back(t);
  }
  {
    auto t = drones_block({make_drone(0)});
    t[8] = 200;                                // more than a receiver holds
    t[10] = 200;
    bad_tails.push_back(t);
  }
  {
    auto t = drones_block({make_drone(0)});
    t[4] = 4;                                  // drones header size below 8
    bad_tails.push_back(t);
  }
  {
    auto t = drones_block({make_drone(0)});
    const auto again = t;
    t.insert(t.end(), again.begin(), again.end());  // two drones blocks in one part
    bad_tails.push_back(t);
  }
  // Zero padding is not malformed: a padded body read before 1.3, and still does.
  for (const std::size_t zeros : {1, 3, 4, 100}) {
    auto tail = drones_block({make_drone(0)});
    tail.insert(tail.end(), zeros, 0);
    const auto v = report_with_tail(3, 9, 2, tail);
    Parsed p;
    ASSERT_EQ(parse_header(v, p), ParseError::kNone);
    FrameReportHeader h;
    std::array<TargetRecord, kMaxTargetsInReceivedPart> t;
    std::array<DroneRecord, kMaxDronesInReceivedPart> d;
    EXPECT_EQ(decode_frame_report(p, h, t, d), ParseError::kNone) << zeros << " zero bytes";
    EXPECT_EQ(h.drones_in_part, 1) << zeros;
  }
  for (std::size_t i = 0; i < bad_tails.size(); ++i) {
    const auto grown = report_with_tail(3, 9, 2, bad_tails[i]);
    // In a buffer of exactly its size, so that ASan sees any read past the datagram (a
    // vector may hold more than its size).
    const auto exact = std::make_unique<std::uint8_t[]>(grown.size());
    std::memcpy(exact.get(), grown.data(), grown.size());
    const std::span<const std::uint8_t> v(exact.get(), grown.size());
    Parsed p;
    ASSERT_EQ(parse_header(v, p), ParseError::kNone) << i;
    FrameReportHeader h;
    std::array<TargetRecord, kMaxTargetsInReceivedPart> t;
    std::array<DroneRecord, kMaxDronesInReceivedPart> d;
    EXPECT_EQ(decode_frame_report(p, h, t, d), ParseError::kBadBody) << "bad tail " << i;
  }

  Client client = listening_client();
  ASSERT_EQ(client.open(), "");
  const Sender daemon(client.local_port());
  for (std::size_t i = 0; i < bad_tails.size(); ++i) daemon.send(report_with_tail(3, 10 + i, 2, bad_tails[i]));
  daemon.send(report_with_tail(3, 100, 2, drones_block({make_drone(7)})));
  const auto r = next_report(client);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->header.trigger_seq, 100u) << "no malformed report reached the caller";
  ASSERT_EQ(r->drones.size(), 1u);
  EXPECT_EQ(client.stats().malformed, bad_tails.size());
}

// Random mutations and every truncation of datagrams with drones never crash the 1.3
// decoder or read outside the datagram (ASan), and a truncation never decodes.
TEST(DronesBlock, SurvivesMutatedAndTruncatedDatagrams) {
  std::vector<TargetRecord> targets;
  for (std::uint32_t i = 0; i < 5; ++i) targets.push_back(make_target(i));
  std::vector<DroneRecord> drones;
  for (int i = 0; i < 14; ++i) drones.push_back(make_drone(i));
  auto datagrams = encode_all(targets, drones);
  const AuthKey key = make_key(std::array<std::uint8_t, kKeySize>{9});
  for (std::size_t i = 0, n = datagrams.size(); i < n; ++i) {
    auto v = datagrams[i];
    v.resize(v.size() + kAuthTrailerSize);
    ASSERT_EQ(seal(v, datagrams[i].size(), key, 5), v.size());
    datagrams.push_back(std::move(v));
  }
  std::array<TargetRecord, kMaxTargetsInReceivedPart> t;
  std::array<DroneRecord, kMaxDronesInReceivedPart> d;
  auto decodes = [&](std::span<const std::uint8_t> in) {
    Parsed p;
    if (parse_header(in, p) != ParseError::kNone) return false;
    FrameReportHeader h;
    const bool ok = decode_frame_report(p, h, t, d) == ParseError::kNone;
    if (ok) {
      EXPECT_LE(h.targets_in_part, t.size());
      EXPECT_LE(h.drones_in_part, d.size());
      EXPECT_LE(h.drones_in_part, h.total_drones);
    }
    return ok;
  };
  int truncated_decoded = 0;
  for (const auto& v : datagrams) {
    EXPECT_TRUE(decodes(v));
    for (std::size_t len = 0; len < v.size(); ++len) truncated_decoded += decodes({v.data(), len});
  }
  EXPECT_EQ(truncated_decoded, 0);
  std::mt19937 rng(42);
  int ok = 0, bad = 0;
  for (int round = 0; round < 20000; ++round) {
    auto v = datagrams[std::size_t(rng()) % datagrams.size()];
    const int flips = 1 + int(rng() % 4);
    for (int f = 0; f < flips; ++f) v[std::size_t(rng()) % v.size()] = std::uint8_t(rng());
    (decodes(v) ? ok : bad)++;
  }
  EXPECT_GT(ok, 0);
  EXPECT_GT(bad, 0);
}
