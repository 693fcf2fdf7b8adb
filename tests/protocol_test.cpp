#include <gtest/gtest.h>

#include <cstring>

#include <map>
#include <random>
#include <string>

#include "protocol/auth.hpp"
#include "protocol/byte_io.hpp"
#include "protocol/wire.hpp"

using namespace uvdar::protocol;

namespace {

TargetRecord make_target(std::uint32_t i) {
  TargetRecord t;
  t.track_id = 100 + i;
  t.signal_id = std::int16_t(i % 3 == 0 ? kUnknownId : i);
  t.target_id = std::int16_t(i / 4);
  t.confidence = 0.5f + float(i) / 100.f;
  t.x = 10.25f + float(i);
  t.y = 20.5f + float(i);
  t.bearing_camera = {0.1f, -0.2f, 0.97f};
  t.bearing_body = {0.97f, -0.1f, 0.2f};
  t.peak = std::uint16_t(200 + i);
  t.flags = std::uint16_t(i & 1);
  t.age_frames = i * 7;
  return t;
}

bool same(const TargetRecord& a, const TargetRecord& b) {
  return a.track_id == b.track_id && a.signal_id == b.signal_id && a.target_id == b.target_id &&
         a.confidence == b.confidence && a.x == b.x && a.y == b.y && a.bearing_camera == b.bearing_camera &&
         a.bearing_body == b.bearing_body && a.peak == b.peak && a.flags == b.flags && a.age_frames == b.age_frames;
}

}  // namespace

TEST(Protocol, SubscriptionMessagesRoundTrip) {
  Datagram d;
  std::size_t n = encode(d, 7, Subscribe{0x1122334455667788ull, 5000});
  Parsed p;
  ASSERT_EQ(parse_header({d.data(), n}, p), ParseError::kNone);
  EXPECT_EQ(p.header.type, MessageType::kSubscribe);
  EXPECT_EQ(p.header.sequence, 7u);
  Subscribe s;
  ASSERT_EQ(decode(p, s), ParseError::kNone);
  EXPECT_EQ(s.client_nonce, 0x1122334455667788ull);
  EXPECT_EQ(s.lease_ms, 5000u);

  const std::size_t subscribe_size = n;
  n = encode(d, 1, Challenge{42, 0xdeadbeefcafef00dull, 30000});
  EXPECT_LE(n, subscribe_size) << "a challenge must never be larger than the subscribe that caused it";
  ASSERT_EQ(parse_header({d.data(), n}, p), ParseError::kNone);
  Challenge c;
  ASSERT_EQ(decode(p, c), ParseError::kNone);
  EXPECT_EQ(c.cookie, 0xdeadbeefcafef00dull);
  EXPECT_EQ(c.cookie_lifetime_ms, 30000u);

  n = encode(d, 2, Refused{42, RefuseReason::kFull, 8});
  EXPECT_LE(n, subscribe_size);
  ASSERT_EQ(parse_header({d.data(), n}, p), ParseError::kNone);
  Refused r;
  ASSERT_EQ(decode(p, r), ParseError::kNone);
  EXPECT_EQ(r.reason, RefuseReason::kFull);
  EXPECT_EQ(r.max_subscribers, 8);

  n = encode(d, 3, Confirm{42, 99, 1234});
  ASSERT_EQ(parse_header({d.data(), n}, p), ParseError::kNone);
  Confirm cf;
  ASSERT_EQ(decode(p, cf), ParseError::kNone);
  EXPECT_EQ(cf.cookie, 99u);
  EXPECT_EQ(cf.lease_ms, 1234u);
  // Decoding as the wrong type is refused.
  Subscribe wrong;
  EXPECT_EQ(decode(p, wrong), ParseError::kBadBody);
}

