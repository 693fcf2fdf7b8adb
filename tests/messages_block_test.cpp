// Protocol 1.4's messages block (docs/protocol.md "Messages block"): round trip with the
// targets and drones of its frame, byte layout, how parts split, a 1.3 reader skipping it,
// and truncated, oversized or duplicated blocks dropped and counted.
#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <memory>
#include <optional>
#include <vector>

#include "protocol/byte_io.hpp"
#include "protocol/client.hpp"
#include "protocol/wire.hpp"
#include "loopback_sender.hpp"

using namespace uvdar::protocol;

namespace {

TargetRecord target(std::uint32_t i) {
  TargetRecord t;
  t.track_id = 100 + i;
  t.signal_id = std::int16_t(i);
  t.target_id = std::int16_t(i / 4);
  return t;
}

DroneRecord drone(int i) {
  DroneRecord d;
  d.target_id = std::int16_t(i);
  d.position_camera = {0.f, 0.f, 10.f + float(i)};
  return d;
}

// Alternates the framings; every field distinct, so a swapped offset shows.
MessageRecord message(int i) {
  MessageRecord m;
  if (i % 2) {
    m.framing = MessageFraming::kOurs;
    m.flags = kMessageCrcChecked;
    m.target_id = std::int16_t(i);
    m.sender = std::uint16_t(0xBEE0 + i);
    m.type = std::uint8_t(i % 16);
    m.length = std::uint8_t(i % 9);
    for (int b = 0; b < m.length; ++b) m.payload[std::size_t(b)] = std::uint8_t(0x10 * b + i);
  } else {
    m.framing = MessageFraming::kUvdar;
    m.flags = kMessageParityChecked;
    m.target_id = kUnknownId;
    m.sender = std::uint16_t(i % 4);
    m.uvdar_kind = UvdarFrameKind(i / 2 % 3);
    m.type = std::uint8_t(i % 4);
    m.uvdar_enable = 1;
    m.uvdar_angle_code = std::uint8_t(i % 16);
    m.uvdar_value = std::uint8_t((i + 1) % 16);
    m.uvdar_azimuth = std::uint8_t((i + 2) % 16);
    m.uvdar_velocity = std::uint8_t((i + 3) % 16);
  }
  m.leds = std::uint8_t(1 + i % 4);
  m.track_id = std::uint32_t(500 + i);
  m.x = 10.5f + float(i);
  m.y = -2.25f - float(i);
  return m;
}

std::vector<std::vector<std::uint8_t>> encode_all(const std::vector<TargetRecord>& t, const std::vector<DroneRecord>& d,
                                                  const std::vector<MessageRecord>& m, std::uint16_t dropped = 0) {
  std::vector<std::vector<std::uint8_t>> out;
  FrameReportHeader h;
  h.camera_id = 2;
  h.trigger_seq = 41;
  h.messages_dropped = dropped;
  const std::size_t parts = frame_report_parts(t.size(), d.size(), m.size());
  EXPECT_EQ(frame_report_parts(t.size(), d.size(), 0), frame_report_parts(t.size(), d.size()));
  for (std::size_t part = 0; part < parts; ++part) {
    Datagram buf;
    const std::size_t n = encode_frame_report_part(buf, std::uint32_t(part), h, t, d, m, part);
    EXPECT_GT(n, 0u) << "part " << part;
    EXPECT_LE(n + kAuthTrailerSize, kMaxDatagram) << "part " << part << " leaves no room for the trailer";
    out.emplace_back(buf.begin(), buf.begin() + long(n));
  }
  Datagram buf;
  EXPECT_EQ(encode_frame_report_part(buf, 0, h, t, d, m, parts), 0u) << "a part past the last";
  return out;
}

struct Decoded {
  std::vector<TargetRecord> targets;
  std::vector<DroneRecord> drones;
  std::vector<MessageRecord> messages;
  std::vector<std::size_t> messages_per_part;
  std::uint16_t total_messages = 0, dropped = 0;
};

Decoded decode_all(const std::vector<std::vector<std::uint8_t>>& datagrams) {
  Decoded out;
  for (const auto& v : datagrams) {
    Parsed p;
    EXPECT_EQ(parse_header(v, p), ParseError::kNone);
    EXPECT_EQ(p.header.minor, 4);
    FrameReportHeader h;
    std::array<TargetRecord, kMaxTargetsInReceivedPart> t;
    std::array<DroneRecord, kMaxDronesInReceivedPart> d;
    std::array<MessageRecord, kMaxMessagesInReceivedPart> m;
    EXPECT_EQ(decode_frame_report(p, h, t, d, m), ParseError::kNone);
    out.targets.insert(out.targets.end(), t.begin(), t.begin() + h.targets_in_part);
    out.drones.insert(out.drones.end(), d.begin(), d.begin() + h.drones_in_part);
    out.messages.insert(out.messages.end(), m.begin(), m.begin() + h.messages_in_part);
    out.messages_per_part.push_back(h.messages_in_part);
    if (h.messages_in_part) {
      out.total_messages = h.total_messages;
      out.dropped = h.messages_dropped;
    }
  }
  return out;
}

std::optional<FrameReport> next_report(Client& c) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline)
    if (auto ev = c.poll(std::chrono::milliseconds(100)))
      if (auto* r = std::get_if<FrameReport>(&*ev)) return *r;
  return std::nullopt;
}

