"""The blocking and the asyncio client over real UDP on loopback, against a fake daemon:
subscribing, reports (split ones too), malformed datagrams dropped and counted (never an
exception out of the iterator), unsubscribing."""

import asyncio
import os
import socket
import tempfile
import time
import unittest

import uvdar
from uvdar import auth, wire
from uvdar.wire import EndOfStream, FrameReport, FrameReportHeader, StatusReport, Subscribed, TargetRecord

from fake_daemon import FakeDaemon

DEADLINE_S = 20.0  # generous: the test waits on what it needs, not on a clock


def report(seq, n):
    h = FrameReportHeader(0, 0, 1, 0, 0, 0, seq, seq, seq, seq, seq)
    return wire.encode_frame_report(0, h, [TargetRecord(i, i, i // 2, 0.5, 1.0, 2.0, (0.0, 0.0, 1.0),
                                                        (1.0, 0.0, 0.0), 9, 0, 3) for i in range(n)])


MALFORMED = [b"", b"junk", wire.encode(0, EndOfStream(0, 1, 1)) + bytes(1300), b"UVDR" + bytes(40), report(1, 2)[0][:-3], wire.encode(0, EndOfStream(0, 1, 1))[:20],
             wire.encode(0, wire.Subscribe(1, 0))]  # a request is nothing a client accepts


class BlockingClientTest(unittest.TestCase):
    def setUp(self):
        self.daemon = FakeDaemon()

    def tearDown(self):
        self.daemon.close()

    def test_subscribes_receives_and_unsubscribes(self):
        with uvdar.Client("127.0.0.1", self.daemon.port, lease_ms=3000) as client:
            event = client.poll(DEADLINE_S)
            self.assertEqual(type(event), Subscribed)
            self.assertTrue(client.subscribed)
            self.daemon.send(MALFORMED, raw=True)
            self.daemon.send(report(7, 45) + report(8, 1) + [wire.encode(0, EndOfStream(0, 8, 2))])
            reports = list(client.frame_reports())  # ends at the end of stream
            self.assertEqual([(r.trigger_seq, len(r.targets)) for r in reports], [(7, 45), (8, 1)])
            self.assertEqual(client.stats.malformed, len(MALFORMED))
            self.assertEqual((client.stats.lost_datagrams, client.stats.incomplete_frames), (0, 0))
            port = client.local_port
        self.assertTrue(self.daemon.wait(lambda d: any(a[1] == port for a in d.unsubscribed)),
                        "closing the client unsubscribes")

    def test_renews_a_short_lease(self):
        # The fake daemon grants 1.5 s: the client must Confirm again within a third of it.
        self.daemon.lease_ms = 1500
        with uvdar.Client("127.0.0.1", self.daemon.port) as client:
            deadline = time.monotonic() + DEADLINE_S
            while self.daemon.confirms < 3 and time.monotonic() < deadline:
                client.poll(0.1)
            self.assertGreaterEqual(self.daemon.confirms, 3)
            self.assertTrue(client.subscribed)

    def test_subscribes_once_the_daemon_comes_up(self):
        port = self.daemon.port
        self.daemon.close()  # nobody there: ICMP port unreachable, ECONNREFUSED
        with uvdar.Client("127.0.0.1", port) as client:
            self.assertIsNone(client.poll(0.3))
            self.daemon = FakeDaemon(port=port)
            self.assertEqual(type(client.poll(DEADLINE_S)), Subscribed)


class ListenOnlyTest(unittest.TestCase):
    def test_receives_a_static_destination_without_subscribing(self):
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        with uvdar.Client(listen_address="127.0.0.1", subscribe=False) as client, sender:
            for d in report(3, 30) + [wire.encode(2, EndOfStream(0, 3, 1))]:
                sender.sendto(d, ("127.0.0.1", client.local_port))
            self.assertEqual([(r.trigger_seq, len(r.targets)) for r in client.frame_reports()], [(3, 30)])
            self.assertFalse(client.subscribed)
            self.assertEqual(client.session.take_outgoing(), [], "listen-only sends nothing")