TEST(Protocol, FrameReportSpansPartsUnder1200Bytes) {
  std::vector<TargetRecord> targets;
  for (std::uint32_t i = 0; i < 50; ++i) targets.push_back(make_target(i));
  FrameReportHeader h;
  h.camera_id = 3;
  h.trigger_seq = 123456789012ull;
  h.t_trigger_mono_ns = 111;
  h.t_trigger_real_ns = 222;
  h.t_delivered_mono_ns = 333;
  h.t_sent_real_ns = 444;
  h.flags = kFrameGapBefore;
  const std::size_t parts = frame_report_parts(targets.size());
  EXPECT_EQ(parts, 3u);  // 21 per datagram
  std::vector<TargetRecord> got;
  for (std::size_t part = 0; part < parts; ++part) {
    Datagram d;
    const std::size_t n = encode_frame_report_part(d, std::uint32_t(part), h, targets, part);
    ASSERT_GT(n, 0u);
    EXPECT_LE(n, kMaxDatagram);
    Parsed p;
    ASSERT_EQ(parse_header({d.data(), n}, p), ParseError::kNone);
    EXPECT_EQ(bool(p.header.flags & kFlagMoreParts), part + 1 < parts);
    FrameReportHeader rh;
    std::array<TargetRecord, kTargetsPerDatagram> buf;
    ASSERT_EQ(decode_frame_report(p, rh, buf), ParseError::kNone);
    EXPECT_EQ(rh.camera_id, 3);
    EXPECT_EQ(rh.trigger_seq, h.trigger_seq);
    EXPECT_EQ(rh.part_index, part);
    EXPECT_EQ(rh.part_count, parts);
    EXPECT_EQ(rh.total_targets, 50);
    EXPECT_EQ(rh.flags, kFrameGapBefore);
    EXPECT_EQ(rh.t_delivered_mono_ns, 333);
    got.insert(got.end(), buf.begin(), buf.begin() + rh.targets_in_part);
  }
  ASSERT_EQ(got.size(), targets.size());
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_TRUE(same(got[i], targets[i])) << i;
}

TEST(Protocol, EmptyFrameIsOneDatagram) {
  Datagram d;
  FrameReportHeader h;
  const std::size_t n = encode_frame_report_part(d, 0, h, {}, 0);
  Parsed p;
  ASSERT_EQ(parse_header({d.data(), n}, p), ParseError::kNone);
  FrameReportHeader rh;
  std::array<TargetRecord, 1> buf;
  ASSERT_EQ(decode_frame_report(p, rh, buf), ParseError::kNone);
  EXPECT_EQ(rh.targets_in_part, 0);
}

TEST(Protocol, StatusRoundTrip) {
  std::vector<CameraStatus> cams(2);
  cams[0].camera_id = 0;
  cams[0].state = CameraState::kStreaming;
  cams[0].frame_rate_hz = 59.9f;
  cams[0].drops_detect = 17;
  cams[1].camera_id = 5;
  cams[1].state = CameraState::kError;
  cams[1].missed_triggers = 3;
  StatusHeader h;
  h.subscribers = 2;
  h.max_subscribers = 8;
  h.uptime_s = 99;
  h.malformed_datagrams = 12;
  Datagram d;
  const std::size_t n = encode_status(d, 0, h, cams);
  Parsed p;
  ASSERT_EQ(parse_header({d.data(), n}, p), ParseError::kNone);
  StatusHeader rh;
  std::array<CameraStatus, kCamerasPerStatus> out;
  ASSERT_EQ(decode_status(p, rh, out), ParseError::kNone);
  EXPECT_EQ(rh.camera_count, 2);
  EXPECT_EQ(rh.malformed_datagrams, 12u);
  EXPECT_EQ(out[0].frame_rate_hz, 59.9f);
  EXPECT_EQ(out[0].drops_detect, 17u);
  EXPECT_EQ(out[1].state, CameraState::kError);
  EXPECT_EQ(out[1].missed_triggers, 3u);
}

