"""Blocking client: a UDP socket driving a Session.

    with uvdar.Client("127.0.0.1", 24900) as client:
        for report in client.frame_reports():
            ...
"""

from __future__ import annotations

import socket
import time
from typing import Iterator, Optional, Union

from .auth import AuthKey, load_key_file
from .session import DEFAULT_LEASE_MS, ClientStats, Event, Session
from .wire import DEFAULT_PORT, MAX_DATAGRAM, EndOfStream, FrameReport

RECEIVE_BUFFER_BYTES = 1 << 20  # a burst of split reports must not overflow the socket


def resolve_ipv4(host: str) -> str:
    try:
        return socket.gethostbyname(host)
    except OSError as e:
        raise OSError("daemon host '%s' has no IPv4 address (%s): give a numeric IPv4 address or a name that "
                      "resolves to one" % (host, e.strerror or e)) from None


def resolve_key(key: Optional[Union[AuthKey, bytes]], key_file: Optional[str]) -> Optional[AuthKey]:
    """The swarm key from key= (32 bytes) or key_file= (checked as uvdar-listen --key-file
    checks it: uvdar.auth.KeyFileError otherwise); None without either."""
    if key is not None and key_file is not None:
        raise ValueError("give key= or key_file=, not both")
    if key_file is not None:
        return load_key_file(key_file)
    return None if key is None else (key if isinstance(key, AuthKey) else AuthKey(key))


def open_socket(listen_address: str, listen_port: int, multicast_group: str, daemon: Optional[tuple]) -> socket.socket:
    """The client's UDP socket: bound, joined to the multicast group if any, and connected to
    the daemon when subscribing (so that nobody else's datagrams get in)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        try:
            sock.bind((listen_address, listen_port))
        except OSError as e:
            raise OSError(e.errno, "bind %s:%d: %s" % (listen_address, listen_port, e.strerror)) from None
        if multicast_group:
            mreq = socket.inet_aton(multicast_group) + socket.inet_aton("0.0.0.0")
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, mreq)
        if daemon is not None:
            sock.connect(daemon)
        sock.setblocking(False)
        return sock
    except BaseException:
        sock.close()
        raise


class Client:
    """Subscribes to a uvdar-rx daemon and yields its reports.

    host, port: the daemon. lease_ms: the lease asked for, renewed at a third of it.
    subscribe=False only listens (a static destination in the daemon's config, or a
    multicast group with multicast_group). key (32 bytes) or key_file (the daemon's
    [auth] key_file): seal every request and accept only datagrams sealed with that key,
    of the current session and fresh (protocol 1.2); rejects are counted in stats. Used
    from one thread.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, *, lease_ms: int = DEFAULT_LEASE_MS,
                 subscribe: bool = True, listen_address: str = "0.0.0.0", listen_port: int = 0,
                 multicast_group: str = "", key: Optional[Union[AuthKey, bytes]] = None,
                 key_file: Optional[str] = None):
        self.daemon = (resolve_ipv4(host), port)
        key = resolve_key(key, key_file)
        # The request session is CLOCK_REALTIME now, as the socket opens (protocol::Client::open).
        self.session = Session(lease_ms=lease_ms, subscribe=subscribe, key=key)
        self._sock = open_socket(listen_address, listen_port, multicast_group, self.daemon if subscribe else None)
        self._closed = False

    @property
    def stats(self) -> ClientStats:
        return self.session.stats

    @property
    def subscribed(self) -> bool:
        return self.session.subscribed

    @property
    def local_port(self) -> int:
        return self._sock.getsockname()[1]

    def fileno(self) -> int:
        return self._sock.fileno()

    def poll(self, timeout: float) -> Optional[Event]:
        """The next event within `timeout` seconds, or None. Meanwhile answers the daemon's
        challenge and renews the subscription."""
        deadline = time.monotonic() + timeout
        while True:
            self.session.tick()
            self._flush()
            now = time.monotonic()
            wait = deadline - now
            renew_at = self.session.next_deadline()
            if renew_at is not None:
                wait = min(wait, renew_at - now + 0.001)
            self._sock.settimeout(max(0.0, wait))
            try:
                data = self._sock.recv(MAX_DATAGRAM + 1)  # one more byte: an oversized datagram shows
            except (socket.timeout, BlockingIOError, InterruptedError):
                data = None
            except ConnectionRefusedError:  # the daemon is not up (yet): the retries handle it
                data = None
            if data is not None:
                event = self.session.receive(data)
                self._flush()
                if event is not None:
                    return event
            if time.monotonic() >= deadline:
                return None

    def events(self, poll_interval: float = 0.2) -> Iterator[Event]:
        """Every event, for as long as the client is open."""
        while not self._closed:
            event = self.poll(poll_interval)
            if event is not None:
                yield event

    __iter__ = events

    def frame_reports(self) -> Iterator[FrameReport]:
        """Frame reports, until a replay camera's EndOfStream arrives."""
        for event in self.events():
            if isinstance(event, FrameReport):
                yield event
            elif isinstance(event, EndOfStream):
                return

    def unsubscribe(self) -> None:
        """Tells the daemon to stop streaming to us (best effort: UDP)."""
        if not self._closed and self.session.subscribing:
            self._send(self.session.unsubscribe())

    def close(self) -> None:
        if self._closed:
            return
        if self.session.subscribed:
            self.unsubscribe()
        self._closed = True
        self._sock.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _flush(self) -> None:
        for datagram in self.session.take_outgoing():
            self._send(datagram)

    def _send(self, datagram: bytes) -> None:
        try:
            self._sock.send(datagram)
        except (ConnectionRefusedError, BlockingIOError, InterruptedError):
            pass  # ICMP from a daemon not up yet, or a full buffer: the retries handle it


__all__ = ["Client", "open_socket", "resolve_key"]
