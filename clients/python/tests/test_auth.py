"""Protocol 1.2 authentication in the Python client: the known answers of the C++ test
ProtocolAuth.KeyIdAndTagMatchHmacSha512TruncatedAsPythonComputesThem, the key file's checks,
the replay window, and a Session with a key against a forging sender (no tag, another key, a
bad tag, replays, another session): each rejected, counted by kind, never delivered."""

import itertools
import os
import struct
import tempfile
import unittest

from uvdar import auth, wire
from uvdar.auth import AuthKey, AuthResult, KeyFileError, ReplayWindow
from uvdar.session import Session
from uvdar.wire import (Challenge, Confirm, EndOfStream, FrameReport, FrameReportHeader, Refused,
                        RefuseReason, StatusReport, Subscribe, Subscribed, TargetRecord, Unsubscribe)

import datagrams as d

KEY = bytes(range(32))  # 00 01 .. 1f, the C++ known-answer test's key
OTHER = bytes(range(100, 132))
NONCE = 0x5000
DAEMON_SESSION = 1_700_000_000_123_456_789


class FakeClock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


class KnownAnswerTest(unittest.TestCase):
    def test_key_id_and_the_tag_of_a_sealed_subscribe(self):
        key = AuthKey(KEY)
        self.assertEqual(key.id, 0x54dbf286)
        sealed = auth.seal(wire.encode(7, Subscribe(0x0102030405060708, 5000)), key, 0x1122334455667788)
        self.assertEqual(len(sealed), 92)
        self.assertEqual(sealed[-32:].hex(), "55bda2f5b92da9c2fe0e85a8f8af2c591afc8525c86d0cc3ee1541bd3463b393")  # minor 4
        self.assertEqual(sealed[7], wire.FLAG_AUTHENTICATED)
        self.assertEqual(struct.unpack_from("<H", sealed, 8)[0], 92)
        self.assertEqual(struct.unpack_from("<IQ", sealed, 48), (0x54dbf286, 0x1122334455667788))
        # The document's hand-written trailer is the same bytes.
        self.assertEqual(sealed, d.sealed(wire.encode(7, Subscribe(0x0102030405060708, 5000)), KEY,
                                          0x1122334455667788))

    def test_verify_tells_unsealed_wrong_key_and_tampered_apart(self):
        key, other = AuthKey(KEY), AuthKey(OTHER)
        raw = auth.seal(wire.encode(3, Subscribe(42, 0)), key, 77)
        h, body = wire.parse_header(raw)
        self.assertEqual(auth.verify(h, raw, key), (AuthResult.OK, 77))
        self.assertEqual(wire.decode_subscribe(body), Subscribe(42, 0), "the trailer is no part of the body")
        self.assertEqual(auth.verify(h, raw, other)[0], AuthResult.WRONG_KEY)
        for i in range(len(raw)):  # every byte before the tag is covered, and the tag itself
            t = bytearray(raw)
            t[i] ^= 0x10
            try:
                th, _ = wire.parse_header(bytes(t))
            except wire.MalformedDatagram:
                continue  # magic, length: refused already
            self.assertNotEqual(auth.verify(th, bytes(t), key)[0], AuthResult.OK, "byte %d" % i)
        plain = wire.encode(3, Subscribe(42, 0))
        self.assertEqual(auth.verify(wire.parse_header(plain)[0], plain, key)[0], AuthResult.UNAUTHENTICATED)


class KeyFileTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory(prefix="uvdar-key-")
        self.path = os.path.join(self.dir.name, "swarm.key")

    def tearDown(self):
        self.dir.cleanup()

    def write(self, text, mode=0o600):
        with open(self.path, "w") as f:
            f.write(text)
        os.chmod(self.path, mode)

    def test_64_hex_digits_with_mode_0600_or_stricter(self):
        for mode in (0o600, 0o400):
            self.write(KEY.hex().upper() + "\n", mode)
            self.assertEqual(auth.load_key_file(self.path).bytes, KEY)

    def test_errors_name_the_file_and_say_what_to_do(self):
        cases = [
            (KEY.hex(), 0o640, "accessible to group or other users (mode 0640)", "chmod 600"),
            (KEY.hex(), 0o604, "(mode 0604)", "chmod 600"),
            (KEY.hex()[:-2], 0o600, "this one holds 62 characters", "uvdar-rx --generate-key"),
            (KEY.hex()[:10] + "g" + KEY.hex()[11:], 0o600, "character 11 is not a hex digit", "--generate-key"),
            ("0" * 200, 0o600, "this one is 200 bytes", "--generate-key"),
        ]
        for text, mode, what, todo in cases:
            with self.subTest(what):
                self.write(text, mode)
                with self.assertRaises(KeyFileError) as cm:
                    auth.load_key_file(self.path)
                self.assertIn(self.path + ": ", str(cm.exception))
                self.assertIn(what, str(cm.exception))
                self.assertIn(todo, str(cm.exception))

    def test_a_missing_file_a_symlink_and_a_directory(self):
        with self.assertRaisesRegex(KeyFileError, "cannot open the key file .*generate-key"):
            auth.load_key_file(self.path)
        self.write(KEY.hex())
        link = os.path.join(self.dir.name, "link")
        os.symlink(self.path, link)
        with self.assertRaisesRegex(KeyFileError, "cannot open the key file"):
            auth.load_key_file(link)  # O_NOFOLLOW, as uvdar-rx
        os.mkdir(os.path.join(self.dir.name, "dir"), 0o700)
        with self.assertRaisesRegex(KeyFileError, "not a regular file"):
            auth.load_key_file(os.path.join(self.dir.name, "dir"))

    def test_a_key_is_32_bytes(self):
        with self.assertRaises(ValueError):
            AuthKey(bytes(31))
        self.assertNotIn(KEY.hex()[:8], repr(AuthKey(KEY)))


class ReplayWindowTest(unittest.TestCase):
    def test_in_order_duplicates_and_the_64_wide_window(self):
        w = ReplayWindow()
        w.reset(5)
        self.assertTrue(w.accept(100))
        self.assertFalse(w.accept(100), "a duplicate")
        self.assertTrue(w.accept(103))
        self.assertTrue(w.accept(101), "late but inside the window")
        self.assertFalse(w.accept(101))
        self.assertTrue(w.accept(103 - 63), "the oldest the window holds")
        self.assertFalse(w.accept(103 - 64), "older than the window")
        self.assertTrue(w.accept(103 + 64))
        self.assertFalse(w.accept(103), "slid out")
        self.assertTrue(w.accept(102 + 64))

    def test_serial_number_arithmetic_across_the_wrap(self):
        w = ReplayWindow()
        w.reset(1)
        self.assertTrue(w.accept(0xFFFFFFFE))
        self.assertTrue(w.accept(1), "1 is 3 ahead of 0xFFFFFFFE")
        self.assertTrue(w.accept(0xFFFFFFFF))
        self.assertFalse(w.accept(0xFFFFFFFE))
        self.assertFalse(w.accept(0x80000001), "half the space away: behind, far outside the window")

    def test_a_reset_forgets_the_sequence_numbers(self):
        w = ReplayWindow()
        w.reset(1)
        self.assertTrue(w.accept(7))
        w.reset(2)
        self.assertTrue(w.accept(7))
        self.assertEqual((w.has_session, w.session), (True, 2))


