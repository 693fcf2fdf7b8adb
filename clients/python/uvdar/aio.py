"""asyncio client: the same Session as the blocking Client, on an asyncio datagram endpoint.

    async with uvdar.aio.connect("127.0.0.1", 24900) as client:   # or: client = await connect(...)
        async for report in client.frame_reports():
            ...
"""

from __future__ import annotations

import asyncio
import socket
import time
from typing import AsyncIterator, Optional

from .client import open_socket, resolve_key
from .session import DEFAULT_LEASE_MS, ClientStats, Event, Session
from .wire import DEFAULT_PORT, EndOfStream, FrameReport

_IDLE_TICK_S = 1.0  # when not subscribing there is nothing to renew; just look again later
_CLOSED = object()  # queued by close(): wakes whoever waits for an event


class _Protocol(asyncio.DatagramProtocol):
    def __init__(self, client: "AsyncClient"):
        self._client = client

    def datagram_received(self, data: bytes, addr) -> None:
        self._client._received(data)

    def error_received(self, exc: Exception) -> None:
        pass  # ECONNREFUSED while the daemon is not up: the Subscribe retries handle it


class AsyncClient:
    """Create with `await uvdar.aio.connect(...)` (same arguments as uvdar.Client)."""

    def __init__(self, session: Session, sock: socket.socket):
        self.session = session
        self._sock = sock
        self._events: "asyncio.Queue[Event]" = asyncio.Queue()
        self._transport: Optional[asyncio.DatagramTransport] = None
        self._maintenance: Optional[asyncio.Task] = None
        self._closed = False

    async def _start(self) -> None:
        loop = asyncio.get_running_loop()
        self._transport, _ = await loop.create_datagram_endpoint(lambda: _Protocol(self), sock=self._sock)
        self._maintenance = loop.create_task(self._maintain())

    @property
    def stats(self) -> ClientStats:
        return self.session.stats

    @property
    def subscribed(self) -> bool:
        return self.session.subscribed

    @property
    def local_port(self) -> int:
        return self._sock.getsockname()[1]

    async def poll(self, timeout: Optional[float] = None) -> Optional[Event]:
        """The next event, or None after `timeout` seconds (None: wait for ever)."""
        if self._closed:
            return None
        try:
            event = await asyncio.wait_for(self._events.get(), timeout)
        except asyncio.TimeoutError:
            return None
        return None if event is _CLOSED else event

    def __aiter__(self) -> "AsyncClient":
        return self

    async def __anext__(self) -> Event:
        if self._closed:
            raise StopAsyncIteration
        event = await self._events.get()
        if event is _CLOSED:
            raise StopAsyncIteration
        return event

    async def frame_reports(self) -> AsyncIterator[FrameReport]:
        """Frame reports, until a replay camera's EndOfStream arrives."""
        async for event in self:
            if isinstance(event, FrameReport):
                yield event
            elif isinstance(event, EndOfStream):
                return

    def unsubscribe(self) -> None:
        if not self._closed and self.session.subscribing:
            self._send(self.session.unsubscribe())

    def close(self) -> None:
        if self._closed:
            return
        if self.session.subscribed:
            self.unsubscribe()
        self._closed = True
        self._events.put_nowait(_CLOSED)
        if self._maintenance is not None:
            self._maintenance.cancel()
        if self._transport is not None:
            self._transport.close()
        else:
            self._sock.close()

    async def __aenter__(self) -> "AsyncClient":
        return self

    async def __aexit__(self, *exc) -> None:
        self.close()

    def _received(self, data: bytes) -> None:
        event = self.session.receive(data)
        self._flush()
        if event is not None:
            self._events.put_nowait(event)

    async def _maintain(self) -> None:
        loop = asyncio.get_running_loop()
        while True:
            self.session.tick()
            self._flush()
            due = self.session.next_deadline()
            delay = _IDLE_TICK_S if due is None else max(0.0, due - time.monotonic()) + 0.001
            await asyncio.sleep(delay)

    def _flush(self) -> None:
        for datagram in self.session.take_outgoing():
            self._send(datagram)

    def _send(self, datagram: bytes) -> None:
        if self._transport is not None and not self._transport.is_closing():
            self._transport.sendto(datagram)


async def _connect(host: str, port: int, lease_ms: int, subscribe: bool, listen_address: str, listen_port: int,
                   multicast_group: str, key, key_file) -> AsyncClient:
    key = resolve_key(key, key_file)
    loop = asyncio.get_running_loop()
    infos = await loop.getaddrinfo(host, port, family=socket.AF_INET, type=socket.SOCK_DGRAM)
    daemon = infos[0][4]
    sock = open_socket(listen_address, listen_port, multicast_group, daemon if subscribe else None)
    client = AsyncClient(Session(lease_ms=lease_ms, subscribe=subscribe, key=key), sock)
    await client._start()
    return client


class _Connecting:
    """What connect() returns: await it for the client, or use it in `async with`."""

    def __init__(self, coro):
        self._coro = coro
        self._client: Optional[AsyncClient] = None

    def __await__(self):
        return self._coro.__await__()

    async def __aenter__(self) -> AsyncClient:
        self._client = await self._coro
        return self._client

    async def __aexit__(self, *exc) -> None:
        if self._client is not None:
            self._client.close()


def connect(host: str = "127.0.0.1", port: int = DEFAULT_PORT, *, lease_ms: int = DEFAULT_LEASE_MS,
            subscribe: bool = True, listen_address: str = "0.0.0.0", listen_port: int = 0,
            multicast_group: str = "", key=None, key_file: Optional[str] = None) -> _Connecting:
    """An AsyncClient subscribing to the daemon at host:port (arguments as uvdar.Client):
    `client = await connect(...)` or `async with connect(...) as client`."""
    return _Connecting(_connect(host, port, lease_ms, subscribe, listen_address, listen_port, multicast_group, key,
                                key_file))


__all__ = ["AsyncClient", "connect"]
