"""uvicorn's HTTP/1.1 protocol with a deadline for a request's headers.

uvicorn closes an idle keep-alive connection after ``timeout_keep_alive``, but a connection
that sends its headers a byte at a time (slowloris), or connects and sends nothing, is held
forever. Here the headers of each request must be complete within HEADER_SECONDS of the
connection opening or of the previous response ending; else the connection is closed.
(The body and the response are not timed here: streams are long by design.)

Each connection also keeps at most NOTSENT_BYTES in the kernel that its client has not been
sent yet (TCP_NOTSENT_LOWAT). The kernel would otherwise take megabytes (its send buffer
grows to 4 MB) from a stream whose client reads nothing, so the server's sends would go on
completing and the stall watch (app.stalls) would see a stream moving for a long while after
its client stopped. Bytes on their way (within the client's window) are not bounded by it, so
a fast, distant client is not slowed. The connection's socket is put in each request's scope
(``extensions["rl_classroom.socket"]``), for the stall watch to ask the kernel whether the
client has acknowledged anything lately.

With several workers, the command accepts the connections and hands each to the worker that
holds the fewest (:class:`HandedServer` serves them; each worker counts the ones it has closed
in ``closed``, shared with the command).

A chunked response's body messages, but its last, are written as their chunk directly
(:class:`ChunkedCycle`): h11 would make an event of each, run its state machine (a body part
changes no state) and write the same bytes, 17 us of a paced frame's 58 us of sending.
"""

from __future__ import annotations

import asyncio
import socket
from contextlib import suppress

import h11
import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol, RequestResponseCycle

try:  # h11's own (private) writer of chunked bodies: where it is, the fast path applies
    from h11._writers import ChunkedWriter
except ImportError:  # pragma: no cover (another h11: every message goes through h11)
    ChunkedWriter = None

HEADER_SECONDS = 10.0
NOTSENT_BYTES = 64 * 1024
SOCKET = "rl_classroom.socket"  # the scope's extension holding the connection's socket
WRITE = "rl_classroom.write"  # the scope's extension writing a body part at once (BodyWriter)
# A worker's count of the connections it has closed, shared with the command that hands them
# out: (the shared array, this worker's index in it); None with one worker.
closed: tuple | None = None
TCP_NOTSENT_LOWAT = getattr(socket, "TCP_NOTSENT_LOWAT", 25)  # Linux's number (3.12 and later)


class BodyWriter:
    """The scope's ``extensions[WRITE]``: a chunked response's next body part written at once
    by its producer (``write``), where ``ready`` says the server would write it so itself:
    the response begun and not ended, its connection open and not paused, no HEAD. A paced
    stream's frames go this way (app.scheduling.Outlet), rather than each through the app's
    ASGI senders, the middleware's and this cycle's ``send``, which they leave unchanged."""

    __slots__ = ("cycle",)

    def __init__(self, cycle: ChunkedCycle):
        self.cycle = cycle

    def ready(self) -> bool:
        return self.cycle.writes_now()

    def write(self, body: bytes) -> None:
        self.cycle.write_chunk(body)


class ChunkedCycle(RequestResponseCycle):
    """uvicorn's request-response cycle, with a response body's parts (``more_body``) of a
    chunked response written as ``size CRLF data CRLF``, exactly what h11 writes for them
    (and nothing for an empty part, as h11: a zero-size chunk would end the body). The
    start, the last part and anything else go through h11 as before."""

    def writes_now(self) -> bool:
        """Whether a body part (not the last) is written as its chunk directly: h11 sends a
        body only between the response's start and its end (SEND_BODY), chunked."""
        return (self.conn.our_state is h11.SEND_BODY and not self.disconnected
                and not self.flow.write_paused and self.scope["method"] != "HEAD"
                and type(getattr(self.conn, "_writer", None)) is ChunkedWriter)

    def write_chunk(self, body: bytes) -> None:
        """``body`` as its chunk (nothing if it is empty: a zero-size chunk ends the body)."""
        if body:
            self.transport.write(b"%x\r\n%b\r\n" % (len(body), body))

    async def send(self, message) -> None:
        if (message.get("more_body") and message["type"] == "http.response.body"
                and self.writes_now()):
            return self.write_chunk(message.get("body", b""))
        await super().send(message)


