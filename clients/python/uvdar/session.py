"""The client's protocol logic without any I/O: the subscription handshake and its renewal,
reassembly of split frame reports, loss and malformed-datagram counting.

The blocking Client and the asyncio client both drive one Session: they hand it every
received datagram and call tick() when next_deadline() passes; it answers with events and
datagrams to send. Time comes from an injectable clock, so tests run the lease logic
without waiting for it.

With a swarm key (protocol 1.2) it seals every request and drops every received datagram
that is not sealed with the key, not of the current session or not fresh, step for step as
protocol/client.cpp does (docs/protocol.md, "Authentication (1.2)").
"""

from __future__ import annotations

import random
import time
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Union

from . import auth, wire
from .auth import AuthKey, AuthResult, ReplayWindow
from .wire import (Challenge, Confirm, EndOfStream, FrameReport, FrameReportPart, MalformedDatagram, MessageType,
                   Refused, RefuseReason, StatusReport, Subscribe, Subscribed, Unsubscribe)

Event = Union[FrameReport, StatusReport, EndOfStream, Subscribed, Refused]

SUBSCRIBE_RETRY_S = 0.5  # an unanswered Subscribe is sent again after this
REFUSED_RETRY_S = 2.0  # after a Refused, the next try waits this long
DEFAULT_LEASE_MS = 10_000


@dataclass
class ClientStats:
    datagrams: int = 0  # well-formed datagrams received
    lost_datagrams: int = 0  # gaps in the daemon's per-subscriber sequence
    malformed: int = 0  # dropped: not protocol v1, or not something a client accepts
    incomplete_frames: int = 0  # frame reports missing a part (dropped)
    # With a key: datagrams dropped before decoding (counted in `datagrams` and nowhere else
    # above; none reaches the caller). The names of protocol::ClientStats.
    rejected_unauthenticated: int = 0  # no trailer
    rejected_wrong_key: int = 0  # sealed with another key id
    rejected_bad_tag: int = 0  # our key id, wrong tag: forged or corrupted
    rejected_replayed: int = 0  # seen before, too old, or of another session
    # Unauthenticated Refused (authentication required) answers: the daemon did not accept our
    # tag (another key?) or, without a key, the daemon requires one.
    auth_refusals: int = 0

    @property
    def rejected(self) -> int:
        return self.rejected_unauthenticated + self.rejected_wrong_key + self.rejected_bad_tag + self.rejected_replayed


class _Pending:
    """The frame report of one camera being put together."""

    __slots__ = ("report", "parts_seen")

    def __init__(self, part: FrameReportPart):
        self.report = FrameReport(part.header, list(part.targets), list(part.drones), list(part.messages),
                                  part.messages_dropped)
        self.parts_seen = 1


_STREAMED = (MessageType.FRAME_REPORT, MessageType.STATUS, MessageType.END_OF_STREAM)


def _random_nonce() -> int:
    return random.SystemRandom().getrandbits(64)