// 1.1 appended reopen and pairing counters to the camera record; a 1.0 record (80 bytes)
// still decodes, with those fields 0.
TEST(Protocol, StatusRecordGrewIn11AndReads10Records) {
  std::vector<CameraStatus> cams(1);
  cams[0].camera_id = 4;
  cams[0].active_tracks = 6;
  cams[0].reopens = 2;
  cams[0].usb_resets = 1;
  cams[0].frames_without_edge = 9;
  cams[0].edges_without_frame = 11;
  Datagram d;
  const std::size_t n = encode_status(d, 0, StatusHeader{}, cams);
  ASSERT_EQ(n, kHeaderSize + kStatusBodyHeaderSize + kCameraStatusRecordSize);
  Parsed p;
  ASSERT_EQ(parse_header({d.data(), n}, p), ParseError::kNone);
  StatusHeader rh;
  std::array<CameraStatus, kCamerasPerStatus> out;
  ASSERT_EQ(decode_status(p, rh, out), ParseError::kNone);
  EXPECT_EQ(out[0].reopens, 2u);
  EXPECT_EQ(out[0].usb_resets, 1u);
  EXPECT_EQ(out[0].frames_without_edge, 9u);
  EXPECT_EQ(out[0].edges_without_frame, 11u);
  // The same record as a 1.0 daemon sends it: record size 80, datagram cut there.
  const std::size_t n10 = kHeaderSize + kStatusBodyHeaderSize + kCameraStatusRecordSizeV10;
  d[8] = std::uint8_t(n10 & 0xff);
  d[9] = std::uint8_t(n10 >> 8);
  d[5] = 0;  // minor 0
  d[kHeaderSize + 4] = std::uint8_t(kCameraStatusRecordSizeV10);
  std::memset(d.data() + kHeaderSize + kStatusBodyHeaderSize + 76, 0, 4);  // 1.0: reserved
  ASSERT_EQ(parse_header({d.data(), n10}, p), ParseError::kNone);
  out[0].reopens = 77;
  ASSERT_EQ(decode_status(p, rh, out), ParseError::kNone);
  EXPECT_EQ(out[0].camera_id, 4);
  EXPECT_EQ(out[0].active_tracks, 6u);
  EXPECT_EQ(out[0].reopens, 0u);
  EXPECT_EQ(out[0].edges_without_frame, 0u);
}

TEST(Protocol, RejectsBadHeaders) {
  Datagram d;
  const std::size_t n = encode(d, 0, Subscribe{1, 0});
  Parsed p;
  EXPECT_EQ(parse_header({d.data(), 10}, p), ParseError::kTooShort);
  EXPECT_EQ(parse_header({d.data(), n - 1}, p), ParseError::kLengthMismatch);
  Datagram bad = d;
  bad[0] ^= 0xff;
  EXPECT_EQ(parse_header({bad.data(), n}, p), ParseError::kBadMagic);
  bad = d;
  bad[4] = 2;  // major version 2
  EXPECT_EQ(parse_header({bad.data(), n}, p), ParseError::kUnsupportedMajor);
  bad = d;
  bad[10] = 4;  // header length shorter than the v1 header
  bad[11] = 0;
  EXPECT_EQ(parse_header({bad.data(), n}, p), ParseError::kBadBody);
  std::vector<std::uint8_t> big(kMaxDatagram + 1, 0);
  EXPECT_EQ(parse_header(big, p), ParseError::kTooLarge);
}

// A receiver of v1.0 must read a v1.x datagram whose header, body header and records carry
// appended fields, by skipping what it does not know.
TEST(Protocol, SkipsFieldsAppendedByNewerMinorVersions) {
  std::vector<std::uint8_t> d(kMaxDatagram);
  ByteWriter w(d);
  const std::size_t header_len = kHeaderSize + 4, body_header = kFrameReportBodyHeaderSize + 8,
                    record = kTargetRecordSize + 6;
  w.u32(kMagic);
  w.u8(1);
  w.u8(7);  // minor 7
  w.u8(std::uint8_t(MessageType::kFrameReport));
  w.u8(0);
  w.u16(0);  // length patched below
  w.u16(std::uint16_t(header_len));
  w.u32(5);
  w.u32(0xabcdef01);  // appended header field
  w.u16(std::uint16_t(body_header));
  w.u16(9);   // camera
  w.u8(0);
  w.u8(1);
  w.u16(2);   // targets in part
  w.u16(std::uint16_t(record));
  w.u16(2);   // total
  w.u32(0);
  w.u64(77);  // seq
  for (int i = 0; i < 4; ++i) w.i64(i);
  w.u64(0x1234);  // appended body field
  for (int t = 0; t < 2; ++t) {
    w.u32(std::uint32_t(10 + t));
    w.i16(std::int16_t(t));
    w.i16(0);
    for (int k = 0; k < 9; ++k) w.f32(float(k));
    w.u16(50);
    w.u16(0);
    w.u32(3);
    w.zeros(6);  // appended record fields
  }
  const std::size_t n = w.size();
  w.patch_u16(8, std::uint16_t(n));
  Parsed p;
  ASSERT_EQ(parse_header({d.data(), n}, p), ParseError::kNone);
  EXPECT_EQ(p.header.minor, 7);
  FrameReportHeader h;
  std::array<TargetRecord, 4> out;
  ASSERT_EQ(decode_frame_report(p, h, out), ParseError::kNone);
  EXPECT_EQ(h.camera_id, 9);
  EXPECT_EQ(h.trigger_seq, 77u);
  EXPECT_EQ(out[1].track_id, 11u);
  EXPECT_EQ(out[1].signal_id, 1);
  EXPECT_EQ(out[1].peak, 50);
  EXPECT_EQ(out[1].age_frames, 3u);
}

