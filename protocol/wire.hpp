#pragma once
// UVDAR receiver UDP protocol, version 1. Every datagram starts with the 16-byte header;
// all integers are little-endian; floats are IEEE-754 binary32. docs/protocol.md is the
// byte-by-byte reference and must change together with this file.
//
// Compatibility rules: a minor version only appends fields (to the header, to a message's
// body header, or to a record); every such block carries its own size, so a receiver skips
// what it does not know. A different major version is refused.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

namespace uvdar::protocol {

inline constexpr std::uint32_t kMagic = 0x52445655;  // bytes 'U' 'V' 'D' 'R' on the wire
inline constexpr std::uint8_t kVersionMajor = 1;
// 1.1: camera status records grew to 104 bytes. 1.2: authentication trailer (auth.hpp),
// Subscribed carries the stream session, Status counts authentication rejects. 1.3: frame
// reports may end with blocks (a drones block: each neighbour's position and heading).
// 1.4: a messages block (the UVDAR-COM and our framing's data frames decoded in the frame).
inline constexpr std::uint8_t kVersionMinor = 4;
inline constexpr std::size_t kMaxDatagram = 1200;  // never exceeded: fits any IPv6 path MTU
inline constexpr std::size_t kHeaderSize = 16;
inline constexpr std::uint16_t kDefaultPort = 24900;

enum class MessageType : std::uint8_t {
  kSubscribe = 1,    // client -> daemon: please stream to my source address
  kChallenge = 2,    // daemon -> client: echo this cookie to prove you own that address
  kConfirm = 3,      // client -> daemon: the echoed cookie (also renews a lease)
  kSubscribed = 4,   // daemon -> client: lease granted or renewed
  kRefused = 5,      // daemon -> client: no (table full, bad cookie, wrong version)
  kUnsubscribe = 6,  // client -> daemon: stop now
  kFrameReport = 16, // daemon -> subscribers: one camera frame's targets (may span parts)
  kStatus = 17,      // daemon -> subscribers: about once a second
  kEndOfStream = 18, // daemon -> subscribers: a replay ended; the daemon exits after it
};

std::string_view to_string(MessageType t);

// Header flags.
inline constexpr std::uint8_t kFlagMoreParts = 0x01;      // a later part of this frame follows
inline constexpr std::uint8_t kFlagAuthenticated = 0x02;  // 1.2: ends with the auth trailer
// The authentication trailer (auth.hpp): key id (4), session (8), tag (32). Every encoder
// leaves room for it, so that any datagram can be sealed without exceeding kMaxDatagram.
inline constexpr std::size_t kAuthTrailerSize = 44;

struct Header {
  std::uint8_t major = kVersionMajor;
  std::uint8_t minor = kVersionMinor;
  MessageType type = MessageType::kStatus;
  std::uint8_t flags = 0;
  std::uint16_t length = 0;         // whole datagram, header included
  std::uint16_t header_length = kHeaderSize;
  std::uint32_t sequence = 0;       // per-subscriber datagram counter: gaps = loss
};

enum class ParseError : std::uint8_t {
  kNone,
  kTooShort,
  kBadMagic,
  kUnsupportedMajor,
  kLengthMismatch,
  kTooLarge,
  kBadBody,
  kUnexpectedType,
};
std::string_view to_string(ParseError e);

// ---- Subscription messages -------------------------------------------------------------

// The Subscribe body is padded so that a Subscribe is never smaller than the Challenge it
// causes: a spoofed source address gains no amplification.
inline constexpr std::size_t kSubscribeBodySize = 32;

struct Subscribe {
  std::uint64_t client_nonce = 0;   // chosen by the client, echoed in every reply
  std::uint32_t lease_ms = 0;       // requested lease; 0 = daemon default
};
struct Challenge {
  std::uint64_t client_nonce = 0;
  std::uint64_t cookie = 0;         // keyed hash of the client's address and a time bucket
  std::uint32_t cookie_lifetime_ms = 0;
};
struct Confirm {
  std::uint64_t client_nonce = 0;
  std::uint64_t cookie = 0;
  std::uint32_t lease_ms = 0;
};
struct Subscribed {
  std::uint64_t client_nonce = 0;
  std::uint32_t lease_ms = 0;       // granted; renew (Confirm again) before it runs out
  std::uint16_t subscribers = 0;
  std::uint16_t max_subscribers = 0;
  // Since 1.2: the session the daemon's stream to this subscriber is sealed with (0 when
  // the daemon does not authenticate; a 1.1 sender leaves it 0).
  std::uint64_t session = 0;
};
inline constexpr std::size_t kSubscribedBodySize = 24;  // 16 in 1.0 and 1.1
// kAuthRequired (1.2): the request had no valid tag for the daemon's key. Sent without a
// trailer (a keyless 1.1 client reads it) and never larger than the request.
enum class RefuseReason : std::uint16_t { kFull = 1, kBadCookie = 2, kUnsupportedVersion = 3, kAuthRequired = 4 };
struct Refused {
  std::uint64_t client_nonce = 0;
  RefuseReason reason = RefuseReason::kFull;
  std::uint16_t max_subscribers = 0;
};
struct Unsubscribe {
  std::uint64_t client_nonce = 0;
  std::uint64_t cookie = 0;
};

// ---- Reports ---------------------------------------------------------------------------

inline constexpr std::int16_t kUnknownId = -1;

// Frame flags.
inline constexpr std::uint32_t kFrameGapBefore = 0x1;  // trigger seq skipped before this one

struct FrameReportHeader {
  std::uint16_t camera_id = 0;
  std::uint8_t part_index = 0;
  std::uint8_t part_count = 1;
  std::uint16_t targets_in_part = 0;
  std::uint16_t total_targets = 0;
  std::uint32_t flags = 0;
  std::uint64_t trigger_seq = 0;
  std::int64_t t_trigger_mono_ns = 0;   // CLOCK_MONOTONIC of the trigger edge
  std::int64_t t_trigger_real_ns = 0;   // CLOCK_REALTIME of the trigger edge
  std::int64_t t_delivered_mono_ns = 0; // CLOCK_MONOTONIC when the frame reached the pipeline
  std::int64_t t_sent_real_ns = 0;      // CLOCK_REALTIME when this datagram was encoded
  // Filled by the decoder from the drones block (1.3; 0 without one); the encoder counts
  // them itself.
  std::uint16_t drones_in_part = 0;
  std::uint16_t total_drones = 0;
  // Filled by the decoder from the messages block (1.4; 0 without one).
  std::uint16_t messages_in_part = 0;
  std::uint16_t total_messages = 0;
  std::uint16_t messages_dropped = 0;  // decoded in this frame beyond the daemon's per-frame cap
};
inline constexpr std::size_t kFrameReportBodyHeaderSize = 56;

// Target flags.
inline constexpr std::uint16_t kTargetPredicted = 0x1;  // not detected this frame: predicted

struct TargetRecord {
  std::uint32_t track_id = 0;
  std::int16_t signal_id = kUnknownId;
  std::int16_t target_id = kUnknownId;
  float confidence = 0;                 // 0..1: margin of the best code over the runner-up
  float x = 0, y = 0;                   // sub-pixel image position (pixels, origin top-left)
  std::array<float, 3> bearing_camera{};  // unit vector, optical frame (x right, y down, z fwd)
  std::array<float, 3> bearing_body{};    // unit vector, body frame (from the extrinsics)
  std::uint16_t peak = 0;               // peak intensity (sensor units)
  std::uint16_t flags = 0;
  std::uint32_t age_frames = 0;         // frames since the track was born
};
inline constexpr std::size_t kTargetRecordSize = 52;
inline constexpr std::size_t kTargetsPerDatagram =
    (kMaxDatagram - kHeaderSize - kFrameReportBodyHeaderSize - kAuthTrailerSize) / kTargetRecordSize;
// What a receiver must hold: an unsealed datagram (a 1.0/1.1 sender, or a 1.2 one without a
// key) has no trailer, and a 1.1 daemon filled it with 21 records.
inline constexpr std::size_t kMaxTargetsInReceivedPart =
    (kMaxDatagram - kHeaderSize - kFrameReportBodyHeaderSize) / kTargetRecordSize;

// 1.3: blocks after a frame report's target records, each {u16 type, u16 size (the whole
// block, these 4 bytes included)}. A reader skips types it does not know; a block that
// does not fit the body makes the datagram malformed. Type 0 is padding: the blocks end
// there (a body padded with zeros reads as before 1.3), and so do 1-3 zero bytes.
inline constexpr std::size_t kBlockHeaderSize = 4;
inline constexpr std::uint16_t kBlockPadding = 0;
enum class BlockType : std::uint16_t { kDrones = 1, kMessages = 2 };

// The drones block (type 1): after the block header, u16 drone_header_size (8), u16
// drone_record_size (88), u16 drones_in_part, u16 total_drones, then the records.
inline constexpr std::size_t kDronesHeaderSize = 8;
inline constexpr std::size_t kDronesBlockOverhead = kBlockHeaderSize + kDronesHeaderSize;

// Drone flags.
inline constexpr std::uint16_t kDroneHeadingKnown = 0x1;  // heading_rad is meaningful
inline constexpr std::uint16_t kDroneMeasured = 0x2;      // this camera's frame updated the estimate
inline constexpr std::uint16_t kDroneSingleLed = 0x4;     // that update was one LED: range from brightness

// One neighbour's filtered position (docs/pose.md), as seen by the reporting camera.
struct DroneRecord {
  std::int16_t target_id = kUnknownId;
  std::uint16_t flags = 0;
  std::uint16_t leds = 0;                     // bit k: local LED id k took part this frame
  std::uint8_t led_count = 0;                 // image points used this frame
  std::array<float, 3> position_camera{};     // m, camera optical frame (x right, y down, z fwd)
  std::array<float, 3> position_body{};       // m, body frame (x fwd, y left, z up)
  std::array<float, 9> covariance_camera{};   // m^2, row-major (symmetric; 6 values on the wire)
  std::array<float, 9> covariance_body{};
  float heading_rad = 0;        // the target's nose relative to ours, about up, (-pi, pi]
  float heading_sigma_rad = 0;  // 1 sigma
};
inline constexpr std::size_t kDroneRecordSize = 88;
// A part's room for records and blocks, sealed (what every encoder leaves room for).
inline constexpr std::size_t kFrameReportPartRoom =
    kMaxDatagram - kHeaderSize - kFrameReportBodyHeaderSize - kAuthTrailerSize;
inline constexpr std::size_t kDronesPerDatagram = (kFrameReportPartRoom - kDronesBlockOverhead) / kDroneRecordSize;
// What a receiver must hold: a part of drones only, unsealed.
inline constexpr std::size_t kMaxDronesInReceivedPart =
    (kMaxDatagram - kHeaderSize - kFrameReportBodyHeaderSize - kDronesBlockOverhead) / kDroneRecordSize;

// 1.4: the messages block (type 2): after the block header, u16 messages_header_size (8),
// u16 message_record_size (36), u16 messages_in_part, u16 total_messages, u16
// messages_dropped, u16 reserved, then the records (docs/protocol.md, docs/com.md).
inline constexpr std::size_t kMessagesHeaderSize = 12;
inline constexpr std::size_t kMessagesBlockOverhead = kBlockHeaderSize + kMessagesHeaderSize;

enum class MessageFraming : std::uint8_t { kUvdar = 0, kOurs = 1 };
// UVDAR's frame kinds (from the frame's length on air).
enum class UvdarFrameKind : std::uint8_t { kStatus = 0, kOnePayload = 1, kTwoPayloads = 2 };

// Message flags.
inline constexpr std::uint8_t kMessageCrcChecked = 0x1;     // ours: the frame's CRC-16 passed
inline constexpr std::uint8_t kMessageParityChecked = 0x2;  // UVDAR's: only its odd parity passed

// One data frame decoded in this frame of this camera.
struct MessageRecord {
  MessageFraming framing = MessageFraming::kUvdar;
  std::uint8_t flags = 0;
  std::int16_t target_id = kUnknownId;  // from the LEDs' IDs (ours); UVDAR's talking drone has none
  std::uint16_t sender = 0;             // UVDAR: uav_id mod 4 (2 bits on air); ours: the 16-bit id
  std::uint8_t leds = 0;                // tracks (LEDs) whose samples were combined
  UvdarFrameKind uvdar_kind = UvdarFrameKind::kStatus;  // UVDAR's only
  std::uint32_t track_id = 0;           // one track that carried it
  float x = 0, y = 0;                   // mean image position of those tracks (pixels)
  std::uint8_t type = 0;                // ours: the 4-bit type; UVDAR one payload: the 2-bit msg_type
  std::uint8_t length = 0;              // ours: payload bytes (0-8); UVDAR: 0
  // UVDAR's fields (0 in ours): status: enable, angle_code (4 bits, 22.5 deg sectors);
  // one payload: value (4 bits); two payloads: azimuth, velocity (4 bits each).
  std::uint8_t uvdar_enable = 0, uvdar_angle_code = 0, uvdar_value = 0, uvdar_azimuth = 0, uvdar_velocity = 0;
  std::array<std::uint8_t, 8> payload{};  // ours: payload[0 .. length)
  friend bool operator==(const MessageRecord&, const MessageRecord&) = default;
};
inline constexpr std::size_t kMessageRecordSize = 36;
inline constexpr std::size_t kMaxMessagesInReceivedPart =
    (kMaxDatagram - kHeaderSize - kFrameReportBodyHeaderSize - kMessagesBlockOverhead) / kMessageRecordSize;

enum class CameraState : std::uint8_t { kStopped = 0, kStarting = 1, kStreaming = 2, kError = 3, kEnded = 4 };
std::string_view to_string(CameraState s);

struct CameraStatus {
  std::uint16_t camera_id = 0;
  CameraState state = CameraState::kStopped;
  float frame_rate_hz = 0;
  std::uint64_t frames = 0;            // frames that reached the pipeline
  std::uint64_t triggers = 0;          // clock edges seen
  std::uint64_t missed_triggers = 0;   // gaps in the trigger sequence
  std::uint64_t drops_capture = 0;     // capture -> detector ring full
  std::uint64_t drops_detect = 0;      // detector -> tracker ring full
  std::uint64_t drops_report = 0;      // tracker -> network ring full
  std::uint64_t bad_frames = 0;        // incomplete / lost buffers, turned into gaps
  std::uint64_t points_truncated = 0;  // detections beyond the per-frame cap (weakest dropped)
  std::uint32_t active_tracks = 0;
  // Since 1.1 (a 1.0 sender leaves them 0):
  std::uint32_t reopens = 0;              // the camera was lost and opened again
  std::uint32_t usb_resets = 0;           // USB resets on the way back
  std::uint64_t frames_without_edge = 0;  // hardware trigger: frames no clock edge explains
  std::uint64_t edges_without_frame = 0;  // hardware trigger: edges whose frame never came
};
inline constexpr std::size_t kCameraStatusRecordSize = 104;
inline constexpr std::size_t kCameraStatusRecordSizeV10 = 80;

struct StatusHeader {
  std::uint16_t camera_count = 0;
  std::uint16_t subscribers = 0;
  std::uint16_t max_subscribers = 0;
  std::uint32_t uptime_s = 0;
  std::uint64_t malformed_datagrams = 0;
  // Since 1.2 (a 1.1 sender leaves it 0): requests dropped for a missing or bad tag or as
  // replays.
  std::uint64_t auth_rejects = 0;
};
inline constexpr std::size_t kStatusBodyHeaderSize = 32;  // 24 in 1.0 and 1.1
inline constexpr std::size_t kStatusBodyHeaderSizeV11 = 24;
inline constexpr std::size_t kCamerasPerStatus =
    (kMaxDatagram - kHeaderSize - kStatusBodyHeaderSize - kAuthTrailerSize) / kCameraStatusRecordSize;

struct EndOfStream {
  std::uint16_t camera_id = 0;
  std::uint64_t last_seq = 0;
  std::uint64_t frames = 0;
};
inline constexpr std::size_t kEndOfStreamBodySize = 24;

// ---- Encoding (no allocation: callers pass a kMaxDatagram buffer) ------------------------

using Datagram = std::array<std::uint8_t, kMaxDatagram>;

// Each returns the datagram length, or 0 if it does not fit `out`.
std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const Subscribe& m);
std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const Challenge& m);
std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const Confirm& m);
std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const Subscribed& m);
std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const Refused& m);
std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const Unsubscribe& m);
std::size_t encode(std::span<std::uint8_t> out, std::uint32_t seq, const EndOfStream& m);
std::size_t encode_status(std::span<std::uint8_t> out, std::uint32_t seq, const StatusHeader& h,
                          std::span<const CameraStatus> cameras);

