"""Decoding every block of protocol 1.x from datagrams built by hand from docs/protocol.md."""

import math
import struct
import unittest

from uvdar import wire
from uvdar.wire import CameraState, MalformedDatagram, MessageType, ParseError, RefuseReason

import datagrams as d


def f32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


class HeaderTest(unittest.TestCase):
    def test_fields_at_documented_offsets(self):
        raw = d.datagram(17, d.status_body([], body_header_size=24), seq=0xDEADBEEF, flags=1, minor=1)
        h, body = wire.parse_header(raw)
        self.assertEqual((h.major, h.minor, h.type, h.flags, h.length, h.header_length, h.sequence),
                         (1, 1, MessageType.STATUS, 1, len(raw), 16, 0xDEADBEEF))
        self.assertEqual(len(body), 24)

    def test_a_longer_header_of_a_newer_minor_is_skipped(self):
        body = d.frame_body([d.target_record()])
        raw = d.datagram(16, body, minor=7, header_length=24, extra_header=b"\x01" * 8)
        h, part = wire.decode(raw)
        self.assertEqual((h.minor, h.header_length), (7, 24))
        self.assertEqual(part.targets[0].track_id, 7)

    def test_malformed_headers_are_refused_with_their_reason(self):
        good = d.datagram(18, bytes(24))
        cases = {
            "too short": (good[:15], ParseError.TOO_SHORT),
            "bad magic": (b"XVDR" + good[4:], ParseError.BAD_MAGIC),
            "major 2": (good[:4] + b"\x02" + good[5:], ParseError.UNSUPPORTED_MAJOR),
            "major 0": (good[:4] + b"\x00" + good[5:], ParseError.UNSUPPORTED_MAJOR),
            "truncated": (good[:-1], ParseError.LENGTH_MISMATCH),
            "padded": (good + b"\0", ParseError.LENGTH_MISMATCH),
            "too large": (d.datagram(16, bytes(1185)), ParseError.TOO_LARGE),
            "header_length 15": (good[:10] + struct.pack("<H", 15) + good[12:], ParseError.BAD_BODY),
            "header_length > length": (good[:10] + struct.pack("<H", 41) + good[12:], ParseError.BAD_BODY),
            "unknown type": (d.datagram(99, bytes(24)), ParseError.UNEXPECTED_TYPE),
        }
        for name, (raw, error) in cases.items():
            with self.subTest(name):
                with self.assertRaises(MalformedDatagram) as cm:
                    wire.decode(raw)
                self.assertEqual(cm.exception.error, error)

    def test_a_1200_byte_datagram_is_accepted(self):
        body = d.frame_body([d.target_record()] * 21)
        raw = d.datagram(16, body + bytes(1200 - 16 - len(body)))  # trailing bytes after the records
        self.assertEqual(len(raw), 1200)
        self.assertEqual(len(wire.decode(raw)[1].targets), 21)


class TrailerTest(unittest.TestCase):
    """A later minor may append a block after a message's body (an authentication trailer,
    say) and set a header flag for it: a 1.1 reader decodes the message as before."""

    def test_every_message_with_a_trailer_and_an_unknown_flag(self):
        bodies = {1: struct.pack("<QI", 1, 2) + bytes(20), 2: struct.pack("<QQI", 1, 2, 3),
                  3: struct.pack("<QQI", 1, 2, 3), 4: struct.pack("<QIHHQ", 1, 2, 3, 4, 5), 5: struct.pack("<QHH", 1, 1, 4),
                  6: struct.pack("<QQ", 1, 2), 16: d.frame_body([d.target_record()] * 3),
                  17: d.status_body([d.camera_record()] * 2), 18: struct.pack("<H6xQQ", 1, 2, 3)}
        trailer = bytes(range(32))
        for mtype, body in bodies.items():
            with self.subTest(mtype=mtype):
                plain = wire.decode(d.datagram(mtype, body))[1]
                header, longer = wire.decode(d.datagram(mtype, body + trailer, flags=0x80, minor=2))
                self.assertEqual(longer, plain)
                self.assertEqual(header.flags, 0x80)


