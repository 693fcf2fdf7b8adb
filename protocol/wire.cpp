#include "protocol/wire.hpp"

#include "protocol/byte_io.hpp"

namespace uvdar::protocol {

std::string_view to_string(MessageType t) {
  switch (t) {
    case MessageType::kSubscribe: return "subscribe";
    case MessageType::kChallenge: return "challenge";
    case MessageType::kConfirm: return "confirm";
    case MessageType::kSubscribed: return "subscribed";
    case MessageType::kRefused: return "refused";
    case MessageType::kUnsubscribe: return "unsubscribe";
    case MessageType::kFrameReport: return "frame-report";
    case MessageType::kStatus: return "status";
    case MessageType::kEndOfStream: return "end-of-stream";
  }
  return "unknown";
}

std::string_view to_string(ParseError e) {
  switch (e) {
    case ParseError::kNone: return "ok";
    case ParseError::kTooShort: return "datagram shorter than its header";
    case ParseError::kBadMagic: return "bad magic";
    case ParseError::kUnsupportedMajor: return "unsupported major version";
    case ParseError::kLengthMismatch: return "length field does not match the datagram";
    case ParseError::kTooLarge: return "datagram larger than 1200 bytes";
    case ParseError::kBadBody: return "malformed body";
    case ParseError::kUnexpectedType: return "unexpected message type";
  }
  return "unknown";
}

std::string_view to_string(CameraState s) {
  switch (s) {
    case CameraState::kStopped: return "stopped";
    case CameraState::kStarting: return "starting";
    case CameraState::kStreaming: return "streaming";
    case CameraState::kError: return "error";
    case CameraState::kEnded: return "ended";
  }
  return "unknown";
}

namespace {

void write_header(ByteWriter& w, MessageType type, std::uint8_t flags, std::uint32_t seq) {
  w.u32(kMagic);
  w.u8(kVersionMajor);
  w.u8(kVersionMinor);
  w.u8(static_cast<std::uint8_t>(type));
  w.u8(flags);
  w.u16(0);  // length, patched by finish()
  w.u16(static_cast<std::uint16_t>(kHeaderSize));
  w.u32(seq);
}

std::size_t finish(ByteWriter& w) {
  if (!w.ok() || w.size() > kMaxDatagram) return 0;
  w.patch_u16(8, static_cast<std::uint16_t>(w.size()));
  return w.size();
}

// Checks the message type and opens a reader on the body.
bool expect(const Parsed& p, MessageType t, std::size_t min_body) {
  return p.header.type == t && p.body.size() >= min_body;
}

}  // namespace

void patch_sequence(std::span<std::uint8_t> d, std::uint32_t seq) {
  if (d.size() < kHeaderSize) return;
  for (std::size_t i = 0; i < 4; ++i) d[12 + i] = std::uint8_t(seq >> (8 * i));
}

std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const Subscribe& m) {
  ByteWriter w(out);
  write_header(w, MessageType::kSubscribe, 0, seq);
  w.u64(m.client_nonce);
  w.u32(m.lease_ms);
  w.zeros(kSubscribeBodySize - 12);
  return finish(w);
}
std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const Challenge& m) {
  ByteWriter w(out);
  write_header(w, MessageType::kChallenge, 0, seq);
  w.u64(m.client_nonce);
  w.u64(m.cookie);
  w.u32(m.cookie_lifetime_ms);
  return finish(w);
}
std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const Confirm& m) {
  ByteWriter w(out);
  write_header(w, MessageType::kConfirm, 0, seq);
  w.u64(m.client_nonce);
  w.u64(m.cookie);
  w.u32(m.lease_ms);
  return finish(w);
}
std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const Subscribed& m) {
  ByteWriter w(out);
  write_header(w, MessageType::kSubscribed, 0, seq);
  w.u64(m.client_nonce);
  w.u32(m.lease_ms);
  w.u16(m.subscribers);
  w.u16(m.max_subscribers);
  w.u64(m.session);
  return finish(w);
}
std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const Refused& m) {
  ByteWriter w(out);
  write_header(w, MessageType::kRefused, 0, seq);
  w.u64(m.client_nonce);
  w.u16(static_cast<std::uint16_t>(m.reason));
  w.u16(m.max_subscribers);
  return finish(w);
}
std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const Unsubscribe& m) {
  ByteWriter w(out);
  write_header(w, MessageType::kUnsubscribe, 0, seq);
  w.u64(m.client_nonce);
  w.u64(m.cookie);
  return finish(w);
}
std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const EndOfStream& m) {
  ByteWriter w(out);
  write_header(w, MessageType::kEndOfStream, 0, seq);
  w.u16(m.camera_id);
  w.zeros(6);
  w.u64(m.last_seq);
  w.u64(m.frames);
  return finish(w);
}

