"""The client's protocol logic on an injected clock: handshake, lease renewal and expiry,
reassembly of split reports, loss counting, malformed datagrams dropped and counted."""

import itertools
import random
import struct
import unittest

from uvdar import wire
from uvdar.session import REFUSED_RETRY_S, SUBSCRIBE_RETRY_S, Session
from uvdar.wire import (Challenge, Confirm, EndOfStream, FrameReport, FrameReportHeader, MessageType, Refused,
                        RefuseReason, StatusReport, Subscribe, Subscribed, TargetRecord, Unsubscribe)

import datagrams as d

NONCE = 0x1122334455667788


class FakeClock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


def sent(session):
    return [wire.decode(x) for x in session.take_outgoing()]


def target(i):
    return TargetRecord(i, i % 7, i % 7 // 2, 0.5, float(i), 2.0 * i, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), 100 + i, 0,
                        i)


def frame(seq, n, camera=0):
    return FrameReportHeader(camera, 0, 1, 0, 0, 0, seq, 10 * seq, 20 * seq, 30 * seq, 40 * seq), \
        [target(i) for i in range(n)]


ROUND = 0x100  # the nonces of successive rounds in HandshakeTest: NONCE, NONCE + ROUND, ...


class HandshakeTest(unittest.TestCase):
    def setUp(self):
        self.clock = FakeClock()
        self.s = Session(lease_ms=6000, nonces=itertools.count(NONCE, ROUND).__next__, clock=self.clock)
        self.round = 0

    def subscribe(self):
        """One whole round; its nonce is the next of the rounds' (a fresh one per round)."""
        nonce = NONCE + ROUND * self.round
        self.round += 1
        self.s.tick()
        (h, sub), = sent(self.s)
        self.assertEqual((h.type, sub), (MessageType.SUBSCRIBE, Subscribe(nonce, 6000)))
        self.assertIsNone(self.s.receive(wire.encode(0, Challenge(nonce, 0xC00C1E, 30000))))
        (h, conf), = sent(self.s)
        self.assertEqual(conf, Confirm(nonce, 0xC00C1E, 6000))
        return self.s.receive(wire.encode(1, Subscribed(nonce, 6000, 1, 8)))

    def test_subscribe_challenge_confirm_subscribed(self):
        ev = self.subscribe()
        self.assertEqual(ev, Subscribed(NONCE, 6000, 1, 8))
        self.assertTrue(self.s.subscribed)
        self.assertEqual(self.s.stats.malformed, 0)

    def test_an_unanswered_subscribe_is_retried(self):
        self.s.tick()
        self.assertEqual(len(sent(self.s)), 1)
        self.clock.now += SUBSCRIBE_RETRY_S * 0.9
        self.s.tick()
        self.assertEqual(sent(self.s), [])
        self.clock.now += SUBSCRIBE_RETRY_S * 0.2
        self.s.tick()
        self.assertEqual([m for _, m in sent(self.s)], [Subscribe(NONCE, 6000)], "a retry keeps the round's nonce")

    def test_renews_at_a_third_of_the_lease_and_reports_the_renewal_once(self):
        self.subscribe()
        self.clock.now += 1.9
        self.s.tick()
        self.assertEqual(sent(self.s), [], "nothing before a third of the 6 s lease")
        self.assertEqual(self.s.next_deadline(), 1002.0)
        self.clock.now += 0.2
        self.s.tick()
        renewal = NONCE + ROUND
        self.assertEqual([m for _, m in sent(self.s)], [Subscribe(renewal, 6000)], "a renewal is a new round")
        self.assertIsNone(self.s.receive(wire.encode(2, Challenge(NONCE, 0xC00C1F, 30000))))
        self.assertEqual(sent(self.s), [], "no Confirm for the previous round's challenge")
        self.s.receive(wire.encode(2, Challenge(renewal, 0xC00C1F, 30000)))
        self.assertEqual([m for _, m in sent(self.s)], [Confirm(renewal, 0xC00C1F, 6000)])
        self.assertIsNone(self.s.receive(wire.encode(3, Subscribed(renewal, 6000, 1, 8))), "a renewal is no event")
        self.assertTrue(self.s.subscribed)
        self.assertEqual(wire.decode(self.s.unsubscribe())[1], Unsubscribe(renewal, 0xC00C1F),
                         "Unsubscribe names the last confirmed round")

    def test_the_lease_expires_when_renewals_go_unanswered(self):
        self.subscribe()
        self.clock.now += 5.9
        self.s.tick()
        self.assertTrue(self.s.subscribed)
        self.clock.now += 0.2
        self.s.tick()
        self.assertFalse(self.s.subscribed)
        self.round = 1
        self.assertEqual(self.subscribe(), Subscribed(NONCE + ROUND, 6000, 1, 8), "subscribing again is an event again")

    def test_refused_waits_before_retrying(self):
        self.s.tick()
        sent(self.s)
        ev = self.s.receive(wire.encode(0, Refused(NONCE, RefuseReason.FULL, 8)))
        self.assertEqual(ev.reason, RefuseReason.FULL)
        self.clock.now += REFUSED_RETRY_S - 0.1
        self.s.tick()
        self.assertEqual(sent(self.s), [])
        self.clock.now += 0.2
        self.s.tick()
        self.assertEqual(len(sent(self.s)), 1)

    def test_replies_for_another_nonce_are_ignored_and_counted(self):
        self.s.tick()
        sent(self.s)
        for m in (Challenge(NONCE + 1, 5, 30000), Subscribed(NONCE + 1, 6000, 1, 8), Refused(NONCE + 1, 1, 8)):
            self.assertIsNone(self.s.receive(wire.encode(0, m)))
        self.assertEqual(sent(self.s), [], "no Confirm for someone else's challenge")
        self.assertFalse(self.s.subscribed)
        self.assertEqual(self.s.stats.malformed, 3)

    def test_requests_are_not_accepted_by_a_client(self):
        for m in (Subscribe(1, 0), Confirm(1, 2, 0), Unsubscribe(1, 2)):
            self.assertIsNone(self.s.receive(wire.encode(0, m)))
        self.assertEqual(self.s.stats.malformed, 3)

    def test_unsubscribe_carries_the_cookie_and_stops_renewing(self):
        self.subscribe()
        raw = self.s.unsubscribe()
        self.assertEqual(wire.decode(raw)[1], Unsubscribe(NONCE, 0xC00C1E))
        self.assertFalse(self.s.subscribed)
        self.clock.now += 100
        self.s.tick()
        self.assertEqual(sent(self.s), [])

    def test_listen_only_sends_nothing(self):
        s = Session(subscribe=False, clock=self.clock)
        s.tick()
        self.assertEqual(s.take_outgoing(), [])
        self.assertIsNone(s.next_deadline())