class AuthTrailerTest(unittest.TestCase):
    """1.2: with flags bit 1 the body ends where the 44-byte trailer begins."""

    def test_the_trailer_is_cut_off_the_body_of_every_message(self):
        bodies = {1: struct.pack("<QI", 1, 2) + bytes(20), 2: struct.pack("<QQI", 1, 2, 3),
                  3: struct.pack("<QQI", 1, 2, 3), 4: struct.pack("<QIHHQ", 1, 2, 3, 4, 5),
                  5: struct.pack("<QHH", 1, 4, 4), 6: struct.pack("<QQ", 1, 2),
                  16: d.frame_body([d.target_record()] * 20), 17: d.status_body([d.camera_record()] * 10),
                  18: struct.pack("<H6xQQ", 1, 2, 3)}
        for mtype, body in bodies.items():
            with self.subTest(mtype=mtype):
                plain = wire.decode(d.datagram(mtype, body))[1]
                raw = d.sealed(d.datagram(mtype, body), bytes(32), 99)
                self.assertLessEqual(len(raw), 1200)
                header, body_view = wire.parse_header(raw)
                self.assertEqual(len(body_view), len(body), "the body ends where the trailer starts")
                self.assertEqual(header.trailer, raw[-44:])
                self.assertTrue(header.authenticated)
                self.assertEqual(wire.decode(raw)[1], plain)

    def test_the_trailer_is_never_read_as_body(self):
        # Unstripped, the 44 trailer bytes would pass for a whole EndOfStream or Refused body.
        for mtype in (18, 5, 2):
            with self.subTest(mtype=mtype):
                with self.assertRaises(MalformedDatagram):
                    wire.decode(d.sealed(d.datagram(mtype, b""), bytes(32), 1))

    def test_flag_bit_1_without_room_for_a_trailer_is_malformed(self):
        with self.assertRaises(MalformedDatagram) as cm:
            wire.parse_header(d.datagram(6, bytes(43), flags=2))
        self.assertEqual(cm.exception.error, ParseError.BAD_BODY)
        self.assertEqual(len(wire.parse_header(d.datagram(6, bytes(44), flags=2))[1]), 0)


class SubscriptionMessagesTest(unittest.TestCase):
    def test_each(self):
        nonce = 0x0102030405060708
        cases = [
            (1, struct.pack("<QI", nonce, 5000) + bytes(20), wire.Subscribe(nonce, 5000)),
            (2, struct.pack("<QQI", nonce, 0xAABBCCDDEEFF0011, 30000), wire.Challenge(nonce, 0xAABBCCDDEEFF0011, 30000)),
            (3, struct.pack("<QQI", nonce, 99, 7000), wire.Confirm(nonce, 99, 7000)),
            (4, struct.pack("<QIHHQ", nonce, 4000, 2, 8, 0x1122334455667788),
             wire.Subscribed(nonce, 4000, 2, 8, 0x1122334455667788)),
            (5, struct.pack("<QHH", nonce, 2, 8), wire.Refused(nonce, RefuseReason.BAD_COOKIE, 8)),
            (6, struct.pack("<QQ", nonce, 99), wire.Unsubscribe(nonce, 99)),
            (18, struct.pack("<H6xQQ", 3, 2 ** 64 - 1, 600), wire.EndOfStream(3, 2 ** 64 - 1, 600)),
        ]
        for mtype, body, expected in cases:
            with self.subTest(type(expected).__name__):
                self.assertEqual(wire.decode(d.datagram(mtype, body))[1], expected)
                # A newer minor may append fields: still decoded.
                self.assertEqual(wire.decode(d.datagram(mtype, body + b"\xff" * 12, minor=9))[1], expected)
                # One byte short of the documented body: malformed.
                with self.assertRaises(MalformedDatagram):
                    # (Subscribe's padding counts; Subscribed's 1.2 session does not: 16 bytes do.)
                    wire.decode(d.datagram(mtype, body[:{1: 31, 4: 15}.get(mtype, len(body) - 1)]))
                # Our encoder writes what the document says, byte for byte.
                self.assertEqual(wire.encode(0, expected), d.datagram(mtype, body))

    def test_a_1_1_subscribed_has_session_0(self):
        raw = d.datagram(4, struct.pack("<QIHH", 5, 4000, 2, 8), minor=1)
        self.assertEqual(wire.decode(raw)[1], wire.Subscribed(5, 4000, 2, 8, 0))

    def test_refused_authentication_required(self):
        m = wire.decode(d.datagram(5, struct.pack("<QHH", 5, 4, 8)))[1]
        self.assertEqual(m.reason, RefuseReason.AUTH_REQUIRED)
        self.assertEqual(int(RefuseReason.AUTH_REQUIRED), 4)

    def test_an_unknown_refuse_reason_is_kept_as_its_number(self):
        self.assertEqual(wire.decode(d.datagram(5, struct.pack("<QHH", 1, 40, 8)))[1].reason, 40)