std::size_t encode_status(std::span<std::uint8_t> out, std::uint32_t seq, const StatusHeader& h,
                          std::span<const CameraStatus> cameras) {
  if (cameras.size() > kCamerasPerStatus) cameras = cameras.first(kCamerasPerStatus);
  ByteWriter w(out);
  write_header(w, MessageType::kStatus, 0, seq);
  w.u16(static_cast<std::uint16_t>(kStatusBodyHeaderSize));
  w.u16(static_cast<std::uint16_t>(cameras.size()));
  w.u16(static_cast<std::uint16_t>(kCameraStatusRecordSize));
  w.u16(h.subscribers);
  w.u16(h.max_subscribers);
  w.u16(0);
  w.u32(h.uptime_s);
  w.u64(h.malformed_datagrams);
  w.u64(h.auth_rejects);
  for (const CameraStatus& c : cameras) {
    w.u16(c.camera_id);
    w.u8(static_cast<std::uint8_t>(c.state));
    w.u8(0);
    w.f32(c.frame_rate_hz);
    w.u64(c.frames);
    w.u64(c.triggers);
    w.u64(c.missed_triggers);
    w.u64(c.drops_capture);
    w.u64(c.drops_detect);
    w.u64(c.drops_report);
    w.u64(c.bad_frames);
    w.u64(c.points_truncated);
    w.u32(c.active_tracks);
    w.u32(c.reopens);
    w.u32(c.usb_resets);
    w.u32(0);
    w.u64(c.frames_without_edge);
    w.u64(c.edges_without_frame);
  }
  return finish(w);
}

bool plan_frame_report_part(std::size_t targets, std::size_t drones, std::size_t part_index, PartPlan& out) {
  return plan_frame_report_part(targets, drones, 0, part_index, out);
}

bool plan_frame_report_part(std::size_t targets, std::size_t drones, std::size_t messages, std::size_t part_index,
                            PartPlan& out) {
  // Each part: target records first (kTargetsPerDatagram at most), then as many drones as
  // the room left holds, then as many messages. So the targets' and drones' parts are those
  // of 1.3, and messages go where room is left, then into parts of their own.
  const auto fit = [](std::size_t room, std::size_t overhead, std::size_t record) {
    return room >= overhead ? (room - overhead) / record : std::size_t(0);
  };
  PartPlan p;
  for (std::size_t part = 0;; ++part) {
    p.targets = std::min(kTargetsPerDatagram, targets - p.first_target);
    std::size_t room = kFrameReportPartRoom - p.targets * kTargetRecordSize;
    p.drones = std::min(fit(room, kDronesBlockOverhead, kDroneRecordSize), drones - p.first_drone);
    if (p.drones > 0) room -= kDronesBlockOverhead + p.drones * kDroneRecordSize;
    p.messages = std::min(fit(room, kMessagesBlockOverhead, kMessageRecordSize), messages - p.first_message);
    if (part == part_index) {
      out = p;
      return true;
    }
    p.first_target += p.targets;
    p.first_drone += p.drones;
    p.first_message += p.messages;
    if (p.first_target >= targets && p.first_drone >= drones && p.first_message >= messages)
      return false;  // that was the last part
  }
}

std::size_t frame_report_parts(std::size_t targets, std::size_t drones) { return frame_report_parts(targets, drones, 0); }