class AsyncClientTest(unittest.TestCase):
    def setUp(self):
        self.daemon = FakeDaemon()

    def tearDown(self):
        self.daemon.close()

    def test_subscribes_receives_and_unsubscribes(self):
        async def run():
            async with uvdar.aio.connect("127.0.0.1", self.daemon.port, lease_ms=3000) as client:
                event = await client.poll(DEADLINE_S)
                self.assertEqual(type(event), Subscribed)
                self.daemon.send(MALFORMED, raw=True)
                self.daemon.send(report(7, 45) + [wire.encode(0, StatusReport(wire.StatusHeader(0, 1, 8, 5, 0), []))]
                                 + report(8, 0) + [wire.encode(0, EndOfStream(0, 8, 2))])
                got = []
                async for r in client.frame_reports():
                    got.append((r.trigger_seq, len(r.targets)))
                self.assertEqual(got, [(7, 45), (8, 0)])
                self.assertEqual(client.stats.malformed, len(MALFORMED))
                return client.local_port

        port = asyncio.run(asyncio.wait_for(run(), DEADLINE_S * 2))
        self.assertTrue(self.daemon.wait(lambda d: any(a[1] == port for a in d.unsubscribed)))

    def test_poll_times_out_with_none(self):
        async def run():
            client = await uvdar.aio.connect("127.0.0.1", self.daemon.port)
            try:
                self.assertEqual(type(await client.poll(DEADLINE_S)), Subscribed)
                start = time.monotonic()
                self.assertIsNone(await client.poll(0.2))
                self.assertGreaterEqual(time.monotonic() - start, 0.15)
            finally:
                client.close()

        asyncio.run(run())

    def test_close_ends_a_waiting_iteration(self):
        async def run():
            client = await uvdar.aio.connect("127.0.0.1", self.daemon.port)
            self.assertEqual(type(await client.poll(DEADLINE_S)), Subscribed)

            async def drain():
                return [event async for event in client]

            waiting = asyncio.ensure_future(drain())
            await asyncio.sleep(0)  # let it start waiting
            client.close()
            return await asyncio.wait_for(waiting, DEADLINE_S)

        self.assertEqual(asyncio.run(run()), [])


KEY = bytes(range(32))
FORGED = 10 ** 9  # the trigger numbers of the forger's reports


class KeyedClientTest(unittest.TestCase):
    """Protocol 1.2 on real sockets: a fake daemon that seals everything and acts only on
    sealed requests; forged (unsealed, wrong-key) datagrams sent to the client's address."""

    def setUp(self):
        self.daemon = FakeDaemon(key=KEY)
        self.dir = tempfile.TemporaryDirectory(prefix="uvdar-key-")
        self.key_file = os.path.join(self.dir.name, "swarm.key")
        with os.fdopen(os.open(self.key_file, os.O_WRONLY | os.O_CREAT, 0o600), "w") as f:
            f.write(KEY.hex() + "\n")

    def tearDown(self):
        self.daemon.close()
        self.dir.cleanup()

    def test_blocking_client_with_a_key_file_across_renewals_rejecting_forgeries(self):
        self.daemon.lease_ms = 1500  # renewals (new rounds) every 0.5 s while the stream flows
        with uvdar.Client("127.0.0.1", self.daemon.port, key_file=self.key_file) as client:
            self.assertEqual(type(client.poll(DEADLINE_S)), Subscribed)
            forged = [report(FORGED, 1)[0], auth.seal(report(FORGED + 1, 1)[0], auth.AuthKey(bytes(32)), 1)]
            self.daemon.send(forged, raw=True)  # the sender's address is right: only the tag tells
            got = []
            deadline = time.monotonic() + DEADLINE_S
            seq = 0
            while (self.daemon.confirms < 4 or len(got) < 10) and time.monotonic() < deadline:
                self.daemon.send(report(seq, 25))
                seq += 1
                event = client.poll(0.05)
                if isinstance(event, FrameReport):
                    got.append(event.trigger_seq)
            self.assertGreaterEqual(self.daemon.confirms, 4)
            self.assertFalse([t for t in got if t >= FORGED], "no forged report delivered")
            self.assertGreaterEqual(len(got), 10)
            st = client.stats
            self.assertEqual((st.rejected_unauthenticated, st.rejected_wrong_key, st.rejected_bad_tag,
                              st.rejected_replayed), (1, 1, 0, 0))

    def test_asyncio_client_with_key_bytes(self):
        async def run():
            async with uvdar.aio.connect("127.0.0.1", self.daemon.port, key=KEY) as client:
                while not isinstance(await client.poll(DEADLINE_S), Subscribed):
                    pass
                self.daemon.send([report(5, 1)[0]], raw=True)  # unsealed: rejected
                self.daemon.send(report(7, 45) + [wire.encode(0, EndOfStream(0, 7, 1))])
                return [r async for r in client.frame_reports()], client.stats
        reports, st = asyncio.run(asyncio.wait_for(run(), DEADLINE_S))
        self.assertEqual([(r.trigger_seq, len(r.targets)) for r in reports], [(7, 45)])
        self.assertEqual((st.rejected_unauthenticated, st.rejected), (1, 1))

    def test_key_and_key_file_are_exclusive_and_a_bad_file_raises_with_its_error(self):
        with self.assertRaises(ValueError):
            uvdar.Client("127.0.0.1", self.daemon.port, key=KEY, key_file=self.key_file)
        os.chmod(self.key_file, 0o640)
        with self.assertRaisesRegex(uvdar.KeyFileError, "chmod 600"):
            uvdar.Client("127.0.0.1", self.daemon.port, key_file=self.key_file)


if __name__ == "__main__":
    unittest.main()