class FrameReportTest(unittest.TestCase):
    def test_every_field(self):
        raw = d.datagram(16, d.frame_body([d.target_record(), d.target_record(track=8, signal=-1, target=-1,
                                                                              flags=0)]))
        h, part = wire.decode(raw)
        fh = part.header
        self.assertEqual((fh.camera_id, fh.part_index, fh.part_count, fh.targets_in_part, fh.total_targets, fh.flags,
                          fh.trigger_seq, fh.t_trigger_mono_ns, fh.t_trigger_real_ns, fh.t_delivered_mono_ns,
                          fh.t_sent_real_ns), (2, 0, 1, 2, 2, 1, 123456789012, 1111, -2222, 3333, 4444))
        t = part.targets[0]
        self.assertEqual((t.track_id, t.signal_id, t.target_id, t.peak, t.flags, t.age_frames), (7, 3, 1, 4000, 1, 42))
        self.assertEqual((t.confidence, t.x, t.y), (0.75, 12.5, -3.25))
        self.assertEqual(t.bearing_camera, tuple(f32(v) for v in (0.1, 0.2, 0.9)))
        self.assertEqual(t.bearing_body, tuple(f32(v) for v in (0.9, -0.1, 0.2)))
        self.assertTrue(t.predicted)
        self.assertEqual((part.targets[1].signal_id, part.targets[1].target_id, part.targets[1].predicted),
                         (-1, -1, False))

    def test_no_targets(self):
        part = wire.decode(d.datagram(16, d.frame_body([])))[1]
        self.assertEqual(part.targets, [])

    def test_appended_fields_of_a_newer_minor_are_skipped(self):
        records = [d.target_record(track=i) for i in range(3)]
        # Since 1.3 what follows the records is blocks: a newer minor's is skipped by its size.
        block = struct.pack("<HH", 77, 12) + b"trailing"
        raw = d.datagram(16, d.frame_body(records, body_header_size=64, record_size=60) + block, minor=5)
        part = wire.decode(raw)[1]
        self.assertEqual([t.track_id for t in part.targets], [0, 1, 2])
        self.assertEqual(part.targets[2].age_frames, 42)
        self.assertEqual(part.drones, [])

    def test_bytes_after_the_records_of_a_1_2_sender_are_skipped(self):
        records = [d.target_record(track=i) for i in range(2)]
        raw = d.datagram(16, d.frame_body(records) + b"trailing", minor=2)
        self.assertEqual([t.track_id for t in wire.decode(raw)[1].targets], [0, 1])

    def test_non_finite_floats_come_through_as_they_are(self):
        raw = d.datagram(16, d.frame_body([d.target_record(x=math.nan, y=math.inf, bc=(-math.inf, 0, 1))]))
        t = wire.decode(raw)[1].targets[0]
        self.assertTrue(math.isnan(t.x))
        self.assertEqual((t.y, t.bearing_camera[0]), (math.inf, -math.inf))

    def test_malformed_bodies(self):
        rec = d.target_record()
        cases = {
            "body header too short": d.frame_body([])[:55],
            "declared body header below 56": d.frame_body([rec], body_header_size=56)[:0] + bytes(
                struct.pack("<H", 40)) + d.frame_body([rec])[2:],
            "record size below 52": d.frame_body([rec], record_size=52)[:8] + struct.pack("<H", 48) +
            d.frame_body([rec])[10:],
            "part_count 0": d.frame_body([rec], part_count=0),
            "part_index past part_count": d.frame_body([rec], part_index=2, part_count=2),
            "more in this part than in all": d.frame_body([rec, rec], total=1),
            "fewer records than declared": d.frame_body([rec], targets_in_part=2, total=2),
            "body header beyond the body": d.frame_body([], body_header_size=56)[:0] + struct.pack("<H", 200) +
            d.frame_body([])[2:],
        }
        for name, body in cases.items():
            with self.subTest(name):
                with self.assertRaises(MalformedDatagram) as cm:
                    wire.decode(d.datagram(16, body))
                self.assertEqual(cm.exception.error, ParseError.BAD_BODY)

    def test_encoder_matches_the_document_and_splits_at_20_targets(self):
        """1.2: 20 targets a part, so that a sealed part (44 more bytes) still fits 1200."""
        header = wire.FrameReportHeader(2, 0, 1, 0, 0, 1, 123456789012, 1111, -2222, 3333, 4444)
        targets = [wire.decode(d.datagram(16, d.frame_body([d.target_record(track=i)])))[1].targets[0]
                   for i in range(45)]
        parts = wire.encode_frame_report(10, header, targets)
        self.assertEqual(len(parts), 3)
        self.assertEqual(parts[0], d.datagram(16, d.frame_body([d.target_record(track=i) for i in range(20)],
                                                               part_count=3, total=45), seq=10, flags=1))
        self.assertEqual(parts[2], d.datagram(16, d.frame_body([d.target_record(track=i) for i in range(40, 45)],
                                                               part_index=2, part_count=3, total=45), seq=12))
        self.assertTrue(all(len(p) + 44 <= 1200 for p in parts), "room for the trailer")
        self.assertEqual(len(wire.encode_frame_report(0, header, targets[:40])), 2)
        self.assertEqual(len(wire.encode_frame_report(0, header, [])), 1)