std::size_t frame_report_parts(std::size_t targets, std::size_t drones, std::size_t messages) {
  // At most 128 tracks, drones and 16 messages: a few dozen parts, each planned in a loop
  // over the parts before it; no allocation.
  PartPlan plan;
  std::size_t parts = 1;
  while (plan_frame_report_part(targets, drones, messages, parts, plan)) ++parts;
  return parts;
}

namespace {
void write_upper(ByteWriter& w, const std::array<float, 9>& m) {
  for (int r = 0; r < 3; ++r)
    for (int c = r; c < 3; ++c) w.f32(m[std::size_t(3 * r + c)]);
}
void read_upper(ByteReader& r, std::array<float, 9>& m) {
  for (int i = 0; i < 3; ++i)
    for (int j = i; j < 3; ++j) m[std::size_t(3 * i + j)] = m[std::size_t(3 * j + i)] = r.f32();
}
}  // namespace

std::size_t encode_frame_report_part(std::span<std::uint8_t> out, std::uint32_t seq,
                                     const FrameReportHeader& frame,
                                     std::span<const TargetRecord> all, std::size_t part_index) {
  return encode_frame_report_part(out, seq, frame, all, {}, part_index);
}

std::size_t encode_frame_report_part(std::span<std::uint8_t> out, std::uint32_t seq,
                                     const FrameReportHeader& frame, std::span<const TargetRecord> all,
                                     std::span<const DroneRecord> drones, std::size_t part_index) {
  return encode_frame_report_part(out, seq, frame, all, drones, {}, part_index);
}

std::size_t encode_frame_report_part(std::span<std::uint8_t> out, std::uint32_t seq,
                                     const FrameReportHeader& frame, std::span<const TargetRecord> all,
                                     std::span<const DroneRecord> drones, std::span<const MessageRecord> messages,
                                     std::size_t part_index) {
  const std::size_t parts = frame_report_parts(all.size(), drones.size(), messages.size());
  PartPlan plan;
  if (parts > 255 || !plan_frame_report_part(all.size(), drones.size(), messages.size(), part_index, plan)) return 0;
  ByteWriter w(out);
  write_header(w, MessageType::kFrameReport, part_index + 1 < parts ? kFlagMoreParts : 0, seq);
  w.u16(static_cast<std::uint16_t>(kFrameReportBodyHeaderSize));
  w.u16(frame.camera_id);
  w.u8(static_cast<std::uint8_t>(part_index));
  w.u8(static_cast<std::uint8_t>(parts));
  w.u16(static_cast<std::uint16_t>(plan.targets));
  w.u16(static_cast<std::uint16_t>(kTargetRecordSize));
  w.u16(static_cast<std::uint16_t>(all.size()));
  w.u32(frame.flags);
  w.u64(frame.trigger_seq);
  w.i64(frame.t_trigger_mono_ns);
  w.i64(frame.t_trigger_real_ns);
  w.i64(frame.t_delivered_mono_ns);
  w.i64(frame.t_sent_real_ns);
  for (std::size_t i = plan.first_target; i < plan.first_target + plan.targets; ++i) {
    const TargetRecord& t = all[i];
    w.u32(t.track_id);
    w.i16(t.signal_id);
    w.i16(t.target_id);
    w.f32(t.confidence);
    w.f32(t.x);
    w.f32(t.y);
    for (float v : t.bearing_camera) w.f32(v);
    for (float v : t.bearing_body) w.f32(v);
    w.u16(t.peak);
    w.u16(t.flags);
    w.u32(t.age_frames);
  }
  if (plan.drones > 0) {
    w.u16(static_cast<std::uint16_t>(BlockType::kDrones));
    w.u16(static_cast<std::uint16_t>(kDronesBlockOverhead + plan.drones * kDroneRecordSize));
    w.u16(static_cast<std::uint16_t>(kDronesHeaderSize));
    w.u16(static_cast<std::uint16_t>(kDroneRecordSize));
    w.u16(static_cast<std::uint16_t>(plan.drones));
    w.u16(static_cast<std::uint16_t>(drones.size()));
    for (std::size_t i = plan.first_drone; i < plan.first_drone + plan.drones; ++i) {
      const DroneRecord& d = drones[i];
      w.i16(d.target_id);
      w.u16(d.flags);
      w.u16(d.leds);
      w.u8(d.led_count);
      w.u8(0);
      for (float v : d.position_camera) w.f32(v);
      for (float v : d.position_body) w.f32(v);
      write_upper(w, d.covariance_camera);
      write_upper(w, d.covariance_body);
      w.f32(d.heading_rad);
      w.f32(d.heading_sigma_rad);
    }
  }
  if (plan.messages > 0) {
    w.u16(static_cast<std::uint16_t>(BlockType::kMessages));
    w.u16(static_cast<std::uint16_t>(kMessagesBlockOverhead + plan.messages * kMessageRecordSize));
    w.u16(static_cast<std::uint16_t>(kMessagesHeaderSize));
    w.u16(static_cast<std::uint16_t>(kMessageRecordSize));
    w.u16(static_cast<std::uint16_t>(plan.messages));
    w.u16(static_cast<std::uint16_t>(messages.size()));
    w.u16(frame.messages_dropped);
    w.u16(0);
    for (std::size_t i = plan.first_message; i < plan.first_message + plan.messages; ++i) {
      const MessageRecord& m = messages[i];
      w.u8(static_cast<std::uint8_t>(m.framing));
      w.u8(m.flags);
      w.i16(m.target_id);
      w.u16(m.sender);
      w.u8(m.leds);
      w.u8(static_cast<std::uint8_t>(m.uvdar_kind));
      w.u32(m.track_id);
      w.f32(m.x);
      w.f32(m.y);
      w.u8(m.type);
      w.u8(m.length);
      w.u8(m.uvdar_enable);
      w.u8(m.uvdar_angle_code);
      w.u8(m.uvdar_value);
      w.u8(m.uvdar_azimuth);
      w.u8(m.uvdar_velocity);
      w.u8(0);
      for (std::uint8_t b : m.payload) w.u8(b);
    }
  }
  return finish(w);
}