// Number of datagrams a frame with `targets` targets (and `drones` drones) needs (at least
// 1, even for none). Parts fill with target records first (kTargetsPerDatagram each); the
// drones go into the room the records leave, and into parts of drones alone after them.
std::size_t frame_report_parts(std::size_t targets, std::size_t drones = 0);
// Which records part `part_index` carries; false if there is no such part.
struct PartPlan {
  std::size_t first_target = 0, targets = 0, first_drone = 0, drones = 0, first_message = 0, messages = 0;
};
bool plan_frame_report_part(std::size_t targets, std::size_t drones, std::size_t part_index, PartPlan& out);
// 1.4: and messages, which go into the room targets and drones leave, then into parts of
// their own after the last part of drones.
bool plan_frame_report_part(std::size_t targets, std::size_t drones, std::size_t messages,
                            std::size_t part_index, PartPlan& out);
std::size_t frame_report_parts(std::size_t targets, std::size_t drones, std::size_t messages);
// Encodes part `part_index` of a frame report; `all_targets` and `all_drones` are the whole
// frame's lists.
std::size_t encode_frame_report_part(std::span<std::uint8_t> out, std::uint32_t seq,
                                     const FrameReportHeader& frame,
                                     std::span<const TargetRecord> all_targets,
                                     std::size_t part_index);