class HeaderTimeoutH11Protocol(H11Protocol):
    _header_timer: asyncio.TimerHandle | None = None

    def _arm_header_timer(self) -> None:
        self._cancel_header_timer()
        self._header_timer = self.loop.call_later(HEADER_SECONDS, self._header_deadline)

    def _cancel_header_timer(self) -> None:
        if self._header_timer is not None:
            self._header_timer.cancel()
            self._header_timer = None

    def _header_deadline(self) -> None:
        self._header_timer = None
        waiting = self.conn.their_state is h11.IDLE  # no complete request line + headers
        if waiting and (self.cycle is None or self.cycle.response_complete):
            self.transport.close()

    def connection_made(self, transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        sock = transport.get_extra_info("socket")
        if sock is not None:
            with suppress(OSError):  # not TCP, or a system without it: the kernel's buffer
                sock.setsockopt(socket.IPPROTO_TCP, TCP_NOTSENT_LOWAT, NOTSENT_BYTES)
        self._arm_header_timer()

    def handle_events(self) -> None:
        super().handle_events()
        if self.conn.their_state is not h11.IDLE:
            self._cancel_header_timer()  # the headers are in
        if self.cycle is not None:  # (its task is made, and starts once this returns)
            if type(self.cycle) is RequestResponseCycle:  # the same object, a faster send
                self.cycle.__class__ = ChunkedCycle
            extensions = self.cycle.scope.setdefault("extensions", {})
            extensions.setdefault(SOCKET, self.transport.get_extra_info("socket"))
            if type(self.cycle) is ChunkedCycle:
                extensions.setdefault(WRITE, BodyWriter(self.cycle))

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if not self.transport.is_closing():
            self._arm_header_timer()

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_header_timer()
        super().connection_lost(exc)
        count_closed()


def count_closed() -> None:
    """One more of this worker's connections closed (for the command's choice of worker)."""
    if closed is not None:
        counts, index = closed
        counts[index] += 1  # (this worker alone writes its count)


class HandedServer(uvicorn.Server):
    """uvicorn's server on the connections the command accepted and hands to this worker over
    ``channel`` (a Unix datagram socket: each message carries a connection's descriptor), in
    place of a listening socket of its own. The command hands each new connection to the
    worker that has the fewest open, so a class arriving together is split evenly whatever
    its addresses and ports (the kernel's spread over one listening socket per worker, by a
    hash of each connection's addresses, gave 165 and 135 of 300 students; the busier
    worker's students saw the lag). A worker that is starting finds the connections handed
    to it meanwhile waiting in its channel."""

    def __init__(self, config: uvicorn.Config, channel: socket.socket):
        super().__init__(config)
        self.channel = channel
        self._connecting: set[asyncio.Task] = set()  # (held: the loop keeps tasks weakly)

    async def startup(self, sockets: list[socket.socket] | None = None) -> None:
        await super().startup(sockets=[])
        config, loop = self.config, asyncio.get_running_loop()

        def protocol() -> asyncio.Protocol:  # what uvicorn's own listener makes
            return config.http_protocol_class(config=config, server_state=self.server_state,
                                              app_state=self.lifespan.state)

        self._protocol = protocol
        self.channel.setblocking(False)
        loop.add_reader(self.channel.fileno(), self._take, loop)

    def _take(self, loop: asyncio.AbstractEventLoop) -> None:
        while True:
            try:
                _, fds, _, _ = socket.recv_fds(self.channel, 16, 1)  # (one a message)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # the command's end is gone: it is stopping us too
                loop.remove_reader(self.channel.fileno())
                return
            for fd in fds:
                task = loop.create_task(self._connect(loop, socket.socket(fileno=fd)))
                self._connecting.add(task)
                task.add_done_callback(self._connecting.discard)

    async def _connect(self, loop: asyncio.AbstractEventLoop, sock: socket.socket) -> None:
        try:
            await loop.connect_accepted_socket(self._protocol, sock)
        except OSError:  # closed by its client meanwhile
            sock.close()
            count_closed()

    async def shutdown(self, sockets: list[socket.socket] | None = None) -> None:
        with suppress(ValueError, OSError):  # (stop taking connections first)
            asyncio.get_running_loop().remove_reader(self.channel.fileno())
        await super().shutdown(sockets=sockets)