ParseError parse_header(std::span<const std::uint8_t> in, Parsed& out) {
  if (in.size() > kMaxDatagram) return ParseError::kTooLarge;
  if (in.size() < kHeaderSize) return ParseError::kTooShort;
  ByteReader r(in);
  if (r.u32() != kMagic) return ParseError::kBadMagic;
  Header& h = out.header;
  h.major = r.u8();
  h.minor = r.u8();
  h.type = static_cast<MessageType>(r.u8());
  h.flags = r.u8();
  h.length = r.u16();
  h.header_length = r.u16();
  h.sequence = r.u32();
  if (h.major != kVersionMajor) return ParseError::kUnsupportedMajor;
  if (h.length != in.size()) return ParseError::kLengthMismatch;
  if (h.header_length < kHeaderSize || h.header_length > h.length) return ParseError::kBadBody;
  std::size_t body_end = h.length;
  out.trailer = {};
  if (h.flags & kFlagAuthenticated) {
    if (std::size_t(h.length - h.header_length) < kAuthTrailerSize) return ParseError::kBadBody;
    body_end = h.length - kAuthTrailerSize;
    out.trailer = in.subspan(body_end, kAuthTrailerSize);
  }
  out.body = in.subspan(h.header_length, body_end - h.header_length);
  return ParseError::kNone;
}