Client listening_client() {
  ClientOptions o;
  o.subscribe = false;
  o.listen_address = "127.0.0.1";
  return Client(o);
}

// The messages block as the library encodes it (block header, its header, the records).
std::vector<std::uint8_t> messages_block(const std::vector<MessageRecord>& m) {
  Datagram d;
  const std::size_t n = encode_frame_report_part(d, 0, FrameReportHeader{}, {}, {}, m, 0);
  return {d.begin() + long(kHeaderSize + kFrameReportBodyHeaderSize), d.begin() + long(n)};
}

// A report of two targets with `tail` after the records, as a sender of `minor` sends it.
std::vector<std::uint8_t> report_with_tail(std::uint8_t minor, std::uint64_t seq, const std::vector<std::uint8_t>& tail) {
  FrameReportHeader h;
  h.trigger_seq = seq;
  const std::vector<TargetRecord> t{target(0), target(1)};
  Datagram d;
  const std::size_t n = encode_frame_report_part(d, std::uint32_t(seq), h, t, 0);
  std::vector<std::uint8_t> v(d.begin(), d.begin() + long(n));
  v.insert(v.end(), tail.begin(), tail.end());
  v[5] = minor;
  v[8] = std::uint8_t(v.size() & 0xff);
  v[9] = std::uint8_t(v.size() >> 8);
  return v;
}

}  // namespace