def target(i):
    return TargetRecord(i, i % 7, i % 7 // 2, 0.5, float(i), 2.0 * i, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), 100 + i, 0, i)


def frame_parts(seq, n, trigger):
    header = FrameReportHeader(0, 0, 1, 0, 0, 0, trigger, 1, 2, 3, 4)
    return wire.encode_frame_report(seq, header, [target(i) for i in range(n)])


class KeyedSessionTest(unittest.TestCase):
    """A Session with the key, fed by the daemon (sealed with KEY) and by a forger."""

    def setUp(self):
        self.clock = FakeClock()
        self.key = AuthKey(KEY)
        self.s = Session(lease_ms=6000, nonces=itertools.count(NONCE, 0x100).__next__, clock=self.clock, key=KEY,
                         request_session=0xABCDEF)

    def daemon(self, raw, session=DAEMON_SESSION):
        return auth.seal(raw, self.key, session)

    def sent(self):
        out = []
        for raw in self.s.take_outgoing():
            h, _ = wire.parse_header(raw)
            self.assertEqual(auth.verify(h, raw, self.key), (AuthResult.OK, 0xABCDEF), "every request sealed")
            out.append((h, wire.decode(raw)[1]))
        return out

    def subscribe(self, session=DAEMON_SESSION):
        self.s.tick()
        (_, sub), = self.sent()
        self.assertIsNone(self.s.receive(self.daemon(wire.encode(0, Challenge(sub.client_nonce, 77, 30000)), 0)))
        (_, conf), = self.sent()
        self.assertEqual(conf, Confirm(sub.client_nonce, 77, 6000))
        return self.s.receive(self.daemon(wire.encode(0, Subscribed(sub.client_nonce, 6000, 1, 8, session)), 0))

    def rejected(self):
        st = self.s.stats
        return (st.rejected_unauthenticated, st.rejected_wrong_key, st.rejected_bad_tag, st.rejected_replayed)

    def test_requests_are_sealed_with_the_client_session_and_its_counter(self):
        self.assertIsInstance(self.subscribe(), Subscribed)
        self.assertEqual(self.s.stream_session, DAEMON_SESSION)
        raw = self.s.unsubscribe()
        h, _ = wire.parse_header(raw)
        self.assertEqual((h.sequence, auth.verify(h, raw, self.key)), (2, (AuthResult.OK, 0xABCDEF)))
        self.assertEqual(wire.decode(raw)[1], Unsubscribe(NONCE, 77))

    def test_the_daemons_sealed_stream_is_delivered(self):
        self.subscribe()
        parts = [self.daemon(p) for p in frame_parts(0, 45, 9)]
        events = [self.s.receive(p) for p in parts]
        self.assertEqual(events[:2], [None, None])
        self.assertIsInstance(events[2], FrameReport)
        self.assertEqual(len(events[2].targets), 45)
        self.assertIsInstance(self.s.receive(self.daemon(d.datagram(17, d.status_body([d.camera_record()]), seq=3))),
                              StatusReport)
        self.assertEqual(self.rejected(), (0, 0, 0, 0))
        self.assertEqual((self.s.stats.datagrams, self.s.stats.malformed, self.s.stats.lost_datagrams), (6, 0, 0))

    def test_a_forger_without_tag_with_another_key_or_a_bad_tag_is_rejected_and_counted(self):
        self.subscribe()
        before = self.s.stats.datagrams
        plain = frame_parts(0, 3, 1)[0]
        wrong_key = auth.seal(plain, AuthKey(OTHER), DAEMON_SESSION)
        bad_tag = bytearray(self.daemon(plain))
        bad_tag[-1] ^= 1
        forged_body = bytearray(self.daemon(plain))
        forged_body[40] ^= 0xFF  # a byte of the frame header: the tag no longer matches
        for raw in (plain, wrong_key, bytes(bad_tag), bytes(forged_body)):
            self.assertIsNone(self.s.receive(raw))
        self.assertEqual(self.rejected(), (1, 1, 2, 0))
        self.assertEqual(self.s.stats.datagrams, before + 4, "counted as received, and nowhere else")
        self.assertEqual((self.s.stats.malformed, self.s.stats.lost_datagrams), (0, 0))
        # The genuine datagram still comes through afterwards.
        self.assertIsInstance(self.s.receive(self.daemon(plain)), FrameReport)

    def test_replays_and_another_session_are_rejected_and_counted(self):
        self.subscribe()
        first = self.daemon(frame_parts(0, 3, 1)[0])
        self.assertIsInstance(self.s.receive(first), FrameReport)
        self.assertIsNone(self.s.receive(first), "the same datagram again")
        other_session = self.daemon(frame_parts(1, 3, 2)[0], DAEMON_SESSION + 1)
        self.assertIsNone(self.s.receive(other_session), "another subscriber's (or an old) stream")
        old = self.daemon(frame_parts(0, 3, 0)[0])
        for seq in range(1, 70):
            self.assertIsInstance(self.s.receive(self.daemon(frame_parts(seq, 3, 10 + seq)[0])), FrameReport)
        self.assertIsNone(self.s.receive(old))
        self.assertEqual(self.rejected(), (0, 0, 0, 3))

    def test_a_stream_before_subscribed_or_a_replayed_subscribed_names_no_session(self):
        self.s.tick()
        (_, sub), = self.sent()
        self.assertIsNone(self.s.receive(self.daemon(frame_parts(0, 3, 1)[0])), "no session learned yet")
        self.assertEqual(self.rejected(), (0, 0, 0, 1))
        # An old round's Subscribed (another nonce) naming the forger's session is ignored.
        self.assertIsNone(self.s.receive(self.daemon(wire.encode(0, Subscribed(sub.client_nonce + 1, 6000, 1, 8, 5)),
                                                     0)))
        self.assertEqual(self.s.stream_session, 0)
        self.clock.now += 0.6  # the round's retry (same nonce), then answered
        self.assertIsInstance(self.subscribe(), Subscribed)
        self.assertEqual(self.s.stream_session, DAEMON_SESSION)

    def test_a_restarted_daemon_is_followed_at_the_next_round(self):
        self.subscribe()
        self.assertIsInstance(self.s.receive(self.daemon(frame_parts(5, 3, 1)[0])), FrameReport)
        self.clock.now += 2.1  # renewal: a new round, answered by the new daemon
        self.assertIsNone(self.subscribe(DAEMON_SESSION + 10))
        self.assertEqual(self.s.stream_session, DAEMON_SESSION + 10)
        self.assertIsInstance(self.s.receive(self.daemon(frame_parts(0, 3, 1)[0], DAEMON_SESSION + 10)), FrameReport)
        self.assertIsNone(self.s.receive(self.daemon(frame_parts(6, 3, 2)[0])), "the old session: a replay")
        self.assertEqual(self.rejected(), (0, 0, 0, 1))

    def test_an_unsealed_refusal_is_counted_as_an_authentication_refusal(self):
        self.s.tick()
        (_, sub), = self.sent()
        self.assertIsNone(self.s.receive(wire.encode(0, Refused(sub.client_nonce, RefuseReason.AUTH_REQUIRED, 8))))
        self.assertEqual((self.s.stats.rejected_unauthenticated, self.s.stats.auth_refusals), (1, 1))
        self.assertIsNone(self.s.receive(wire.encode(0, Refused(sub.client_nonce, RefuseReason.FULL, 8))))
        self.assertEqual((self.s.stats.rejected_unauthenticated, self.s.stats.auth_refusals), (2, 1))

    def test_listening_only_takes_the_newest_session(self):
        s = Session(subscribe=False, clock=self.clock, key=KEY)
        sealed = lambda seq, session: auth.seal(frame_parts(seq, 1, seq)[0], self.key, session)
        self.assertIsInstance(s.receive(sealed(0, 100)), FrameReport)
        self.assertIsNone(s.receive(sealed(1, 99)), "an older session")
        self.assertIsInstance(s.receive(sealed(0, 101)), FrameReport, "a restarted daemon: a larger session")
        self.assertIsNone(s.receive(sealed(0, 101)))
        self.assertEqual(s.stats.rejected_replayed, 2)


class KeylessSessionTest(unittest.TestCase):
    def test_without_a_key_nothing_is_sealed_and_reason_4_is_an_event(self):
        s = Session(nonce=NONCE, clock=FakeClock())
        s.tick()
        raw, = s.take_outgoing()
        self.assertFalse(raw[7] & wire.FLAG_AUTHENTICATED)
        ev = s.receive(wire.encode(0, Refused(NONCE, RefuseReason.AUTH_REQUIRED, 8)))
        self.assertEqual(ev.reason, RefuseReason.AUTH_REQUIRED)
        self.assertEqual(s.stats.auth_refusals, 1)

    def test_a_sealed_stream_is_read_without_the_key(self):
        # No confidentiality: a keyless reader decodes a 1.2 daemon's sealed datagrams.
        s = Session(subscribe=False, clock=FakeClock())
        ev = s.receive(auth.seal(frame_parts(0, 20, 1)[0], AuthKey(KEY), 5))
        self.assertEqual(len(ev.targets), 20)
        self.assertIsInstance(s.receive(auth.seal(wire.encode(1, EndOfStream(0, 1, 1)), AuthKey(KEY), 5)), EndOfStream)


if __name__ == "__main__":
    unittest.main()