ParseError decode(const Parsed& p, Subscribe& m) {
  if (!expect(p, MessageType::kSubscribe, kSubscribeBodySize)) return ParseError::kBadBody;
  ByteReader r(p.body);
  m.client_nonce = r.u64();
  m.lease_ms = r.u32();
  return r.ok() ? ParseError::kNone : ParseError::kBadBody;
}
ParseError decode(const Parsed& p, Challenge& m) {
  if (!expect(p, MessageType::kChallenge, 20)) return ParseError::kBadBody;
  ByteReader r(p.body);
  m.client_nonce = r.u64();
  m.cookie = r.u64();
  m.cookie_lifetime_ms = r.u32();
  return r.ok() ? ParseError::kNone : ParseError::kBadBody;
}
ParseError decode(const Parsed& p, Confirm& m) {
  if (!expect(p, MessageType::kConfirm, 20)) return ParseError::kBadBody;
  ByteReader r(p.body);
  m.client_nonce = r.u64();
  m.cookie = r.u64();
  m.lease_ms = r.u32();
  return r.ok() ? ParseError::kNone : ParseError::kBadBody;
}
ParseError decode(const Parsed& p, Subscribed& m) {
  if (!expect(p, MessageType::kSubscribed, 16)) return ParseError::kBadBody;
  ByteReader r(p.body);
  m.client_nonce = r.u64();
  m.lease_ms = r.u32();
  m.subscribers = r.u16();
  m.max_subscribers = r.u16();
  if (!r.ok()) return ParseError::kBadBody;
  m.session = r.remaining() >= 8 ? r.u64() : 0;  // 1.2
  return r.ok() ? ParseError::kNone : ParseError::kBadBody;
}
ParseError decode(const Parsed& p, Refused& m) {
  if (!expect(p, MessageType::kRefused, 12)) return ParseError::kBadBody;
  ByteReader r(p.body);
  m.client_nonce = r.u64();
  m.reason = static_cast<RefuseReason>(r.u16());
  m.max_subscribers = r.u16();
  return r.ok() ? ParseError::kNone : ParseError::kBadBody;
}
ParseError decode(const Parsed& p, Unsubscribe& m) {
  if (!expect(p, MessageType::kUnsubscribe, 16)) return ParseError::kBadBody;
  ByteReader r(p.body);
  m.client_nonce = r.u64();
  m.cookie = r.u64();
  return r.ok() ? ParseError::kNone : ParseError::kBadBody;
}
ParseError decode(const Parsed& p, EndOfStream& m) {
  if (!expect(p, MessageType::kEndOfStream, kEndOfStreamBodySize)) return ParseError::kBadBody;
  ByteReader r(p.body);
  m.camera_id = r.u16();
  r.skip(6);
  m.last_seq = r.u64();
  m.frames = r.u64();
  return r.ok() ? ParseError::kNone : ParseError::kBadBody;
}

namespace {

// The drones block's body (after its 4-byte block header).
ParseError decode_drones(ByteReader r, FrameReportHeader& h, std::span<DroneRecord> out) {
  const std::size_t header_size = r.u16();
  const std::size_t record_size = r.u16();
  const std::size_t count = r.u16();
  const std::size_t total = r.u16();
  if (!r.ok() || header_size < kDronesHeaderSize || record_size < kDroneRecordSize || count > total ||
      count > out.size())
    return ParseError::kBadBody;
  r.seek(header_size);
  if (r.remaining() < count * record_size) return ParseError::kBadBody;
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t start = r.pos();
    DroneRecord& d = out[i];
    d.target_id = r.i16();
    d.flags = r.u16();
    d.leds = r.u16();
    d.led_count = r.u8();
    r.skip(1);
    for (float& v : d.position_camera) v = r.f32();
    for (float& v : d.position_body) v = r.f32();
    read_upper(r, d.covariance_camera);
    read_upper(r, d.covariance_body);
    d.heading_rad = r.f32();
    d.heading_sigma_rad = r.f32();
    r.seek(start + record_size);
  }
  if (!r.ok()) return ParseError::kBadBody;
  h.drones_in_part = std::uint16_t(count);
  h.total_drones = std::uint16_t(total);
  return ParseError::kNone;
}

