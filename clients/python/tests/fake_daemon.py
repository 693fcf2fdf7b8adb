"""A stand-in for uvdar-rx on loopback for the client tests: it runs the subscription
handshake (Subscribe -> Challenge -> Confirm -> Subscribed, Unsubscribe) like the daemon
and sends whatever datagrams a test gives it to every subscriber, each with its own
sequence counter. With a key (protocol 1.2) it acts only on requests sealed with it and seals
everything it sends: replies with session 0, each subscriber's stream with that subscriber's
session (named in its Subscribed) and sequence numbers."""

import socket
import struct
import threading
import time

from uvdar import auth, wire
from uvdar.wire import Challenge, Confirm, MalformedDatagram, Subscribe, Subscribed, Unsubscribe


class FakeDaemon:
    def __init__(self, lease_ms=None, cookie=0x5EC2E7, port=0, key=None):
        self.key = None if key is None else auth.as_key(key)
        self.sessions = {}  # address -> the session its stream is sealed with (with a key)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.lease_ms = lease_ms
        self.cookie = cookie
        self.subscribers = {}  # address -> next sequence number
        self.confirms = 0
        self.unsubscribed = []
        self._lock = threading.Condition()
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop:
            try:
                data, addr = self.sock.recvfrom(2048)
            except (socket.timeout, OSError):
                continue
            try:
                h, m = wire.decode(data)
            except MalformedDatagram:
                continue
            if self.key is not None and auth.verify(h, data, self.key)[0] is not auth.AuthResult.OK:
                continue
            with self._lock:
                if isinstance(m, Subscribe):
                    self.sock.sendto(self._seal(wire.encode(0, Challenge(m.client_nonce, self.cookie, 30000)), 0), addr)
                elif isinstance(m, Confirm) and m.cookie == self.cookie:
                    self.confirms += 1
                    self.subscribers.setdefault(addr, 0)
                    session = self.sessions.setdefault(addr, time.time_ns()) if self.key is not None else 0
                    lease = self.lease_ms if self.lease_ms is not None else (m.lease_ms or 5000)
                    self.sock.sendto(self._seal(wire.encode(0, Subscribed(m.client_nonce, lease, len(self.subscribers), 8,
                                                                          session)), 0), addr)
                elif isinstance(m, Unsubscribe) and m.cookie == self.cookie:
                    self.subscribers.pop(addr, None)
                    self.unsubscribed.append(addr)
                self._lock.notify_all()

    def _seal(self, datagram, session):
        return datagram if self.key is None else auth.seal(datagram, self.key, session)

    def wait(self, predicate, timeout=20.0):
        """Waits until predicate(self) holds (under the lock); False on timeout."""
        deadline = time.monotonic() + timeout
        with self._lock:
            while not predicate(self):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._lock.wait(left)
            return True

    def send(self, datagrams, raw=False):
        """Sends each datagram to every subscriber; its sequence number is rewritten per
        subscriber unless raw (a malformed datagram may not even have one)."""
        with self._lock:
            for addr in list(self.subscribers):
                for d in datagrams:
                    if not raw and len(d) >= 16:
                        seq = self.subscribers[addr]
                        self.subscribers[addr] = (seq + 1) & 0xFFFFFFFF
                        d = d[:12] + struct.pack("<I", seq) + d[16:]
                        if self.key is not None:
                            d = self._seal(d, self.sessions[addr])
                    self.sock.sendto(d, addr)

    def close(self):
        self._stop = True
        self._thread.join()
        self.sock.close()