class ReassemblyTest(unittest.TestCase):
    def setUp(self):
        self.s = Session(nonce=NONCE, clock=FakeClock())

    def feed(self, datagrams):
        return [ev for ev in map(self.s.receive, datagrams) if ev is not None]

    def test_a_split_report_comes_out_whole(self):
        header, targets = frame(5, 50)
        parts = wire.encode_frame_report(0, header, targets)
        self.assertEqual(len(parts), 3)
        events = self.feed(parts)
        self.assertEqual(len(events), 1)
        r = events[0]
        self.assertIsInstance(r, FrameReport)
        self.assertEqual((r.trigger_seq, r.camera_id), (5, 0))
        self.assertEqual(r.targets, targets)
        self.assertEqual((r.header.part_index, r.header.part_count, r.header.total_targets), (2, 3, 50))
        self.assertEqual((self.s.stats.incomplete_frames, self.s.stats.lost_datagrams), (0, 0))

    def test_a_missing_middle_part_drops_the_frame_and_counts_it(self):
        p5 = wire.encode_frame_report(0, *frame(5, 50))
        p6 = wire.encode_frame_report(3, *frame(6, 50))
        events = self.feed([p5[0], p5[2], *p6])
        self.assertEqual([e.trigger_seq for e in events], [6])
        self.assertEqual(len(events[0].targets), 50)
        self.assertEqual(self.s.stats.incomplete_frames, 1)
        self.assertEqual(self.s.stats.lost_datagrams, 1)

    def test_a_missing_first_part_drops_the_frame_and_counts_it(self):
        p5 = wire.encode_frame_report(0, *frame(5, 30))
        p6 = wire.encode_frame_report(2, *frame(6, 3))
        events = self.feed([p5[1], *p6])
        self.assertEqual([e.trigger_seq for e in events], [6])
        self.assertEqual(self.s.stats.incomplete_frames, 1)

    def test_a_missing_last_part_is_counted_when_the_next_frame_starts(self):
        p5 = wire.encode_frame_report(0, *frame(5, 30))
        p6 = wire.encode_frame_report(2, *frame(6, 30))
        events = self.feed([p5[0], *p6])
        self.assertEqual([(e.trigger_seq, len(e.targets)) for e in events], [(6, 30)])
        self.assertEqual(self.s.stats.incomplete_frames, 1)

    def test_cameras_are_reassembled_separately(self):
        a = wire.encode_frame_report(0, *frame(5, 30, camera=0))
        b = wire.encode_frame_report(2, *frame(9, 25, camera=1))
        events = self.feed([a[0], b[0], a[1], b[1]])
        self.assertEqual([(e.camera_id, e.trigger_seq, len(e.targets)) for e in events], [(0, 5, 30), (1, 9, 25)])
        self.assertEqual(self.s.stats.incomplete_frames, 0)

    def test_an_empty_frame_is_one_report(self):
        events = self.feed(wire.encode_frame_report(0, *frame(1, 0)))
        self.assertEqual([(e.trigger_seq, e.targets) for e in events], [(1, [])])