class StatusTest(unittest.TestCase):
    def test_every_field_of_1_1(self):
        s = wire.decode(d.datagram(17, d.status_body([d.camera_record(), d.camera_record(camera=6, state=3)])))[1]
        self.assertEqual((s.header.camera_count, s.header.subscribers, s.header.max_subscribers, s.header.uptime_s,
                          s.header.malformed_datagrams), (2, 3, 8, 77, 5))
        c = s.cameras[0]
        self.assertEqual((c.camera_id, c.state, c.frame_rate_hz), (5, CameraState.STREAMING, 59.5))
        self.assertEqual((c.frames, c.triggers, c.missed_triggers, c.drops_capture, c.drops_detect, c.drops_report,
                          c.bad_frames, c.points_truncated), tuple(range(1000, 1008)))
        self.assertEqual((c.active_tracks, c.reopens, c.usb_resets, c.frames_without_edge, c.edges_without_frame),
                         (9, 11, 12, 13, 14))
        self.assertEqual((s.cameras[1].camera_id, s.cameras[1].state), (6, CameraState.ERROR))

    def test_auth_rejects_of_1_2_and_a_1_1_body_header_without_it(self):
        self.assertEqual(wire.decode(d.datagram(17, d.status_body([d.camera_record()])))[1].header.auth_rejects, 6)
        s = wire.decode(d.datagram(17, d.status_body([d.camera_record()] * 2, body_header_size=24), minor=1))[1]
        self.assertEqual((s.header.auth_rejects, s.header.malformed_datagrams, len(s.cameras)), (0, 5, 2))
        self.assertEqual(s.cameras[1].edges_without_frame, 14)

    def test_the_encoder_holds_at_most_10_cameras(self):
        s = wire.decode(d.datagram(17, d.status_body([d.camera_record()] * 10)))[1]
        self.assertLessEqual(len(wire.encode(0, s)) + 44, 1200)
        s.cameras.append(s.cameras[0])
        with self.assertRaises(ValueError):
            wire.encode(0, s)

    def test_a_1_0_record_leaves_the_1_1_fields_zero(self):
        s = wire.decode(d.datagram(17, d.status_body([d.camera_record(size=80)] * 2, record_size=80,
                                                     body_header_size=24), minor=0))[1]
        self.assertEqual(len(s.cameras), 2)
        c = s.cameras[1]
        self.assertEqual((c.frames, c.active_tracks), (1000, 9))
        self.assertEqual((c.reopens, c.usb_resets, c.frames_without_edge, c.edges_without_frame), (0, 0, 0, 0))

    def test_appended_fields_of_a_newer_minor_are_skipped(self):
        recs = [d.camera_record(size=120, camera=i) for i in range(3)]
        s = wire.decode(d.datagram(17, d.status_body(recs, record_size=120, body_header_size=40), minor=4))[1]
        self.assertEqual([c.camera_id for c in s.cameras], [0, 1, 2])
        self.assertEqual(s.cameras[2].edges_without_frame, 14)

    def test_an_unknown_state_is_kept_as_its_number(self):
        self.assertEqual(wire.decode(d.datagram(17, d.status_body([d.camera_record(state=9)])))[1].cameras[0].state, 9)

    def test_malformed_bodies(self):
        rec = d.camera_record()
        cases = {
            "body header too short": d.status_body([])[:23],
            "record size below 80": d.status_body([d.camera_record(size=76)], record_size=76),
            "fewer records than declared": d.status_body([rec], camera_count=2),
        }
        for name, body in cases.items():
            with self.subTest(name):
                with self.assertRaises(MalformedDatagram):
                    wire.decode(d.datagram(17, body))

    def test_encoder_matches_the_document(self):
        s = wire.decode(d.datagram(17, d.status_body([d.camera_record()])))[1]
        self.assertEqual(wire.encode(0, s), d.datagram(17, d.status_body([d.camera_record()])))


