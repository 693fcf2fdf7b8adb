"""The UDP wire format v1 of uvdar-rx, byte for byte as docs/protocol.md describes it.

Every integer is little-endian, every float IEEE-754 binary32. A minor version only appends
fields to a block (the header, a body header, a record) and each block carries its own size,
so the decoders below read the fields they know and skip the rest: a datagram is never
rejected for being longer than expected. Anything else that does not add up raises
MalformedDatagram, which the client counts and drops.

A sealed datagram (1.2, header flag bit 1) ends with the 44-byte authentication trailer:
parse_header() cuts it off the body and hands it over in Header.trailer; uvdar.auth checks it.

Since 1.3 a frame report's target records may be followed by blocks ({u16 type, u16 size});
the drones block (type 1) carries each neighbour's position. Unknown block types are skipped;
a block that does not fit the body is malformed. Since 1.4 the messages block (type 2)
carries the data frames the LEDs sent (UVDAR-COM's and ours, docs/com.md).
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass, field
from typing import List, Sequence, Tuple, Union

MAGIC = 0x52445655  # the bytes 'U' 'V' 'D' 'R'
VERSION_MAJOR = 1
VERSION_MINOR = 4  # the newest minor this package knows; newer minors decode too
MAX_DATAGRAM = 1200
HEADER_SIZE = 16
DEFAULT_PORT = 24900

FLAG_MORE_PARTS = 0x01  # header flags: a later part of this frame follows
FLAG_AUTHENTICATED = 0x02  # header flags (1.2): the datagram ends with the authentication trailer
AUTH_TRAILER_SIZE = 44  # key id (4), session (8), tag (32)
FRAME_GAP_BEFORE = 0x1  # frame flags: trigger sequence numbers were skipped before this frame
TARGET_PREDICTED = 0x1  # target flags: not detected in this frame, position predicted
UNKNOWN_ID = -1

SUBSCRIBE_BODY_SIZE = 32
FRAME_REPORT_BODY_HEADER_SIZE = 56
TARGET_RECORD_SIZE = 52
# Every encoder leaves room for the trailer (1.2): 20 targets a part (21 before 1.2).
TARGETS_PER_DATAGRAM = (MAX_DATAGRAM - HEADER_SIZE - FRAME_REPORT_BODY_HEADER_SIZE - AUTH_TRAILER_SIZE) \
    // TARGET_RECORD_SIZE
# 1.3: blocks after the target records; the drones block (docs/protocol.md "Drones block").
BLOCK_HEADER_SIZE = 4
BLOCK_PADDING = 0  # type 0: the blocks end, the rest of the body is padding
BLOCK_DRONES = 1
DRONES_HEADER_SIZE = 8
DRONES_BLOCK_OVERHEAD = BLOCK_HEADER_SIZE + DRONES_HEADER_SIZE
DRONE_RECORD_SIZE = 88
DRONE_HEADING_KNOWN = 0x1  # drone flags: the heading is meaningful
DRONE_MEASURED = 0x2  # this camera's frame updated the estimate
DRONE_SINGLE_LED = 0x4  # that update was one LED: range from its brightness
# 1.4: the messages block (docs/protocol.md "Messages block").
BLOCK_MESSAGES = 2
MESSAGES_HEADER_SIZE = 12
MESSAGES_BLOCK_OVERHEAD = BLOCK_HEADER_SIZE + MESSAGES_HEADER_SIZE
MESSAGE_RECORD_SIZE = 36
MESSAGE_CRC_CHECKED = 0x1  # message flags: our framing, its CRC-16 passed
MESSAGE_PARITY_CHECKED = 0x2  # UVDAR's framing: only its odd parity passed
FRAMING_UVDAR = 0
FRAMING_OURS = 1
UVDAR_STATUS = 0  # UVDAR's frame kinds
UVDAR_ONE_PAYLOAD = 1
UVDAR_TWO_PAYLOADS = 2
FRAME_REPORT_PART_ROOM = MAX_DATAGRAM - HEADER_SIZE - FRAME_REPORT_BODY_HEADER_SIZE - AUTH_TRAILER_SIZE
DRONES_PER_DATAGRAM = (FRAME_REPORT_PART_ROOM - DRONES_BLOCK_OVERHEAD) // DRONE_RECORD_SIZE
SUBSCRIBED_BODY_SIZE = 24  # 16 in 1.0 and 1.1
SUBSCRIBED_BODY_SIZE_V11 = 16
STATUS_BODY_HEADER_SIZE = 32  # 24 in 1.0 and 1.1
STATUS_BODY_HEADER_SIZE_V11 = 24
CAMERA_STATUS_RECORD_SIZE = 104
CAMERA_STATUS_RECORD_SIZE_V10 = 80
CAMERAS_PER_STATUS = (MAX_DATAGRAM - HEADER_SIZE - STATUS_BODY_HEADER_SIZE - AUTH_TRAILER_SIZE) \
    // CAMERA_STATUS_RECORD_SIZE
END_OF_STREAM_BODY_SIZE = 24

_HEADER = struct.Struct("<IBBBBHHI")
_SUBSCRIBE = struct.Struct("<QI20x")
_CHALLENGE = struct.Struct("<QQI")
_CONFIRM = struct.Struct("<QQI")
_SUBSCRIBED = struct.Struct("<QIHH")  # the 1.0 fields
_SUBSCRIBED_V12 = struct.Struct("<Q")  # session, appended in 1.2
_REFUSED = struct.Struct("<QHH")
_UNSUBSCRIBE = struct.Struct("<QQ")
_END_OF_STREAM = struct.Struct("<H6xQQ")
_FRAME_BODY_HEADER = struct.Struct("<HHBBHHHIQqqqq")
_TARGET = struct.Struct("<IhhfffffffffHHI")
_BLOCK_HEADER = struct.Struct("<HH")
_DRONES_HEADER = struct.Struct("<HHHH")
_DRONE = struct.Struct("<hHHBx3f3f6f6fff")
_MESSAGES_HEADER = struct.Struct("<HHHHHxx")
_MESSAGE = struct.Struct("<BBhHBBIffBBBBBBBx8s")
_STATUS_BODY_HEADER = struct.Struct("<HHHHH2xIQ")  # the 1.0 fields
_STATUS_V12 = struct.Struct("<Q")  # auth_rejects, appended in 1.2
_CAMERA_V10 = struct.Struct("<HBxfQQQQQQQQI")  # the 1.0 fields; a 1.0 record is 80 bytes
_CAMERA_V11 = struct.Struct("<II4xQQ")  # appended in 1.1, at offset 76

assert _HEADER.size == HEADER_SIZE and _SUBSCRIBE.size == SUBSCRIBE_BODY_SIZE
assert _FRAME_BODY_HEADER.size == FRAME_REPORT_BODY_HEADER_SIZE and _TARGET.size == TARGET_RECORD_SIZE
assert _STATUS_BODY_HEADER.size + _STATUS_V12.size == STATUS_BODY_HEADER_SIZE and _END_OF_STREAM.size == END_OF_STREAM_BODY_SIZE
assert _CAMERA_V10.size + _CAMERA_V11.size == CAMERA_STATUS_RECORD_SIZE
assert _SUBSCRIBED.size + _SUBSCRIBED_V12.size == SUBSCRIBED_BODY_SIZE
assert TARGETS_PER_DATAGRAM == 20 and CAMERAS_PER_STATUS == 10


class MessageType(enum.IntEnum):
    SUBSCRIBE = 1
    CHALLENGE = 2
    CONFIRM = 3
    SUBSCRIBED = 4
    REFUSED = 5
    UNSUBSCRIBE = 6
    FRAME_REPORT = 16
    STATUS = 17
    END_OF_STREAM = 18


class RefuseReason(enum.IntEnum):
    FULL = 1
    BAD_COOKIE = 2
    UNSUPPORTED_VERSION = 3
    AUTH_REQUIRED = 4  # 1.2: the request carried no valid tag for the daemon's key (sent unsealed)


class CameraState(enum.IntEnum):
    STOPPED = 0
    STARTING = 1
    STREAMING = 2
    ERROR = 3
    ENDED = 4


class ParseError(enum.Enum):
    TOO_SHORT = "datagram shorter than its header"
    BAD_MAGIC = "bad magic"
    UNSUPPORTED_MAJOR = "unsupported major version"
    LENGTH_MISMATCH = "length field does not match the datagram"
    TOO_LARGE = "datagram larger than 1200 bytes"
    BAD_BODY = "malformed body"
    UNEXPECTED_TYPE = "unexpected message type"


class MalformedDatagram(ValueError):
    """A datagram that is not protocol v1: receivers drop it and count it."""

    def __init__(self, error: ParseError, detail: str = ""):
        super().__init__(error.value + (": " + detail if detail else ""))
        self.error = error


def _enum_or_int(enum_type, value: int):
    """A known value as its enum member; an unknown one (a newer sender) as the plain int."""
    try:
        return enum_type(value)
    except ValueError:
        return value


# ---- Messages -----------------------------------------------------------------------------

Vec3 = Tuple[float, float, float]


@dataclass
class Header:
    major: int
    minor: int
    type: Union[MessageType, int]
    flags: int
    length: int  # whole datagram, header and trailer included
    header_length: int  # where the body starts (16 in 1.0; more if a minor appends fields)
    sequence: int  # daemon to client: per-subscriber counter, gaps are lost datagrams
    # The 44-byte authentication trailer (flags bit 1, 1.2), else empty: not part of the body.
    trailer: bytes = field(default=b"", repr=False, compare=False)

    @property
    def authenticated(self) -> bool:
        """The datagram carries a trailer (whether its tag is right is uvdar.auth's question)."""
        return bool(self.flags & FLAG_AUTHENTICATED)


@dataclass
class Subscribe:
    client_nonce: int
    lease_ms: int = 0  # 0 = the daemon's default


@dataclass
class Challenge:
    client_nonce: int
    cookie: int
    cookie_lifetime_ms: int


@dataclass
class Confirm:
    client_nonce: int
    cookie: int
    lease_ms: int = 0


@dataclass
class Subscribed:
    client_nonce: int
    lease_ms: int  # granted: renew before it runs out
    subscribers: int
    max_subscribers: int
    session: int = 0  # 1.2: the session the daemon seals our stream with; 0 without authentication


@dataclass
class Refused:
    client_nonce: int
    reason: Union[RefuseReason, int]
    max_subscribers: int


@dataclass
class Unsubscribe:
    client_nonce: int
    cookie: int


@dataclass
class FrameReportHeader:
    """The body header of one frame report datagram (one part of a frame)."""

    camera_id: int
    part_index: int
    part_count: int
    targets_in_part: int
    total_targets: int
    flags: int  # FRAME_GAP_BEFORE
    trigger_seq: int  # the clock edge's running number
    t_trigger_mono_ns: int  # CLOCK_MONOTONIC of the trigger edge
    t_trigger_real_ns: int  # CLOCK_REALTIME of the trigger edge
    t_delivered_mono_ns: int  # CLOCK_MONOTONIC when the frame entered the pipeline
    t_sent_real_ns: int  # CLOCK_REALTIME when this datagram was encoded


@dataclass
class TargetRecord:
    """One live track."""

    track_id: int
    signal_id: int  # decoded blink code, -1 = unknown
    target_id: int  # drone: signal_id // ids_per_target, -1 = unknown
    confidence: float  # 0..1
    x: float  # sub-pixel column, origin top-left
    y: float  # sub-pixel row
    bearing_camera: Vec3  # unit vector, optical frame: x right, y down, z forward
    bearing_body: Vec3  # unit vector, body frame: x forward, y left, z up
    peak: int  # brightest pixel of the spot (last detection)
    flags: int  # TARGET_PREDICTED
    age_frames: int

    @property
    def predicted(self) -> bool:
        return bool(self.flags & TARGET_PREDICTED)


Matrix3 = Tuple[float, float, float, float, float, float, float, float, float]


@dataclass
class DroneRecord:
    """One neighbour's filtered position as the reporting camera sees it (1.3)."""

    target_id: int  # drone: signal_id // ids_per_target
    flags: int  # DRONE_HEADING_KNOWN, DRONE_MEASURED, DRONE_SINGLE_LED
    leds: int  # bit k: local LED id k took part in this frame's estimate
    led_count: int
    position_camera: Vec3  # m, camera optical frame: x right, y down, z forward
    position_body: Vec3  # m, body frame: x forward, y left, z up
    covariance_camera: Matrix3  # m^2, row-major (symmetric; the wire carries the upper triangle)
    covariance_body: Matrix3
    heading_rad: float  # the target's nose relative to ours, about up; 0 when unknown
    heading_sigma_rad: float

    @property
    def heading_known(self) -> bool:
        return bool(self.flags & DRONE_HEADING_KNOWN)

    @property
    def measured(self) -> bool:
        return bool(self.flags & DRONE_MEASURED)


@dataclass
class MessageRecord:
    """One data frame the LEDs carried, decoded in this frame (1.4, docs/com.md)."""

    framing: int  # FRAMING_UVDAR, FRAMING_OURS
    flags: int  # MESSAGE_CRC_CHECKED, MESSAGE_PARITY_CHECKED
    target_id: int  # from the LEDs' IDs; -1 unknown (UVDAR's talking drone shows no ID)
    sender: int  # UVDAR: uav_id mod 4; ours: the 16-bit id
    leds: int  # tracks whose samples were combined
    uvdar_kind: int  # UVDAR_STATUS, UVDAR_ONE_PAYLOAD, UVDAR_TWO_PAYLOADS (UVDAR's only)
    track_id: int  # one track that carried it
    x: float  # mean image position of those tracks
    y: float
    type: int  # ours: the 4-bit type; UVDAR one payload: the 2-bit msg_type
    payload: bytes  # ours: the payload (0-8 bytes); UVDAR: empty
    uvdar_enable: int = 0
    uvdar_angle_code: int = 0
    uvdar_value: int = 0
    uvdar_azimuth: int = 0
    uvdar_velocity: int = 0

    @property
    def crc_checked(self) -> bool:
        return bool(self.flags & MESSAGE_CRC_CHECKED)


@dataclass
class FrameReportPart:
    """One datagram of a frame report; the client joins the parts into a FrameReport."""

    header: FrameReportHeader
    targets: List[TargetRecord]
    drones: List[DroneRecord] = field(default_factory=list)  # 1.3: this part's drones block
    messages: List[MessageRecord] = field(default_factory=list)  # 1.4: this part's messages block
    total_messages: int = 0  # 1.4: from this part's messages block (0 without one)
    messages_dropped: int = 0  # decoded in the frame beyond the daemon's per-frame cap


@dataclass
class FrameReport:
    """One camera frame's targets, all parts joined."""

    header: FrameReportHeader  # the part fields describe the last part received
    targets: List[TargetRecord] = field(default_factory=list)
    drones: List[DroneRecord] = field(default_factory=list)  # 1.3; empty from a 1.2 daemon
    messages: List[MessageRecord] = field(default_factory=list)  # 1.4; empty from a 1.3 daemon
    messages_dropped: int = 0  # 1.4: decoded in the frame beyond the daemon's per-frame cap

    @property
    def camera_id(self) -> int:
        return self.header.camera_id

    @property
    def trigger_seq(self) -> int:
        return self.header.trigger_seq

    @property
    def gap_before(self) -> bool:
        return bool(self.header.flags & FRAME_GAP_BEFORE)


@dataclass
class StatusHeader:
    camera_count: int
    subscribers: int
    max_subscribers: int
    uptime_s: int
    malformed_datagrams: int
    auth_rejects: int = 0  # 1.2: requests dropped for a missing or bad tag, another key, or as replays


@dataclass
class CameraStatus:
    camera_id: int
    state: Union[CameraState, int]
    frame_rate_hz: float
    frames: int
    triggers: int
    missed_triggers: int
    drops_capture: int
    drops_detect: int
    drops_report: int
    bad_frames: int
    points_truncated: int
    active_tracks: int
    # Since 1.1 (0 from a 1.0 sender):
    reopens: int = 0
    usb_resets: int = 0
    frames_without_edge: int = 0
    edges_without_frame: int = 0


@dataclass
class StatusReport:
    header: StatusHeader
    cameras: List[CameraStatus] = field(default_factory=list)


@dataclass
class EndOfStream:
    camera_id: int
    last_seq: int
    frames: int


# ---- Decoding -----------------------------------------------------------------------------


def parse_header(data: bytes) -> Tuple[Header, memoryview]:
    """The header and the body (from header_length to length, or to the trailer when flags
    bit 1 says there is one); MalformedDatagram otherwise."""
    if len(data) > MAX_DATAGRAM:
        raise MalformedDatagram(ParseError.TOO_LARGE)
    if len(data) < HEADER_SIZE:
        raise MalformedDatagram(ParseError.TOO_SHORT)
    magic, major, minor, mtype, flags, length, header_length, seq = _HEADER.unpack_from(data)
    if magic != MAGIC:
        raise MalformedDatagram(ParseError.BAD_MAGIC)
    if major != VERSION_MAJOR:
        raise MalformedDatagram(ParseError.UNSUPPORTED_MAJOR, "major %d" % major)
    if length != len(data):
        raise MalformedDatagram(ParseError.LENGTH_MISMATCH, "%d declared, %d received" % (length, len(data)))
    if header_length < HEADER_SIZE or header_length > length:
        raise MalformedDatagram(ParseError.BAD_BODY, "header_length %d" % header_length)
    body_end = length
    trailer = b""
    if flags & FLAG_AUTHENTICATED:
        if length - header_length < AUTH_TRAILER_SIZE:
            raise MalformedDatagram(ParseError.BAD_BODY, "flagged as sealed but shorter than the %d-byte trailer"
                                    % AUTH_TRAILER_SIZE)
        body_end = length - AUTH_TRAILER_SIZE
        trailer = bytes(data[body_end:length])
    header = Header(major, minor, _enum_or_int(MessageType, mtype), flags, length, header_length, seq, trailer)
    return header, memoryview(data)[header_length:body_end]


def _body(body: memoryview, min_size: int, what: str) -> memoryview:
    if len(body) < min_size:
        raise MalformedDatagram(ParseError.BAD_BODY, "%s body of %d bytes, needs %d" % (what, len(body), min_size))
    return body


def decode_subscribe(body: memoryview) -> Subscribe:
    return Subscribe(*_SUBSCRIBE.unpack_from(_body(body, _SUBSCRIBE.size, "subscribe")))


def decode_challenge(body: memoryview) -> Challenge:
    return Challenge(*_CHALLENGE.unpack_from(_body(body, _CHALLENGE.size, "challenge")))


def decode_confirm(body: memoryview) -> Confirm:
    return Confirm(*_CONFIRM.unpack_from(_body(body, _CONFIRM.size, "confirm")))


def decode_subscribed(body: memoryview) -> Subscribed:
    fields = _SUBSCRIBED.unpack_from(_body(body, _SUBSCRIBED.size, "subscribed"))
    # A 1.0/1.1 body (16 bytes) has no session: 0.
    session = _SUBSCRIBED_V12.unpack_from(body, _SUBSCRIBED.size)[0] if len(body) >= SUBSCRIBED_BODY_SIZE else 0
    return Subscribed(*fields, session)


def decode_refused(body: memoryview) -> Refused:
    nonce, reason, max_subscribers = _REFUSED.unpack_from(_body(body, _REFUSED.size, "refused"))
    return Refused(nonce, _enum_or_int(RefuseReason, reason), max_subscribers)


def decode_unsubscribe(body: memoryview) -> Unsubscribe:
    return Unsubscribe(*_UNSUBSCRIBE.unpack_from(_body(body, _UNSUBSCRIBE.size, "unsubscribe")))


def decode_end_of_stream(body: memoryview) -> EndOfStream:
    return EndOfStream(*_END_OF_STREAM.unpack_from(_body(body, _END_OF_STREAM.size, "end-of-stream")))


def decode_frame_report(body: memoryview, minor: int = VERSION_MINOR) -> FrameReportPart:
    _body(body, FRAME_REPORT_BODY_HEADER_SIZE, "frame report")
    (body_header_size, camera_id, part_index, part_count, targets_in_part, record_size, total_targets, flags,
     trigger_seq, t_mono, t_real, t_delivered, t_sent) = _FRAME_BODY_HEADER.unpack_from(body)
    if body_header_size < FRAME_REPORT_BODY_HEADER_SIZE or record_size < TARGET_RECORD_SIZE:
        raise MalformedDatagram(ParseError.BAD_BODY, "frame report blocks smaller than v1.0's")
    if part_count == 0 or part_index >= part_count or targets_in_part > total_targets:
        raise MalformedDatagram(ParseError.BAD_BODY, "part %d of %d, %d of %d targets" % (
            part_index, part_count, targets_in_part, total_targets))
    if body_header_size + targets_in_part * record_size > len(body):
        raise MalformedDatagram(ParseError.BAD_BODY, "frame report shorter than its %d targets" % targets_in_part)
    header = FrameReportHeader(camera_id, part_index, part_count, targets_in_part, total_targets, flags,
                               trigger_seq, t_mono, t_real, t_delivered, t_sent)
    targets = []
    for offset in range(body_header_size, body_header_size + targets_in_part * record_size, record_size):
        (track_id, signal_id, target_id, confidence, x, y, cx, cy, cz, bx, by, bz, peak, tflags,
         age) = _TARGET.unpack_from(body, offset)
        targets.append(TargetRecord(track_id, signal_id, target_id, confidence, x, y, (cx, cy, cz), (bx, by, bz),
                                    peak, tflags, age))
    # Before 1.3 nothing defined the bytes after the records: a 1.2 sender's are skipped.
    part = FrameReportPart(header, targets)
    if minor >= 3:
        _decode_blocks(body, body_header_size + targets_in_part * record_size, minor, part)
    return part


def _full(u: Sequence[float]) -> Matrix3:
    xx, xy, xz, yy, yz, zz = u
    return (xx, xy, xz, xy, yy, yz, xz, yz, zz)


def _decode_drones(block: memoryview) -> List[DroneRecord]:
    if len(block) < DRONES_HEADER_SIZE:
        raise MalformedDatagram(ParseError.BAD_BODY, "drones block shorter than its header")
    header_size, record_size, count, total = _DRONES_HEADER.unpack_from(block)
    if header_size < DRONES_HEADER_SIZE or record_size < DRONE_RECORD_SIZE or count > total:
        raise MalformedDatagram(ParseError.BAD_BODY, "drones block header %d/%d, %d of %d drones" % (
            header_size, record_size, count, total))
    if header_size + count * record_size > len(block):
        raise MalformedDatagram(ParseError.BAD_BODY, "drones block shorter than its %d drones" % count)
    drones = []
    for offset in range(header_size, header_size + count * record_size, record_size):
        v = _DRONE.unpack_from(block, offset)
        drones.append(DroneRecord(v[0], v[1], v[2], v[3], tuple(v[4:7]), tuple(v[7:10]), _full(v[10:16]),
                                  _full(v[16:22]), v[22], v[23]))
    return drones


def _decode_messages(block: memoryview, part: FrameReportPart) -> None:
    if len(block) < MESSAGES_HEADER_SIZE:
        raise MalformedDatagram(ParseError.BAD_BODY, "messages block shorter than its header")
    header_size, record_size, count, total, dropped = _MESSAGES_HEADER.unpack_from(block)
    if header_size < MESSAGES_HEADER_SIZE or record_size < MESSAGE_RECORD_SIZE or count > total:
        raise MalformedDatagram(ParseError.BAD_BODY, "messages block header %d/%d, %d of %d messages" % (
            header_size, record_size, count, total))
    if header_size + count * record_size > len(block):
        raise MalformedDatagram(ParseError.BAD_BODY, "messages block shorter than its %d messages" % count)
    for offset in range(header_size, header_size + count * record_size, record_size):
        (framing, flags, target, sender, leds, kind, track, x, y, mtype, length, enable, angle, value, azimuth,
         velocity, payload) = _MESSAGE.unpack_from(block, offset)
        if length > len(payload):
            raise MalformedDatagram(ParseError.BAD_BODY, "message of %d payload bytes (8 at most)" % length)
        part.messages.append(MessageRecord(framing, flags, target, sender, leds, kind, track, x, y, mtype,
                                           bytes(payload[:length]), enable, angle, value, azimuth, velocity))
    part.total_messages = total
    part.messages_dropped = dropped


def _decode_blocks(body: memoryview, at: int, minor: int, part: FrameReportPart) -> None:
    """The blocks after the target records (1.3): the drones, the messages (1.4), and any
    other type skipped."""
    seen_drones = seen_messages = False
    while at < len(body):
        if len(body) - at < BLOCK_HEADER_SIZE:  # no room for a block: zero padding, or malformed
            if any(body[at:]):
                raise MalformedDatagram(ParseError.BAD_BODY, "%d stray bytes after the blocks" % (len(body) - at))
            break
        btype, size = _BLOCK_HEADER.unpack_from(body, at)
        if btype == BLOCK_PADDING:  # the rest of the body is padding (as zeros before 1.3)
            break
        if size < BLOCK_HEADER_SIZE or at + size > len(body):
            raise MalformedDatagram(ParseError.BAD_BODY, "block of %d bytes at %d in a %d-byte body" % (
                size, at, len(body)))
        if btype == BLOCK_DRONES:
            if seen_drones:
                raise MalformedDatagram(ParseError.BAD_BODY, "two drones blocks in one part")
            seen_drones = True
            part.drones = _decode_drones(body[at + BLOCK_HEADER_SIZE:at + size])
        elif btype == BLOCK_MESSAGES and minor >= 4:  # before 1.4 type 2 meant nothing: skipped
            if seen_messages:
                raise MalformedDatagram(ParseError.BAD_BODY, "two messages blocks in one part")
            seen_messages = True
            _decode_messages(body[at + BLOCK_HEADER_SIZE:at + size], part)
        at += size


def decode_status(body: memoryview) -> StatusReport:
    _body(body, STATUS_BODY_HEADER_SIZE_V11, "status")
    (body_header_size, camera_count, record_size, subscribers, max_subscribers, uptime_s,
     malformed) = _STATUS_BODY_HEADER.unpack_from(body)
    if body_header_size < STATUS_BODY_HEADER_SIZE_V11 or record_size < CAMERA_STATUS_RECORD_SIZE_V10:
        raise MalformedDatagram(ParseError.BAD_BODY, "status blocks smaller than v1.0's")
    if body_header_size + camera_count * record_size > len(body):
        raise MalformedDatagram(ParseError.BAD_BODY, "status shorter than its %d cameras" % camera_count)
    # A 1.0/1.1 body header (24 bytes) has no auth_rejects: 0.
    auth_rejects = _STATUS_V12.unpack_from(body, _STATUS_BODY_HEADER.size)[0] \
        if body_header_size >= STATUS_BODY_HEADER_SIZE else 0
    cameras = []
    for offset in range(body_header_size, body_header_size + camera_count * record_size, record_size):
        v10 = _CAMERA_V10.unpack_from(body, offset)
        # A record shorter than 1.1's carries none of the 1.1 fields (docs/protocol.md).
        v11 = _CAMERA_V11.unpack_from(body, offset + _CAMERA_V10.size) if record_size >= CAMERA_STATUS_RECORD_SIZE \
            else (0, 0, 0, 0)
        cameras.append(CameraStatus(v10[0], _enum_or_int(CameraState, v10[1]), *v10[2:], *v11))
    return StatusReport(StatusHeader(camera_count, subscribers, max_subscribers, uptime_s, malformed, auth_rejects),
                        cameras)


Message = Union[Subscribe, Challenge, Confirm, Subscribed, Refused, Unsubscribe, FrameReportPart, StatusReport,
                EndOfStream]

_DECODERS = {
    MessageType.SUBSCRIBE: decode_subscribe,
    MessageType.CHALLENGE: decode_challenge,
    MessageType.CONFIRM: decode_confirm,
    MessageType.SUBSCRIBED: decode_subscribed,
    MessageType.REFUSED: decode_refused,
    MessageType.UNSUBSCRIBE: decode_unsubscribe,
    MessageType.FRAME_REPORT: decode_frame_report,
    MessageType.STATUS: decode_status,
    MessageType.END_OF_STREAM: decode_end_of_stream,
}


def decode(data: bytes) -> Tuple[Header, Message]:
    """Header and message of one datagram; MalformedDatagram if it is not protocol v1. A
    trailer is cut off (Header.trailer) but not checked: that is uvdar.auth.verify's job."""
    header, body = parse_header(data)
    return header, decode_body(header, body)


def decode_body(header: Header, body: memoryview) -> Message:
    """The message of a body parse_header() returned."""
    decoder = _DECODERS.get(header.type)
    if decoder is None:
        raise MalformedDatagram(ParseError.UNEXPECTED_TYPE, "type %d" % int(header.type))
    try:
        if decoder is decode_frame_report:
            return decode_frame_report(body, header.minor)  # the blocks depend on the minor
        return decoder(body)
    except struct.error as e:  # the size checks above should make this unreachable
        raise MalformedDatagram(ParseError.BAD_BODY, str(e)) from None


# ---- Encoding -----------------------------------------------------------------------------
# What a client sends, and (for tests and simulators) what a daemon sends.


def _datagram(mtype: MessageType, seq: int, body: bytes, flags: int = 0) -> bytes:
    length = HEADER_SIZE + len(body)
    if length > MAX_DATAGRAM:
        raise ValueError("datagram of %d bytes exceeds %d" % (length, MAX_DATAGRAM))
    return _HEADER.pack(MAGIC, VERSION_MAJOR, VERSION_MINOR, int(mtype), flags, length, HEADER_SIZE,
                        seq & 0xFFFFFFFF) + body


def encode(seq: int, message: Message) -> bytes:
    """One datagram for every message type except frame reports (encode_frame_report)."""
    m = message
    if isinstance(m, Subscribe):
        return _datagram(MessageType.SUBSCRIBE, seq, _SUBSCRIBE.pack(m.client_nonce, m.lease_ms))
    if isinstance(m, Challenge):
        return _datagram(MessageType.CHALLENGE, seq, _CHALLENGE.pack(m.client_nonce, m.cookie, m.cookie_lifetime_ms))
    if isinstance(m, Confirm):
        return _datagram(MessageType.CONFIRM, seq, _CONFIRM.pack(m.client_nonce, m.cookie, m.lease_ms))
    if isinstance(m, Subscribed):
        return _datagram(MessageType.SUBSCRIBED, seq,
                         _SUBSCRIBED.pack(m.client_nonce, m.lease_ms, m.subscribers, m.max_subscribers)
                         + _SUBSCRIBED_V12.pack(m.session))
    if isinstance(m, Refused):
        return _datagram(MessageType.REFUSED, seq, _REFUSED.pack(m.client_nonce, int(m.reason), m.max_subscribers))
    if isinstance(m, Unsubscribe):
        return _datagram(MessageType.UNSUBSCRIBE, seq, _UNSUBSCRIBE.pack(m.client_nonce, m.cookie))
    if isinstance(m, EndOfStream):
        return _datagram(MessageType.END_OF_STREAM, seq, _END_OF_STREAM.pack(m.camera_id, m.last_seq, m.frames))
    if isinstance(m, StatusReport):
        h = m.header
        if len(m.cameras) > CAMERAS_PER_STATUS:  # the daemon's encoder sends the first 10 only
            raise ValueError("a status datagram holds at most %d cameras, not %d" % (CAMERAS_PER_STATUS,
                                                                                       len(m.cameras)))
        body = [_STATUS_BODY_HEADER.pack(STATUS_BODY_HEADER_SIZE, len(m.cameras), CAMERA_STATUS_RECORD_SIZE,
                                         h.subscribers, h.max_subscribers, h.uptime_s, h.malformed_datagrams),
                _STATUS_V12.pack(h.auth_rejects)]
        for c in m.cameras:
            body.append(_CAMERA_V10.pack(c.camera_id, int(c.state), c.frame_rate_hz, c.frames, c.triggers,
                                         c.missed_triggers, c.drops_capture, c.drops_detect, c.drops_report,
                                         c.bad_frames, c.points_truncated, c.active_tracks))
            body.append(_CAMERA_V11.pack(c.reopens, c.usb_resets, c.frames_without_edge, c.edges_without_frame))
        return _datagram(MessageType.STATUS, seq, b"".join(body))
    raise TypeError("cannot encode %r" % type(m).__name__)


def _plan_parts(targets: int, drones: int, messages: int = 0) -> List[Tuple[int, int, int, int, int, int]]:
    """(first target, targets, first drone, drones, first message, messages) of each part, as
    the daemon splits them: target records first, 20 a part; drones in the room they leave,
    then messages in the room left; then parts of their own."""
    def fit(room, overhead, record):
        return (room - overhead) // record if room >= overhead else 0
    plan = []
    first_t = first_d = first_m = 0
    while True:
        t = min(TARGETS_PER_DATAGRAM, targets - first_t)
        room = FRAME_REPORT_PART_ROOM - t * TARGET_RECORD_SIZE
        d = min(fit(room, DRONES_BLOCK_OVERHEAD, DRONE_RECORD_SIZE), drones - first_d)
        if d:
            room -= DRONES_BLOCK_OVERHEAD + d * DRONE_RECORD_SIZE
        m = min(fit(room, MESSAGES_BLOCK_OVERHEAD, MESSAGE_RECORD_SIZE), messages - first_m)
        plan.append((first_t, t, first_d, d, first_m, m))
        first_t += t
        first_d += d
        first_m += m
        if first_t >= targets and first_d >= drones and first_m >= messages:
            return plan


def frame_report_parts(targets: int, drones: int = 0, messages: int = 0) -> int:
    """Datagrams a frame with `targets` targets (and `drones` drones, `messages` messages)
    needs (at least one)."""
    return len(_plan_parts(targets, drones, messages))


def _upper(m: Sequence[float]) -> Tuple[float, ...]:
    return (m[0], m[1], m[2], m[4], m[5], m[8])


def encode_frame_report(first_seq: int, header: FrameReportHeader, targets: Sequence[TargetRecord],
                        drones: Sequence[DroneRecord] = (), messages: Sequence[MessageRecord] = (),
                        messages_dropped: int = 0) -> List[bytes]:
    """Every part of one frame report, numbered from first_seq; the header's part fields are
    filled in per part."""
    plan = _plan_parts(len(targets), len(drones), len(messages))
    parts = len(plan)
    out = []
    for index, (first_t, count_t, first_d, count_d, first_m, count_m) in enumerate(plan):
        chunk = targets[first_t:first_t + count_t]
        body = [_FRAME_BODY_HEADER.pack(FRAME_REPORT_BODY_HEADER_SIZE, header.camera_id, index, parts, len(chunk),
                                        TARGET_RECORD_SIZE, len(targets), header.flags, header.trigger_seq,
                                        header.t_trigger_mono_ns, header.t_trigger_real_ns,
                                        header.t_delivered_mono_ns, header.t_sent_real_ns)]
        for t in chunk:
            body.append(_TARGET.pack(t.track_id, t.signal_id, t.target_id, t.confidence, t.x, t.y, *t.bearing_camera,
                                     *t.bearing_body, t.peak, t.flags, t.age_frames))
        if count_d:
            body.append(_BLOCK_HEADER.pack(BLOCK_DRONES, DRONES_BLOCK_OVERHEAD + count_d * DRONE_RECORD_SIZE))
            body.append(_DRONES_HEADER.pack(DRONES_HEADER_SIZE, DRONE_RECORD_SIZE, count_d, len(drones)))
            for d in drones[first_d:first_d + count_d]:
                body.append(_DRONE.pack(d.target_id, d.flags, d.leds, d.led_count, *d.position_camera,
                                        *d.position_body, *_upper(d.covariance_camera), *_upper(d.covariance_body),
                                        d.heading_rad, d.heading_sigma_rad))
        if count_m:
            body.append(_BLOCK_HEADER.pack(BLOCK_MESSAGES, MESSAGES_BLOCK_OVERHEAD + count_m * MESSAGE_RECORD_SIZE))
            body.append(_MESSAGES_HEADER.pack(MESSAGES_HEADER_SIZE, MESSAGE_RECORD_SIZE, count_m, len(messages),
                                              messages_dropped))
            for m in messages[first_m:first_m + count_m]:
                body.append(_MESSAGE.pack(m.framing, m.flags, m.target_id, m.sender, m.leds, m.uvdar_kind, m.track_id,
                                          m.x, m.y, m.type, len(m.payload), m.uvdar_enable, m.uvdar_angle_code,
                                          m.uvdar_value, m.uvdar_azimuth, m.uvdar_velocity, bytes(m.payload)))
        out.append(_datagram(MessageType.FRAME_REPORT, first_seq + index, b"".join(body),
                             FLAG_MORE_PARTS if index + 1 < parts else 0))
    return out