// Random and truncated datagrams must never crash, read out of bounds (ASan) or decode.
TEST(Protocol, SurvivesRandomAndTruncatedDatagrams) {
  std::mt19937 rng(1234);
  std::vector<TargetRecord> targets;
  for (std::uint32_t i = 0; i < 30; ++i) targets.push_back(make_target(i));
  std::vector<std::vector<std::uint8_t>> valid;
  Datagram d;
  FrameReportHeader h;
  for (std::size_t part = 0; part < 2; ++part) {
    const std::size_t n = encode_frame_report_part(d, 0, h, targets, part);
    valid.emplace_back(d.begin(), d.begin() + long(n));
  }
  std::vector<CameraStatus> cams(3);
  valid.emplace_back(d.begin(), d.begin() + long(encode_status(d, 0, StatusHeader{}, cams)));
  valid.emplace_back(d.begin(), d.begin() + long(encode(d, 0, Subscribe{1, 2})));
  valid.emplace_back(d.begin(), d.begin() + long(encode(d, 0, EndOfStream{1, 2, 3})));
  // And sealed (1.2) copies of each: the trailer must not change what decodes.
  const AuthKey key = make_key(std::array<std::uint8_t, kKeySize>{7});
  for (std::size_t i = 0, n = valid.size(); i < n; ++i) {
    std::vector<std::uint8_t> v = valid[i];
    v.resize(v.size() + kAuthTrailerSize);
    ASSERT_EQ(seal(v, valid[i].size(), key, 99), v.size());
    valid.push_back(std::move(v));
  }
  std::array<TargetRecord, kTargetsPerDatagram> tbuf;
  std::array<CameraStatus, kCamerasPerStatus> cbuf;
  auto try_all = [&](std::span<const std::uint8_t> in) {
    Parsed p;
    if (parse_header(in, p) != ParseError::kNone) return false;
    FrameReportHeader fh;
    StatusHeader sh;
    Subscribe s;
    EndOfStream e;
    bool any = decode_frame_report(p, fh, tbuf) == ParseError::kNone;
    any |= decode_status(p, sh, cbuf) == ParseError::kNone;
    any |= decode(p, s) == ParseError::kNone;
    any |= decode(p, e) == ParseError::kNone;
    return any;
  };
  int decoded_truncated = 0;
  for (const auto& v : valid) {
    EXPECT_TRUE(try_all(v));
    for (std::size_t len = 0; len < v.size(); ++len) decoded_truncated += try_all({v.data(), len});
  }
  EXPECT_EQ(decoded_truncated, 0) << "a truncated datagram must never decode";
  // Mutations: flip random bytes of valid datagrams, and pure noise. Each one must come
  // out as exactly one of: decoded by the decoder of its type (and by no other) into a
  // message that keeps the decoder's promises, or rejected with a named reason. The
  // reasons are tallied: every datagram is accounted for, and both outcomes occur.
  std::map<ParseError, int> rejected;
  int decoded = 0, total = 0;
  auto classify = [&](std::span<const std::uint8_t> in) {
    ++total;
    Parsed p;
    const ParseError e = parse_header(in, p);
    if (e != ParseError::kNone) {
      ++rejected[e];
      return;
    }
    EXPECT_EQ(p.header.length, in.size());
    EXPECT_GE(p.header.header_length, kHeaderSize);
    EXPECT_EQ(p.body.data(), in.data() + p.header.header_length);
    const std::size_t trailer = (p.header.flags & kFlagAuthenticated) ? kAuthTrailerSize : 0;
    EXPECT_EQ(p.body.size(), std::size_t(p.header.length - p.header.header_length) - trailer);
    EXPECT_EQ(p.trailer.size(), trailer);
    // Every decoder is tried: a decoder other than the type's own must refuse.
    FrameReportHeader fh;
    StatusHeader sh;
    Subscribe sub;
    Challenge ch;
    Confirm co;
    Subscribed sd;
    Refused rf;
    Unsubscribe un;
    EndOfStream eos;
    const std::map<MessageType, ParseError> results = {
        {MessageType::kFrameReport, decode_frame_report(p, fh, tbuf)},
        {MessageType::kStatus, decode_status(p, sh, cbuf)},
        {MessageType::kSubscribe, decode(p, sub)},
        {MessageType::kChallenge, decode(p, ch)},
        {MessageType::kConfirm, decode(p, co)},
        {MessageType::kSubscribed, decode(p, sd)},
        {MessageType::kRefused, decode(p, rf)},
        {MessageType::kUnsubscribe, decode(p, un)},
        {MessageType::kEndOfStream, decode(p, eos)},
    };
    for (const auto& [type, r] : results) {
      if (type != p.header.type) {
        EXPECT_NE(r, ParseError::kNone) << "a " << to_string(p.header.type) << " decoded as " << to_string(type);
      }
    }
    const auto own = results.find(p.header.type);
    if (own == results.end()) {
      ++rejected[ParseError::kUnexpectedType];
      return;
    }
    if (own->second != ParseError::kNone) {
      ++rejected[own->second];
      return;
    }
    ++decoded;
    if (p.header.type == MessageType::kFrameReport) {
      EXPECT_LT(fh.part_index, fh.part_count);
      EXPECT_LE(fh.targets_in_part, fh.total_targets);
      EXPECT_LE(fh.targets_in_part, kTargetsPerDatagram);
      EXPECT_GE(p.body.size(), kFrameReportBodyHeaderSize + std::size_t(fh.targets_in_part) * kTargetRecordSize)
          << "the records it returned are inside the datagram";
    }
    if (p.header.type == MessageType::kStatus) {
      EXPECT_LE(sh.camera_count, kCamerasPerStatus);
      EXPECT_GE(p.body.size(), kStatusBodyHeaderSizeV11 + std::size_t(sh.camera_count) * kCameraStatusRecordSizeV10);
    }
  };
  const int mutations = 20000;
  for (int i = 0; i < mutations; ++i) {
    std::vector<std::uint8_t> m = valid[std::size_t(rng()) % valid.size()];
    const int flips = 1 + int(rng() % 8);
    for (int f = 0; f < flips; ++f) m[rng() % m.size()] = std::uint8_t(rng());
    classify(m);
    std::vector<std::uint8_t> noise(rng() % (kMaxDatagram + 2));
    for (auto& b : noise) b = std::uint8_t(rng());
    if (noise.size() >= 4) {
      noise[0] = 'U'; noise[1] = 'V'; noise[2] = 'D'; noise[3] = 'R';
    }
    classify(noise);
  }
  int counted = decoded;
  std::string tally = "decoded " + std::to_string(decoded);
  for (const auto& [reason, n] : rejected) {
    EXPECT_NE(reason, ParseError::kNone);
    EXPECT_NE(to_string(reason), "unknown") << "every rejection has a named reason";
    counted += n;
    tally += ", " + std::string(to_string(reason)) + " " + std::to_string(n);
  }
  RecordProperty("outcomes", tally);
  EXPECT_EQ(counted, 2 * mutations) << tally;
  EXPECT_EQ(total, 2 * mutations) << tally;
  // Flips land in payload fields as often as in the header: both outcomes are common, and
  // the header checks each turn some datagrams away.
  EXPECT_GT(decoded, mutations / 20) << tally;
  for (ParseError e : {ParseError::kBadMagic, ParseError::kUnsupportedMajor, ParseError::kLengthMismatch,
                       ParseError::kBadBody, ParseError::kUnexpectedType, ParseError::kTooLarge})
    EXPECT_GT(rejected[e], 0) << to_string(e) << "; " << tally;
}