class DronesBlockTest(unittest.TestCase):
    """1.3: the drones block after the target records, built here from docs/protocol.md."""

    @staticmethod
    def drone_record(target=3, flags=3, leds=0b101, count=2):
        return (struct.pack("<hHHBx", target, flags, leds, count) + struct.pack("<3f", 0.5, -0.25, 12.0)
                + struct.pack("<3f", 12.0, -0.5, 0.25) + struct.pack("<6f", 1, 2, 3, 4, 5, 6)
                + struct.pack("<6f", 7, 8, 9, 10, 11, 12) + struct.pack("<ff", 0.5, 0.125))

    def block(self, records, count=None, total=None, record_size=88, header_size=8, size=None):
        count = len(records) if count is None else count
        body = struct.pack("<HHHH", header_size, record_size, count, len(records) if total is None else total)
        body += b"".join(records)
        return struct.pack("<HH", 1, 4 + len(body) if size is None else size) + body

    def test_every_field_at_its_documented_offset(self):
        raw = d.datagram(16, d.frame_body([d.target_record()]) + self.block([self.drone_record(), self.drone_record(7)]))
        part = wire.decode(raw)[1]
        self.assertEqual(len(part.targets), 1)
        self.assertEqual(len(part.drones), 2)
        x = part.drones[0]
        self.assertEqual((x.target_id, x.flags, x.leds, x.led_count), (3, 3, 0b101, 2))
        self.assertTrue(x.heading_known and x.measured)
        self.assertEqual(x.position_camera, (0.5, -0.25, 12.0))
        self.assertEqual(x.position_body, (12.0, -0.5, 0.25))
        self.assertEqual(x.covariance_camera, (1, 2, 3, 2, 4, 5, 3, 5, 6))  # the upper triangle, mirrored
        self.assertEqual(x.covariance_body, (7, 8, 9, 8, 10, 11, 9, 11, 12))
        self.assertEqual((x.heading_rad, x.heading_sigma_rad), (0.5, 0.125))
        self.assertEqual(part.drones[1].target_id, 7)

    def test_the_encoder_writes_what_the_decoder_reads_and_splits_parts(self):
        header = wire.FrameReportHeader(2, 0, 1, 0, 0, 0, 5, 0, 0, 0, 0)
        targets = [wire.decode(d.datagram(16, d.frame_body([d.target_record(track=i)])))[1].targets[0]
                   for i in range(25)]
        drone = wire.decode(d.datagram(16, d.frame_body([]) + self.block([self.drone_record()])))[1].drones[0]
        drones = [wire.DroneRecord(i, *list(vars(drone).values())[1:]) for i in range(10)]
        parts = wire.encode_frame_report(0, header, targets, drones)
        self.assertEqual(len(parts), 3)  # 20 records; 5 records and 9 drones; the 10th drone
        self.assertTrue(all(len(p) + 44 <= 1200 for p in parts), "room for the trailer")
        decoded = [wire.decode(p)[1] for p in parts]
        self.assertEqual([len(p.drones) for p in decoded], [0, 9, 1])
        self.assertEqual([x.target_id for p in decoded for x in p.drones], list(range(10)))
        self.assertEqual(decoded[1].drones[3].covariance_camera, drone.covariance_camera)
        self.assertEqual(wire.frame_report_parts(128, 32), 10)

    def test_unknown_blocks_and_padding_are_skipped(self):
        unknown = struct.pack("<HH", 42, 10) + b"abcdef"
        raw = d.datagram(16, d.frame_body([]) + unknown + self.block([self.drone_record()]) + bytes(7))
        self.assertEqual(len(wire.decode(raw)[1].drones), 1)

    def test_malformed_blocks(self):
        rec = self.drone_record()
        cases = {
            "block size below its header": struct.pack("<HH", 1, 3),
            "block past the body": struct.pack("<HH", 9, 40) + bytes(8),
            "stray bytes": b"\x01\x00",
            "short of its records": self.block([rec], count=2, total=2),
            "record size below 88": self.block([rec], record_size=87),
            "header size below 8": self.block([rec], header_size=6),
            "more in the part than the frame": self.block([rec], total=0),
            "two drones blocks": self.block([rec]) + self.block([rec]),
        }
        for name, tail in cases.items():
            with self.subTest(name):
                with self.assertRaises(MalformedDatagram) as cm:
                    wire.decode(d.datagram(16, d.frame_body([d.target_record()]) + tail))
                self.assertEqual(cm.exception.error, ParseError.BAD_BODY)