// The messages block's body (after its 4-byte block header).
ParseError decode_messages(ByteReader r, FrameReportHeader& h, std::span<MessageRecord> out) {
  const std::size_t header_size = r.u16();
  const std::size_t record_size = r.u16();
  const std::size_t count = r.u16();
  const std::size_t total = r.u16();
  const std::uint16_t dropped = r.u16();
  if (!r.ok() || header_size < kMessagesHeaderSize || record_size < kMessageRecordSize || count > total ||
      count > out.size())
    return ParseError::kBadBody;
  r.seek(header_size);
  if (r.remaining() < count * record_size) return ParseError::kBadBody;
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t start = r.pos();
    MessageRecord& m = out[i];
    m.framing = static_cast<MessageFraming>(r.u8());
    m.flags = r.u8();
    m.target_id = r.i16();
    m.sender = r.u16();
    m.leds = r.u8();
    m.uvdar_kind = static_cast<UvdarFrameKind>(r.u8());
    m.track_id = r.u32();
    m.x = r.f32();
    m.y = r.f32();
    m.type = r.u8();
    m.length = r.u8();
    m.uvdar_enable = r.u8();
    m.uvdar_angle_code = r.u8();
    m.uvdar_value = r.u8();
    m.uvdar_azimuth = r.u8();
    m.uvdar_velocity = r.u8();
    r.skip(1);
    for (std::uint8_t& b : m.payload) b = r.u8();
    if (m.length > m.payload.size()) return ParseError::kBadBody;
    r.seek(start + record_size);
  }
  if (!r.ok()) return ParseError::kBadBody;
  h.messages_in_part = std::uint16_t(count);
  h.total_messages = std::uint16_t(total);
  h.messages_dropped = dropped;
  return ParseError::kNone;
}

ParseError decode_report(const Parsed& p, FrameReportHeader& h, std::span<TargetRecord> targets_out,
                         std::span<DroneRecord>* drones_out, std::span<MessageRecord>* messages_out) {
  if (!expect(p, MessageType::kFrameReport, kFrameReportBodyHeaderSize)) return ParseError::kBadBody;
  ByteReader r(p.body);
  const std::size_t body_header = r.u16();
  h.camera_id = r.u16();
  h.part_index = r.u8();
  h.part_count = r.u8();
  h.targets_in_part = r.u16();
  const std::size_t record_size = r.u16();
  h.total_targets = r.u16();
  h.flags = r.u32();
  h.trigger_seq = r.u64();
  h.t_trigger_mono_ns = r.i64();
  h.t_trigger_real_ns = r.i64();
  h.t_delivered_mono_ns = r.i64();
  h.t_sent_real_ns = r.i64();
  h.drones_in_part = h.total_drones = 0;
  h.messages_in_part = h.total_messages = h.messages_dropped = 0;
  if (!r.ok() || body_header < kFrameReportBodyHeaderSize || record_size < kTargetRecordSize)
    return ParseError::kBadBody;
  if (h.part_count == 0 || h.part_index >= h.part_count || h.targets_in_part > h.total_targets)
    return ParseError::kBadBody;
  if (h.targets_in_part > targets_out.size()) return ParseError::kBadBody;
  r.seek(body_header);
  if (r.remaining() < std::size_t(h.targets_in_part) * record_size) return ParseError::kBadBody;
  for (std::size_t i = 0; i < h.targets_in_part; ++i) {
    const std::size_t start = r.pos();
    TargetRecord& t = targets_out[i];
    t.track_id = r.u32();
    t.signal_id = r.i16();
    t.target_id = r.i16();
    t.confidence = r.f32();
    t.x = r.f32();
    t.y = r.f32();
    for (float& v : t.bearing_camera) v = r.f32();
    for (float& v : t.bearing_body) v = r.f32();
    t.peak = r.u16();
    t.flags = r.u16();
    t.age_frames = r.u32();
    r.seek(start + record_size);
  }
  if (!r.ok()) return ParseError::kBadBody;
  // A 1.2 reader skips whatever follows the records; so does a 1.3 reader of a 1.2 sender,
  // since before 1.3 nothing defined those bytes.
  if (!drones_out || p.header.minor < 3) return ParseError::kNone;
  bool have_drones = false, have_messages = false;
  while (r.remaining() > 0) {
    const std::size_t start = r.pos();
    if (r.remaining() < kBlockHeaderSize) {  // no room for a block: zero padding, or malformed
      for (std::size_t i = start; i < p.body.size(); ++i)
        if (p.body[i] != 0) return ParseError::kBadBody;
      break;
    }
    const std::uint16_t type = r.u16();
    const std::size_t size = r.u16();
    if (type == kBlockPadding) break;  // the rest of the body is padding (as zeros before 1.3)
    if (size < kBlockHeaderSize || size > r.remaining() + kBlockHeaderSize) return ParseError::kBadBody;
    if (type == std::uint16_t(BlockType::kDrones)) {
      if (have_drones) return ParseError::kBadBody;  // one per part
      have_drones = true;
      const ParseError e = decode_drones(ByteReader(p.body.subspan(start + kBlockHeaderSize, size - kBlockHeaderSize)),
                                         h, *drones_out);
      if (e != ParseError::kNone) return e;
    } else if (type == std::uint16_t(BlockType::kMessages) && messages_out && p.header.minor >= 4) {
      if (have_messages) return ParseError::kBadBody;  // one per part
      have_messages = true;
      const ParseError e = decode_messages(
          ByteReader(p.body.subspan(start + kBlockHeaderSize, size - kBlockHeaderSize)), h, *messages_out);
      if (e != ParseError::kNone) return e;
    }
    r.seek(start + size);
  }
  return r.ok() ? ParseError::kNone : ParseError::kBadBody;
}

}  // namespace