std::size_t encode_frame_report_part(std::span<std::uint8_t> out, std::uint32_t seq,
                                     const FrameReportHeader& frame,
                                     std::span<const TargetRecord> all_targets,
                                     std::span<const DroneRecord> all_drones, std::size_t part_index);
// 1.4: with the frame's messages too (frame.messages_dropped goes into every messages block).
std::size_t encode_frame_report_part(std::span<std::uint8_t> out, std::uint32_t seq,
                                     const FrameReportHeader& frame,
                                     std::span<const TargetRecord> all_targets,
                                     std::span<const DroneRecord> all_drones,
                                     std::span<const MessageRecord> all_messages, std::size_t part_index);

// Rewrites the sequence number of an encoded datagram (one encoding, many subscribers).
void patch_sequence(std::span<std::uint8_t> datagram, std::uint32_t seq);

// ---- Decoding (never reads outside `in`; unknown appended fields are skipped) -----------

struct Parsed {
  Header header;
  std::span<const std::uint8_t> body;     // from header_length to the trailer (or length)
  std::span<const std::uint8_t> trailer;  // the auth trailer (kFlagAuthenticated), else empty
};
ParseError parse_header(std::span<const std::uint8_t> in, Parsed& out);

ParseError decode(const Parsed& p, Subscribe& m);
ParseError decode(const Parsed& p, Challenge& m);
ParseError decode(const Parsed& p, Confirm& m);
ParseError decode(const Parsed& p, Subscribed& m);
ParseError decode(const Parsed& p, Refused& m);
ParseError decode(const Parsed& p, Unsubscribe& m);
ParseError decode(const Parsed& p, EndOfStream& m);
// Fills targets_out[0 .. h.targets_in_part); kBadBody if it holds fewer than that. This
// one reads no blocks (as a 1.2 reader: h.drones_in_part stays 0).
ParseError decode_frame_report(const Parsed& p, FrameReportHeader& h,
                               std::span<TargetRecord> targets_out);
// And the blocks (1.3): drones_out[0 .. h.drones_in_part). kBadBody if a block does not fit
// the body (size below 4 or past its end, 1-3 non-zero bytes after the last block), if the
// drones block is shorter than its records or holds more than drones_out. Unknown block
// types are skipped.
ParseError decode_frame_report(const Parsed& p, FrameReportHeader& h, std::span<TargetRecord> targets_out,
                               std::span<DroneRecord> drones_out);
// And the messages block (1.4): messages_out[0 .. h.messages_in_part), with the same rules
// (a second messages block in a part, or one shorter than its records, is kBadBody). The
// overload above skips a messages block as an unknown one, as a 1.3 reader does.
ParseError decode_frame_report(const Parsed& p, FrameReportHeader& h, std::span<TargetRecord> targets_out,
                               std::span<DroneRecord> drones_out, std::span<MessageRecord> messages_out);
ParseError decode_status(const Parsed& p, StatusHeader& h, std::span<CameraStatus> cameras_out);

}  // namespace uvdar::protocol