TEST(MessagesBlock, RoundTripsWithTheTargetsAndDronesOfItsFrame) {
  std::vector<TargetRecord> targets;
  for (std::uint32_t i = 0; i < 12; ++i) targets.push_back(target(i));
  const std::vector<DroneRecord> drones{drone(0), drone(1), drone(2)};
  std::vector<MessageRecord> messages;
  for (int i = 0; i < 4; ++i) messages.push_back(message(i));
  const auto datagrams = encode_all(targets, drones, messages, 3);
  ASSERT_EQ(datagrams.size(), 1u) << "12 tracks, 3 drones and 4 messages share one datagram";
  const std::size_t drones_end = kHeaderSize + kFrameReportBodyHeaderSize + 12 * kTargetRecordSize +
                                 kDronesBlockOverhead + 3 * kDroneRecordSize;
  EXPECT_EQ(datagrams[0].size(), drones_end + kMessagesBlockOverhead + 4 * kMessageRecordSize);
  const Decoded d = decode_all(datagrams);
  EXPECT_EQ(d.targets.size(), 12u);
  EXPECT_EQ(d.drones.size(), 3u);
  ASSERT_EQ(d.messages.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(d.messages[i], messages[i]) << i;
  EXPECT_EQ(d.total_messages, 4);
  EXPECT_EQ(d.dropped, 3);

  // Byte by byte as docs/protocol.md gives it: the block's header, then record 1 (ours).
  ByteReader r({datagrams[0].data() + drones_end, kMessagesBlockOverhead + 4 * kMessageRecordSize});
  EXPECT_EQ(r.u16(), 2);                                             // block type
  EXPECT_EQ(r.u16(), kMessagesBlockOverhead + 4 * kMessageRecordSize);  // block size
  EXPECT_EQ(r.u16(), 12);                                            // messages header size
  EXPECT_EQ(r.u16(), 36);                                            // record size
  EXPECT_EQ(r.u16(), 4);                                             // in part
  EXPECT_EQ(r.u16(), 4);                                             // total
  EXPECT_EQ(r.u16(), 3);                                             // dropped
  EXPECT_EQ(r.u16(), 0);                                             // reserved
  r.skip(kMessageRecordSize);                                        // record 0
  const MessageRecord& m = messages[1];
  EXPECT_EQ(r.u8(), 1);                                              // framing: ours
  EXPECT_EQ(r.u8(), kMessageCrcChecked);
  EXPECT_EQ(r.i16(), 1);                                             // target
  EXPECT_EQ(r.u16(), 0xBEE1);                                        // sender
  EXPECT_EQ(r.u8(), m.leds);
  EXPECT_EQ(r.u8(), 0);                                              // uvdar kind
  EXPECT_EQ(r.u32(), 501u);                                          // track
  EXPECT_EQ(r.f32(), 11.5f);                                         // x
  EXPECT_EQ(r.f32(), -3.25f);                                        // y
  EXPECT_EQ(r.u8(), 1);                                              // type
  EXPECT_EQ(r.u8(), 1);                                              // length
  r.skip(6);                                                         // UVDAR's fields, reserved
  EXPECT_EQ(r.u8(), 0x01);                                           // payload[0]
  for (int i = 1; i < 8; ++i) EXPECT_EQ(r.u8(), 0) << "payload " << i;
  // Record 2: UVDAR's two-payload frame (kind at 7, its fields at 22-26).
  EXPECT_EQ(r.u8(), 0);
  EXPECT_EQ(r.u8(), kMessageParityChecked);
  EXPECT_EQ(r.i16(), -1);
  EXPECT_EQ(r.u16(), 2);
  r.skip(1);
  EXPECT_EQ(r.u8(), 1);                                              // one payload (i / 2 % 3)
  r.skip(12);
  EXPECT_EQ(r.u8(), 2);                                              // msg_type
  EXPECT_EQ(r.u8(), 0);
  EXPECT_EQ(r.u8(), 1);                                              // enable
  EXPECT_EQ(r.u8(), 2);                                              // angle code
  EXPECT_EQ(r.u8(), 3);                                              // value
  EXPECT_EQ(r.u8(), 4);                                              // azimuth
  EXPECT_EQ(r.u8(), 5);                                              // velocity
  EXPECT_TRUE(r.ok());
}

// Messages go into the room targets and drones leave, then into parts of their own; the
// targets' and drones' parts stay those of 1.3.
TEST(MessagesBlock, SpillIntoPartsOfTheirOwnAfterTargetsAndDrones) {
  for (const std::size_t nt : {0, 1, 12, 20, 21, 60, 128}) {
    for (const std::size_t nd : {0, 3, 13, 32}) {
      for (const std::size_t nm : {0, 1, 5, 16}) {
        std::vector<TargetRecord> t;
        for (std::uint32_t i = 0; i < nt; ++i) t.push_back(target(i));
        std::vector<DroneRecord> d;
        for (std::size_t i = 0; i < nd; ++i) d.push_back(drone(int(i)));
        std::vector<MessageRecord> m;
        for (std::size_t i = 0; i < nm; ++i) m.push_back(message(int(i)));
        const auto datagrams = encode_all(t, d, m);
        const Decoded got = decode_all(datagrams);
        ASSERT_EQ(got.targets.size(), nt) << nt << "/" << nd << "/" << nm;
        ASSERT_EQ(got.drones.size(), nd) << nt << "/" << nd << "/" << nm;
        ASSERT_EQ(got.messages, m) << nt << "/" << nd << "/" << nm;
        const std::size_t old_parts = frame_report_parts(nt, nd);
        EXPECT_GE(datagrams.size(), old_parts);
        EXPECT_LE(datagrams.size(), old_parts + 1) << "16 messages fit one part of their own";
        if (nm) {
          EXPECT_EQ(got.total_messages, nm);
        }
      }
    }
  }
  // 20 tracks fill part 0 (44 bytes left): 16 messages go into a part of their own.
  std::vector<TargetRecord> t;
  for (std::uint32_t i = 0; i < 20; ++i) t.push_back(target(i));
  std::vector<MessageRecord> m;
  for (int i = 0; i < 16; ++i) m.push_back(message(i));
  const Decoded got = decode_all(encode_all(t, {}, m));
  EXPECT_EQ(got.messages_per_part, (std::vector<std::size_t>{0, 16}));
}

// A 1.3 reader (the decoder that knows the drones block only) reads a 1.4 report's targets
// and drones as before and skips the messages block as an unknown type.
TEST(MessagesBlock, A13ReaderReadsTargetsAndDronesAndSkipsTheBlock) {
  std::vector<TargetRecord> targets;
  for (std::uint32_t i = 0; i < 8; ++i) targets.push_back(target(i));
  const auto datagrams = encode_all(targets, {drone(0), drone(1)}, {message(0), message(1), message(2)});
  ASSERT_EQ(datagrams.size(), 1u);
  Parsed p;
  ASSERT_EQ(parse_header(datagrams[0], p), ParseError::kNone);
  FrameReportHeader h;
  std::array<TargetRecord, kMaxTargetsInReceivedPart> t;
  std::array<DroneRecord, kMaxDronesInReceivedPart> d;
  ASSERT_EQ(decode_frame_report(p, h, t, d), ParseError::kNone);
  EXPECT_EQ(h.targets_in_part, 8);
  EXPECT_EQ(h.drones_in_part, 2);
  EXPECT_EQ(h.messages_in_part, 0);
  EXPECT_EQ(d[1].target_id, 1);
  // The 1.2 reader too.
  ASSERT_EQ(decode_frame_report(p, h, t), ParseError::kNone);
  EXPECT_EQ(h.targets_in_part, 8);
  // And a block type 1.4 does not know, before the messages, is skipped by a 1.4 reader.
  std::vector<std::uint8_t> tail{99, 0, 4 + 6, 0, 1, 2, 3, 4, 5, 6};
  const auto block = messages_block({message(5)});
  tail.insert(tail.end(), block.begin(), block.end());
  const auto v = report_with_tail(5, 7, tail);
  ASSERT_EQ(parse_header(v, p), ParseError::kNone);
  std::array<MessageRecord, kMaxMessagesInReceivedPart> m;
  ASSERT_EQ(decode_frame_report(p, h, t, d, m), ParseError::kNone);
  ASSERT_EQ(h.messages_in_part, 1);
  EXPECT_EQ(m[0], message(5));
  // A 1.3 sender's datagram with a type-2 block: before 1.4 type 2 meant nothing, so skipped.
  const auto old = report_with_tail(3, 8, messages_block({message(5)}));
  ASSERT_EQ(parse_header(old, p), ParseError::kNone);
  ASSERT_EQ(decode_frame_report(p, h, t, d, m), ParseError::kNone);
  EXPECT_EQ(h.messages_in_part, 0);
}

// Truncated, oversized or duplicated messages blocks make the datagram malformed: the
// decoder says so without reading outside it (ASan), the client drops and counts it, and
// the next good report still arrives with its messages.
TEST(MessagesBlock, TruncatedOrOversizedBlocksAreDroppedAndCounted) {
  std::vector<std::vector<std::uint8_t>> bad;
  {
    auto b = messages_block({message(0), message(1)});
    b[2] = std::uint8_t(b[2] - 1);  // block one byte short of its records
    b.pop_back();
    bad.push_back(b);
  }
  {
    auto b = messages_block({message(0)});
    b[2] = std::uint8_t(b[2] + 40);  // block size past the body's end
    bad.push_back(b);
  }
  {
    auto b = messages_block({message(0)});
    b[6] = 35;  // record size below 36
    bad.push_back(b);
  }
  {
    auto b = messages_block({message(0)});
    b[4] = 8;  // messages header size below 12
    bad.push_back(b);
  }
  {
    auto b = messages_block({message(0)});
    b[8] = 2;  // says 2 messages, holds 1
    b[10] = 2;
    bad.push_back(b);
  }
  {
    auto b = messages_block({message(0)});
    b[10] = 0;  // more in this part than in the frame
    bad.push_back(b);
  }
  {
    // More records than a receiver holds (a block that big cannot fit 1200 bytes; the
    // counts say so): oversized.
    auto b = messages_block({message(0)});
    b[8] = std::uint8_t(kMaxMessagesInReceivedPart + 1);
    b[10] = 200;
    bad.push_back(b);
  }
  {
    auto b = messages_block({message(1)});
    b[16 + 21] = 9;  // payload length above 8
    bad.push_back(b);
  }
  {
    auto b = messages_block({message(0)});
    const auto again = b;
    b.insert(b.end(), again.begin(), again.end());  // two messages blocks in one part
    bad.push_back(b);
  }
  for (std::size_t i = 0; i < bad.size(); ++i) {
    const auto grown = report_with_tail(4, 9, bad[i]);
    const auto exact = std::make_unique<std::uint8_t[]>(grown.size());
    std::memcpy(exact.get(), grown.data(), grown.size());
    const std::span<const std::uint8_t> v(exact.get(), grown.size());
    Parsed p;
    ASSERT_EQ(parse_header(v, p), ParseError::kNone) << i;
    FrameReportHeader h;
    std::array<TargetRecord, kMaxTargetsInReceivedPart> t;
    std::array<DroneRecord, kMaxDronesInReceivedPart> d;
    std::array<MessageRecord, kMaxMessagesInReceivedPart> m;
    EXPECT_EQ(decode_frame_report(p, h, t, d, m), ParseError::kBadBody) << "bad block " << i;
    // Every truncation of the good datagram fails at the header's length check.
    for (std::size_t len = 0; len < v.size(); ++len) {
      Parsed q;
      if (parse_header(v.first(len), q) == ParseError::kNone) {
        EXPECT_NE(decode_frame_report(q, h, t, d, m), ParseError::kNone) << i << " cut at " << len;
      }
    }
  }

  Client client = listening_client();
  ASSERT_EQ(client.open(), "");
  const uvdar::test::LoopbackSender daemon(client.local_port());
  for (std::size_t i = 0; i < bad.size(); ++i) {
    const auto v = report_with_tail(4, 10 + i, bad[i]);
    daemon.send(v.data(), v.size());
  }
  const auto good = report_with_tail(4, 100, messages_block({message(3), message(4)}));
  daemon.send(good.data(), good.size());
  const auto r = next_report(client);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->header.trigger_seq, 100u) << "no malformed report reached the caller";
  ASSERT_EQ(r->messages.size(), 2u);
  EXPECT_EQ(r->messages[1], message(4));
  EXPECT_EQ(client.stats().malformed, bad.size());
}

// The client joins a frame's messages over its parts and keeps the frame's counts when the
// last part carries none.
TEST(MessagesBlock, ClientJoinsMessagesOverParts) {
  std::vector<TargetRecord> t;
  for (std::uint32_t i = 0; i < 20; ++i) t.push_back(target(i));
  std::vector<DroneRecord> d;
  for (int i = 0; i < 13; ++i) d.push_back(drone(i));
  std::vector<MessageRecord> m;
  for (int i = 0; i < 16; ++i) m.push_back(message(i));
  const auto datagrams = encode_all(t, d, m, 2);
  ASSERT_GE(datagrams.size(), 3u);
  Client client = listening_client();
  ASSERT_EQ(client.open(), "");
  const uvdar::test::LoopbackSender daemon(client.local_port());
  for (const auto& v : datagrams) daemon.send(v.data(), v.size());
  const auto r = next_report(client);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->targets.size(), 20u);
  EXPECT_EQ(r->drones.size(), 13u);
  EXPECT_EQ(r->messages, m);
  EXPECT_EQ(r->header.total_messages, 16);
  EXPECT_EQ(r->header.messages_dropped, 2);
}