ParseError decode_frame_report(const Parsed& p, FrameReportHeader& h, std::span<TargetRecord> targets_out) {
  return decode_report(p, h, targets_out, nullptr, nullptr);
}

ParseError decode_frame_report(const Parsed& p, FrameReportHeader& h, std::span<TargetRecord> targets_out,
                               std::span<DroneRecord> drones_out) {
  return decode_report(p, h, targets_out, &drones_out, nullptr);
}

ParseError decode_frame_report(const Parsed& p, FrameReportHeader& h, std::span<TargetRecord> targets_out,
                               std::span<DroneRecord> drones_out, std::span<MessageRecord> messages_out) {
  return decode_report(p, h, targets_out, &drones_out, &messages_out);
}

ParseError decode_status(const Parsed& p, StatusHeader& h, std::span<CameraStatus> cameras_out) {
  if (!expect(p, MessageType::kStatus, kStatusBodyHeaderSizeV11)) return ParseError::kBadBody;
  ByteReader r(p.body);
  const std::size_t body_header = r.u16();
  h.camera_count = r.u16();
  const std::size_t record_size = r.u16();
  h.subscribers = r.u16();
  h.max_subscribers = r.u16();
  r.skip(2);
  h.uptime_s = r.u32();
  h.malformed_datagrams = r.u64();
  if (!r.ok() || body_header < kStatusBodyHeaderSizeV11 || record_size < kCameraStatusRecordSizeV10)
    return ParseError::kBadBody;
  h.auth_rejects = body_header >= kStatusBodyHeaderSize ? r.u64() : 0;  // 1.2
  if (h.camera_count > cameras_out.size()) return ParseError::kBadBody;
  r.seek(body_header);
  if (r.remaining() < std::size_t(h.camera_count) * record_size) return ParseError::kBadBody;
  for (std::size_t i = 0; i < h.camera_count; ++i) {
    const std::size_t start = r.pos();
    CameraStatus& c = cameras_out[i];
    c.camera_id = r.u16();
    c.state = static_cast<CameraState>(r.u8());
    r.skip(1);
    c.frame_rate_hz = r.f32();
    c.frames = r.u64();
    c.triggers = r.u64();
    c.missed_triggers = r.u64();
    c.drops_capture = r.u64();
    c.drops_detect = r.u64();
    c.drops_report = r.u64();
    c.bad_frames = r.u64();
    c.points_truncated = r.u64();
    c.active_tracks = r.u32();
    if (record_size >= kCameraStatusRecordSize) {  // 1.1 fields
      c.reopens = r.u32();
      c.usb_resets = r.u32();
      r.skip(4);
      c.frames_without_edge = r.u64();
      c.edges_without_frame = r.u64();
    } else {
      c.reopens = c.usb_resets = 0;
      c.frames_without_edge = c.edges_without_frame = 0;
    }
    r.seek(start + record_size);
  }
  return r.ok() ? ParseError::kNone : ParseError::kBadBody;
}

}  // namespace uvdar::protocol