class LossCountingTest(unittest.TestCase):
    def setUp(self):
        self.s = Session(nonce=NONCE, clock=FakeClock())

    def status(self, seq):
        return wire.encode(seq, StatusReport(wire.StatusHeader(0, 1, 8, 0, 0), []))

    def test_gaps_in_the_sequence_are_lost_datagrams(self):
        for seq in (10, 11, 14, 15, 20):
            self.s.receive(self.status(seq))
        self.assertEqual(self.s.stats.lost_datagrams, 2 + 4)
        self.assertEqual(self.s.stats.datagrams, 5)

    def test_the_sequence_wraps_around(self):
        for seq in (0xFFFFFFFE, 0xFFFFFFFF, 0, 2):
            self.s.receive(self.status(seq))
        self.assertEqual(self.s.stats.lost_datagrams, 1)

    def test_a_step_back_is_no_loss(self):
        # As protocol::Client: the late datagram 11 was already counted in the gap 10 -> 12,
        # and the step back to it adds nothing.
        for seq in (10, 12, 11):
            self.s.receive(self.status(seq))
        self.assertEqual(self.s.stats.lost_datagrams, 1)

    def test_end_of_stream_and_status_are_events(self):
        self.assertEqual(self.s.receive(wire.encode(0, EndOfStream(1, 99, 100))), EndOfStream(1, 99, 100))
        self.assertIsInstance(self.s.receive(self.status(1)), StatusReport)


class MalformedTest(unittest.TestCase):
    def test_every_malformed_datagram_is_dropped_and_counted_never_raised(self):
        s = Session(nonce=NONCE, clock=FakeClock())
        rng = random.Random(11)
        valid = [*wire.encode_frame_report(0, *frame(3, 30)), wire.encode(0, EndOfStream(1, 2, 3)),
                 d.datagram(17, d.status_body([d.camera_record()] * 3)), wire.encode(0, Subscribed(NONCE, 1, 1, 1))]
        bad = [b"", b"U", b"\xff" * 2000]
        for _ in range(3000):
            v = bytearray(rng.choice(valid))
            kind = rng.randrange(4)
            if kind == 0:
                v = v[:rng.randrange(len(v))]
            elif kind == 1:
                for _ in range(rng.randint(1, 4)):
                    v[rng.randrange(len(v))] = rng.randrange(256)
            elif kind == 2:
                v = bytes(rng.randrange(256) for _ in range(rng.randrange(1300)))
            else:
                v += bytes(rng.randrange(1, 40))
            bad.append(bytes(v))
        for raw in bad:
            before = (s.stats.malformed, s.stats.datagrams)
            s.receive(raw)  # must not raise
            after = (s.stats.malformed, s.stats.datagrams)
            self.assertNotEqual(before, after, "every datagram is counted, one way or the other")
        self.assertGreater(s.stats.malformed, 1000)

    def test_a_truncated_datagram_counts_as_malformed_not_as_received(self):
        s = Session(nonce=NONCE, clock=FakeClock())
        raw = wire.encode_frame_report(0, *frame(3, 2))[0]
        self.assertIsNone(s.receive(raw[:-4]))
        self.assertIsNone(s.receive(raw[:-4] + struct.pack("<I", 0)[:0]))
        self.assertEqual((s.stats.malformed, s.stats.datagrams), (2, 0))


if __name__ == "__main__":
    unittest.main()