class Session:
    """nonce: the first round's nonce (default: drawn from `nonces`); every later round
    draws a fresh one from `nonces` (random by default; a test injects its own). key: the swarm key (uvdar.auth.AuthKey or 32 bytes): seal
    requests, accept only datagrams sealed with it. request_session: what requests are sealed
    with (default: CLOCK_REALTIME in ns now, so a later client seals with a larger one)."""

    def __init__(self, lease_ms: int = DEFAULT_LEASE_MS, subscribe: bool = True, nonce: Optional[int] = None,
                 clock: Callable[[], float] = time.monotonic, key: Optional[Union[AuthKey, bytes]] = None,
                 request_session: Optional[int] = None, nonces: Callable[[], int] = _random_nonce):
        self.lease_ms = lease_ms
        self.subscribing = subscribe
        self._nonces = nonces
        # A fresh nonce per subscription round (Subscribe, Challenge, Confirm, Subscribed): a
        # reply is bound to the round that asked for it, so no old one can be replayed.
        self.nonce = nonces() if nonce is None else nonce
        self._first_nonce_given = True  # this one opens the first round
        self._round_open = False
        self.cookie = 0
        # The last confirmed round's, for Unsubscribe (the daemon checks them against its entry).
        self.confirmed_nonce = 0
        self.confirmed_cookie = 0
        self.subscribed = False
        self.stats = ClientStats()
        self.key = None if key is None else auth.as_key(key)
        self.request_session = time.time_ns() if request_session is None else request_session
        self._rx_window = ReplayWindow()  # the daemon's stream to us
        self._clock = clock
        self._tx_seq = 0
        self._last_rx_seq: Optional[int] = None
        self._next_subscribe = clock()  # the first Subscribe goes out on the first tick()
        self._lease_expiry = 0.0
        self._pending: Dict[int, _Pending] = {}
        self._outbox: List[bytes] = []

    # ---- driving it ---------------------------------------------------------------------

    def next_deadline(self) -> Optional[float]:
        """When tick() has something to do (clock time), or None when not subscribing."""
        return self._next_subscribe if self.subscribing else None

    def tick(self) -> None:
        """Lease bookkeeping: expires the lease, (re)sends a Subscribe when due."""
        if not self.subscribing:
            return
        now = self._clock()
        if self.subscribed and now >= self._lease_expiry:
            self.subscribed = False
        if now >= self._next_subscribe:
            self._send_subscribe(now)

    def take_outgoing(self) -> List[bytes]:
        """Datagrams to send to the daemon, oldest first."""
        out, self._outbox = self._outbox, []
        return out

    @property
    def stream_session(self) -> int:
        """With a key: the daemon's session whose stream we accept (0 = none yet)."""
        return self._rx_window.session if self._rx_window.has_session else 0

    def unsubscribe(self) -> bytes:
        """The Unsubscribe datagram (the caller sends it); stops renewing."""
        self.subscribed = False
        self.subscribing = False
        return self._next_datagram(Unsubscribe(self.confirmed_nonce, self.confirmed_cookie))

    def receive(self, data: bytes) -> Optional[Event]:
        """One received datagram; the event it completes, if any. Never raises on bad input:
        a malformed datagram is counted in stats.malformed and dropped; with a key, one that is
        not authentic is counted in stats.rejected_* and dropped."""
        try:
            header, body = wire.parse_header(data)
        except MalformedDatagram:
            self.stats.malformed += 1
            return None
        if self.key is not None and not self._authentic(header, data, body):
            self.stats.datagrams += 1  # a rejected datagram counts here and in its rejected_* only
            return None
        try:
            message = wire.decode_body(header, body)
        except MalformedDatagram:
            self.stats.malformed += 1
            return None
        self.stats.datagrams += 1
        if header.type in _STREAMED:
            self._count_loss(header.sequence)
        event = self._handle(message)
        if event is False:  # not something a client accepts (a request, another client's reply)
            self.stats.malformed += 1
            return None
        return event

    # ---- internals ----------------------------------------------------------------------

    def _next_datagram(self, message) -> bytes:
        datagram = wire.encode(self._tx_seq, message)
        self._tx_seq = (self._tx_seq + 1) & 0xFFFFFFFF
        if self.key is not None:
            datagram = auth.seal(datagram, self.key, self.request_session)
        return datagram

    def _send_subscribe(self, now: float) -> None:
        if not self._round_open:  # retries of an unanswered round keep its nonce (a slow link)
            if self._first_nonce_given:
                self._first_nonce_given = False  # the nonce given to __init__ opens the first round
            else:
                self.nonce = self._nonces()
            self._round_open = True
        self._outbox.append(self._next_datagram(Subscribe(self.nonce, self.lease_ms)))
        self._next_subscribe = now + SUBSCRIBE_RETRY_S

    def _authentic(self, header, data: bytes, body) -> bool:
        """With a key: tag, session and sequence number of a parsed datagram; counts a reject."""
        result, session = auth.verify(header, data, self.key)
        if result is AuthResult.UNAUTHENTICATED:
            self.stats.rejected_unauthenticated += 1
            if header.type == MessageType.REFUSED:
                try:
                    if wire.decode_refused(body).reason == RefuseReason.AUTH_REQUIRED:
                        self.stats.auth_refusals += 1
                except MalformedDatagram:
                    pass
            return False
        if result is AuthResult.WRONG_KEY:
            self.stats.rejected_wrong_key += 1
            return False
        if result is AuthResult.BAD_TAG:
            self.stats.rejected_bad_tag += 1
            return False
        if header.type not in _STREAMED:
            return True  # replies: fresh by the round's nonce, checked where they are handled
        # The stream: of the session the daemon named in our round's Subscribed (subscribed),
        # or, listening only, of the newest session seen (sessions are the daemon's clock at
        # the stream's start: an older one is a replay).
        w = self._rx_window
        if not self.subscribing and (not w.has_session or session > w.session):
            w.reset(session)
            self._last_rx_seq = None
        if not w.has_session or session != w.session or not w.accept(header.sequence):
            self.stats.rejected_replayed += 1
            return False
        return True

    def _count_loss(self, seq: int) -> None:
        if self._last_rx_seq is not None:
            ahead = (seq - self._last_rx_seq) & 0xFFFFFFFF
            if 1 < ahead < 0x80000000:  # a step back (reordering) is no loss
                self.stats.lost_datagrams += ahead - 1
        self._last_rx_seq = seq

    def _handle(self, m):
        if isinstance(m, Challenge):
            if m.client_nonce != self.nonce:
                return False
            if not self._round_open:
                return None  # a late or repeated answer to a finished round
            self.cookie = m.cookie
            self._outbox.append(self._next_datagram(Confirm(self.nonce, self.cookie, self.lease_ms)))
            return None
        if isinstance(m, Subscribed):
            if m.client_nonce != self.nonce:
                return False
            if not self._round_open:
                return None  # a late or repeated answer to a finished round
            self._round_open = False
            self.confirmed_nonce = self.nonce
            self.confirmed_cookie = self.cookie
            # A new session: the daemon restarted or our lease had run out; its sequence
            # numbers start again. This Subscribed answers our round (its nonce): no replay.
            if self.key is not None and (not self._rx_window.has_session or self._rx_window.session != m.session):
                self._rx_window.reset(m.session)
                self._last_rx_seq = None
            first = not self.subscribed
            now = self._clock()
            self.subscribed = True
            self._lease_expiry = now + m.lease_ms / 1000.0
            self._next_subscribe = now + m.lease_ms / 3000.0  # renew at a third of the lease
            return m if first else None
        if isinstance(m, Refused):
            if m.client_nonce != self.nonce:
                return False
            if m.reason == RefuseReason.AUTH_REQUIRED:
                self.stats.auth_refusals += 1
            self._round_open = False
            self.subscribed = False
            self._next_subscribe = self._clock() + REFUSED_RETRY_S
            return m
        if isinstance(m, (StatusReport, EndOfStream)):
            return m
        if isinstance(m, FrameReportPart):
            return self._reassemble(m)
        return False

    def _reassemble(self, part: FrameReportPart) -> Optional[FrameReport]:
        # Parts of a frame are sent back to back: one frame per camera is in progress at most.
        h = part.header
        pending = self._pending.get(h.camera_id)
        if pending is not None and pending.report.header.trigger_seq != h.trigger_seq:
            self.stats.incomplete_frames += 1  # the rest of the previous frame never came
            pending = None
            del self._pending[h.camera_id]
        if pending is None:
            if h.part_index != 0:  # the first part of this frame was lost
                self.stats.incomplete_frames += 1
                return None
            pending = _Pending(part)
        else:
            pending.report.header = h
            pending.report.targets.extend(part.targets)
            pending.report.drones.extend(part.drones)
            pending.report.messages.extend(part.messages)
            if part.messages:
                pending.report.messages_dropped = part.messages_dropped
            pending.parts_seen += 1
        if pending.parts_seen == h.part_count:
            self._pending.pop(h.camera_id, None)
            return pending.report
        self._pending[h.camera_id] = pending
        return None


__all__ = ["ClientStats", "Event", "Session", "DEFAULT_LEASE_MS"]
