"""The client's protocol logic without any I/O: the subscription handshake and its renewal,
reassembly of split frame reports, loss and malformed-datagram counting.

The blocking Client and the asyncio client both drive one Session: they hand it every
received datagram and call tick() when next_deadline() passes; it answers with events and
datagrams to send. Time comes from an injectable clock, so tests run the lease logic
without waiting for it.
"""

from __future__ import annotations

import random
import time
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Union

from . import wire
from .wire import (Challenge, Confirm, EndOfStream, FrameReport, FrameReportPart, MalformedDatagram, MessageType,
                   Refused, StatusReport, Subscribe, Subscribed, Unsubscribe)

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


class _Pending:
    """The frame report of one camera being put together."""

    __slots__ = ("report", "parts_seen")

    def __init__(self, part: FrameReportPart):
        self.report = FrameReport(part.header, list(part.targets))
        self.parts_seen = 1


class Session:
    def __init__(self, lease_ms: int = DEFAULT_LEASE_MS, subscribe: bool = True, nonce: Optional[int] = None,
                 clock: Callable[[], float] = time.monotonic):
        self.lease_ms = lease_ms
        self.subscribing = subscribe
        self.nonce = random.SystemRandom().getrandbits(64) if nonce is None else nonce
        self.cookie = 0
        self.subscribed = False
        self.stats = ClientStats()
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

    def unsubscribe(self) -> bytes:
        """The Unsubscribe datagram (the caller sends it); stops renewing."""
        self.subscribed = False
        self.subscribing = False
        return self._next_datagram(Unsubscribe(self.nonce, self.cookie))

    def receive(self, data: bytes) -> Optional[Event]:
        """One received datagram; the event it completes, if any. Never raises on bad input:
        a malformed datagram is counted in stats.malformed and dropped."""
        try:
            header, message = wire.decode(data)
        except MalformedDatagram:
            self.stats.malformed += 1
            return None
        self.stats.datagrams += 1
        if header.type in (MessageType.FRAME_REPORT, MessageType.STATUS, MessageType.END_OF_STREAM):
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
        return datagram

    def _send_subscribe(self, now: float) -> None:
        self._outbox.append(self._next_datagram(Subscribe(self.nonce, self.lease_ms)))
        self._next_subscribe = now + SUBSCRIBE_RETRY_S

    def _count_loss(self, seq: int) -> None:
        if self._last_rx_seq is not None:
            ahead = (seq - self._last_rx_seq) & 0xFFFFFFFF
            if 1 < ahead < 0x80000000:  # a step back (reordering) is no loss
                self.stats.lost_datagrams += ahead - 1
        self._last_rx_seq = seq

    def _handle(self, m):
        if isinstance(m, Challenge):
            if m.client_nonce != self.nonce or not self.subscribing:
                return False
            self.cookie = m.cookie
            self._outbox.append(self._next_datagram(Confirm(self.nonce, self.cookie, self.lease_ms)))
            return None
        if isinstance(m, Subscribed):
            if m.client_nonce != self.nonce:
                return False
            first = not self.subscribed
            now = self._clock()
            self.subscribed = True
            self._lease_expiry = now + m.lease_ms / 1000.0
            self._next_subscribe = now + m.lease_ms / 3000.0  # renew at a third of the lease
            return m if first else None
        if isinstance(m, Refused):
            if m.client_nonce != self.nonce:
                return False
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
            pending.parts_seen += 1
        if pending.parts_seen == h.part_count:
            self._pending.pop(h.camera_id, None)
            return pending.report
        self._pending[h.camera_id] = pending
        return None


__all__ = ["ClientStats", "Event", "Session", "DEFAULT_LEASE_MS"]
