"""A streaming response that ends when its client has read nothing for RLC_STALL_SECONDS."""

from __future__ import annotations

import array
import asyncio
import fcntl
import logging
import socket
import struct
import termios
from collections.abc import AsyncIterator

import anyio
from fastapi.responses import StreamingResponse

from app.serving import SOCKET

log = logging.getLogger("rl_classroom.streaming")

BYTES_ACKED = 120  # struct tcp_info's tcpi_bytes_acked (a u64; Linux 4.1 and later)


class Acknowledged:
    """When the client last made progress as the kernel sees it: acknowledged bytes, or had
    nothing waiting for it. Without a socket (or off Linux), always now: the watch then goes
    by the server's sends alone."""

    def __init__(self, sock, now: float):
        self.sock, self.since, self.acked = sock, now, -1

    def progress(self, now: float) -> float:
        if self.sock is None:
            return now
        try:
            waiting = array.array("i", [0])
            fcntl.ioctl(self.sock.fileno(), termios.TIOCOUTQ, waiting)  # SIOCOUTQ
            info = self.sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_INFO, BYTES_ACKED + 8)
            (acked,) = struct.unpack_from("<Q", info, BYTES_ACKED)
        except (OSError, AttributeError, struct.error):
            self.sock = None  # not a TCP socket here, or not Linux
            return now
        if waiting[0] == 0 or acked != self.acked:
            self.since, self.acked = now, acked
        return self.since


class RunStream(StreamingResponse):
    """A streaming response that gives up on a client that stopped reading.

    The server's ``send`` waits while the connection's write buffer is full (uvicorn's flow
    control), so a send that has not completed after ``stall_seconds`` means the client has
    read nothing for that long: the response ends there (the server closes the connection)
    and the stream's generator is closed, which frees the run and its slot. A watch that
    looks a few times per ``stall_seconds`` (and at least twice a second) does that, not a
    timeout around each send (a paced class makes thousands of sends a second).

    A send completes once the kernel has the bytes, so a paced stream (a few kB a second)
    would take minutes to fill even a bounded buffer (app.serving) of a client that reads
    nothing. Where the server put the connection's socket in the scope, the watch also asks
    the kernel (Linux): bytes waiting for the client that it has acknowledged none of for
    ``stall_seconds`` end the stream too.
    """

    def __init__(self, content: AsyncIterator[bytes], *, stall_seconds: float,
                 media_type: str, headers: dict[str, str] | None = None, outlet=None):
        super().__init__(content, media_type=media_type, headers=headers)
        self.stall_seconds = stall_seconds
        self.outlet = outlet  # app.scheduling.Outlet: its frames written at once, in this scope

    async def __call__(self, scope, receive, send) -> None:
        self.socket = scope.get("extensions", {}).get(SOCKET)
        if self.outlet is not None:
            self.outlet.scope = scope
        await super().__call__(scope, receive, send)

    async def stream_response(self, send) -> None:
        loop = asyncio.get_running_loop()
        sending: list[float | None] = [None]  # when the send in progress began
        stalled = False
        kernel = Acknowledged(getattr(self, "socket", None), loop.time())

        async def watched(message) -> None:
            sending[0] = loop.time()
            await send(message)
            sending[0] = None

        def look() -> None:
            nonlocal stalled, timer
            began, now = sending[0], loop.time()
            if ((began is not None and now - began >= self.stall_seconds)
                    or now - kernel.progress(now) >= self.stall_seconds):
                stalled = True
                scope.cancel()
            else:
                timer = loop.call_later(every, look)

        # Each look dates the kernel's progress: looking at least twice a second keeps a
        # stall's end within half a second of its RLC_STALL_SECONDS.
        every = max(0.01, min(self.stall_seconds / 4, 0.5))
        try:
            with anyio.CancelScope() as scope:
                timer = loop.call_later(every, look)
                try:
                    await super().stream_response(watched)
                finally:
                    timer.cancel()
            if stalled:
                log.info("a client read nothing for %g s: its stream ends "
                         "(RLC_STALL_SECONDS)", self.stall_seconds)
        finally:
            await self.body_iterator.aclose()