class MessagesBlockTest(unittest.TestCase):
    """1.4: the messages block, built here from docs/protocol.md."""

    @staticmethod
    def ours_record(target=3, sender=0xBEE1, payload=b"\x01\x02\x03"):
        return (struct.pack("<BBhHBB", 1, 1, target, sender, 2, 0) + struct.pack("<I", 501)
                + struct.pack("<ff", 11.5, -3.25) + struct.pack("<BB", 6, len(payload)) + bytes(6)
                + payload.ljust(8, b"\x00"))

    @staticmethod
    def uvdar_record(kind=2):
        return (struct.pack("<BBhHBB", 0, 2, -1, 3, 1, kind) + struct.pack("<I", 7) + struct.pack("<ff", 1.0, 2.0)
                + struct.pack("<BBBBBBBx", 0, 0, 1, 12, 5, 9, 14) + bytes(8))

    def block(self, records, count=None, total=None, record_size=36, header_size=12, size=None, dropped=0):
        count = len(records) if count is None else count
        body = struct.pack("<HHHHHxx", header_size, record_size, count, len(records) if total is None else total,
                           dropped)
        body += b"".join(records)
        return struct.pack("<HH", 2, 4 + len(body) if size is None else size) + body

    def test_every_field_at_its_documented_offset(self):
        raw = d.datagram(16, d.frame_body([d.target_record()]) + self.block([self.ours_record(), self.uvdar_record()],
                                                                            dropped=3), minor=4)
        part = wire.decode(raw)[1]
        self.assertEqual(len(part.targets), 1)
        self.assertEqual((len(part.messages), part.total_messages, part.messages_dropped), (2, 2, 3))
        m = part.messages[0]
        self.assertEqual((m.framing, m.flags, m.target_id, m.sender, m.leds, m.track_id, m.x, m.y, m.type, m.payload),
                         (wire.FRAMING_OURS, wire.MESSAGE_CRC_CHECKED, 3, 0xBEE1, 2, 501, 11.5, -3.25, 6,
                          b"\x01\x02\x03"))
        self.assertTrue(m.crc_checked)
        u = part.messages[1]
        self.assertEqual((u.framing, u.target_id, u.sender, u.uvdar_kind, u.uvdar_enable, u.uvdar_angle_code,
                          u.uvdar_value, u.uvdar_azimuth, u.uvdar_velocity, u.payload),
                         (wire.FRAMING_UVDAR, -1, 3, wire.UVDAR_TWO_PAYLOADS, 1, 12, 5, 9, 14, b""))
        self.assertFalse(u.crc_checked)

    def test_a_1_3_sender_s_type_2_block_is_skipped(self):
        raw = d.datagram(16, d.frame_body([]) + self.block([self.ours_record()]), minor=3)
        self.assertEqual(wire.decode(raw)[1].messages, [])

    def test_the_encoder_writes_what_the_decoder_reads_and_splits_parts(self):
        header = wire.FrameReportHeader(2, 0, 1, 0, 0, 0, 5, 0, 0, 0, 0)
        targets = [wire.decode(d.datagram(16, d.frame_body([d.target_record(track=i)])))[1].targets[0]
                   for i in range(20)]
        msg = wire.decode(d.datagram(16, d.frame_body([]) + self.block([self.ours_record()]), minor=4))[1].messages[0]
        messages = [wire.MessageRecord(*list(vars(msg).values())[:2], i, *list(vars(msg).values())[3:])
                    for i in range(16)]
        parts = wire.encode_frame_report(0, header, targets, [], messages, 4)
        self.assertEqual(len(parts), 2)  # 20 records leave 44 bytes: the messages go into a part of their own
        self.assertTrue(all(len(p) + 44 <= 1200 for p in parts), "room for the trailer")
        decoded = [wire.decode(p)[1] for p in parts]
        self.assertEqual([len(p.messages) for p in decoded], [0, 16])
        self.assertEqual([m.target_id for p in decoded for m in p.messages], list(range(16)))
        self.assertEqual(decoded[1].messages_dropped, 4)
        self.assertEqual(parts[1][16 + 56:16 + 56 + 4], struct.pack("<HH", 2, 16 + 16 * 36))

    def test_malformed_blocks(self):
        rec = self.ours_record()
        cases = {
            "short of its records": self.block([rec], count=2, total=2),
            "past the body": self.block([rec], size=4 + 12 + 36 + 40),
            "record size below 36": self.block([rec], record_size=35),
            "header size below 12": self.block([rec], header_size=8),
            "more in the part than the frame": self.block([rec], total=0),
            "payload longer than 8": self.block([rec[:21] + b"\x09" + rec[22:]]),
            "two messages blocks": self.block([rec]) + self.block([rec]),
        }
        for name, tail in cases.items():
            with self.subTest(name):
                with self.assertRaises(MalformedDatagram) as cm:
                    wire.decode(d.datagram(16, d.frame_body([d.target_record()]) + tail, minor=4))
                self.assertEqual(cm.exception.error, ParseError.BAD_BODY)


if __name__ == "__main__":
    unittest.main()
