"""Gzip for pages, JSON, NDJSON and the event stream, flushed per message so streams stay live.

Starlette's ``GZipMiddleware`` leaves ``text/event-stream`` alone and buffers small bodies;
a run's stream is most of what a class downloads (a comparison page's two streams are
1.5 MB), so it is compressed here too, with a sync flush after every ASGI body message: each
frame the app sends reaches the browser as soon as it is sent, decodable on its own.
"""

from __future__ import annotations

import zlib

from app.serving import WRITE

COMPRESSIBLE = ("text/", "application/json", "application/x-ndjson", "application/problem+json")
MIN_SIZE = 256  # a whole body shorter than this goes as it is: gzip's 18 bytes outweigh it
LEVEL = 6
# A body sent in messages (a stream) is compressed as it goes, one compressor per stream for
# its whole life, sync-flushed after every message. On a class's server the CPU runs out long
# before a classroom's network does, and the streams' compression was a fifth of a paced
# student's server CPU with zlib: so a stream is compressed by ISA-L's deflate (the ``isal``
# package, Intel's library: the same gzip format, any browser's inflate reads it) at its level
# 1. 150 paced streams' compressors side by side, a 3.7 kB frame each in turn: zlib at
# its level 2 (16 kB window, memLevel 5, its cheapest settings for these frames) 51-55 us a
# frame, ISA-L 18-19 us, for the same bytes (938 against 933 a frame). Where ``isal`` cannot be
# imported (a platform without its wheel), zlib with those settings. Whole bodies keep zlib at
# LEVEL (a page or a result is compressed once, and ISA-L stops at level 3).
try:
    from isal import isal_zlib as _isal
except ImportError:  # pragma: no cover (isal is a dependency; a platform without its wheel)
    _isal = None
STREAM_LEVEL = 1  # ISA-L's (0-3)
ZLIB_STREAM = (2, zlib.DEFLATED, 16 + 14, 5)  # the fallback: level, method, wbits, memLevel


def stream_compressor():
    """A compressor for a stream's messages (gzip, flushed with Z_SYNC_FLUSH after each)."""
    if _isal is not None:
        return _isal.compressobj(STREAM_LEVEL, _isal.DEFLATED, 16 + 15)
    return zlib.compressobj(*ZLIB_STREAM)


def accepts_gzip(accept_encoding: str) -> bool:
    """Whether an ``Accept-Encoding`` value takes gzip (``gzip;q=0`` refuses it)."""
    for item in accept_encoding.lower().split(","):
        coding, _, params = item.strip().partition(";")
        if coding.strip() in ("gzip", "x-gzip", "*"):
            q = params.strip()
            if q.startswith("q="):
                try:
                    return float(q[2:]) > 0
                except ValueError:
                    return False
            return True
    return False


def _with_vary(headers: list[tuple[bytes, bytes]]) -> list[tuple[bytes, bytes]]:
    for i, (name, value) in enumerate(headers):
        if name.lower() == b"vary":
            if b"accept-encoding" in value.lower() or value.strip() == b"*":
                return headers
            return [*headers[:i], (name, value + b", Accept-Encoding"), *headers[i + 1:]]
    return [*headers, (b"vary", b"Accept-Encoding")]


class CompressedWriter:
    """The server's BodyWriter (app.serving) for a compressed stream: each part goes through
    the stream's compressor (sync-flushed, as Gzip does it), in order with the parts Gzip
    compresses."""

    __slots__ = ("writer", "compressor")

    def __init__(self, writer, compressor) -> None:
        self.writer, self.compressor = writer, compressor

    def ready(self) -> bool:
        return self.writer.ready()

    def write(self, body: bytes) -> None:
        if body:
            self.writer.write(self.compressor.compress(body)
                              + self.compressor.flush(zlib.Z_SYNC_FLUSH))


class Gzip:
    """Pure ASGI middleware: it only rewrites what the app sends (``receive`` is the server's,
    so disconnects still reach the app and stop its run). Responses that already carry a
    ``Content-Encoding`` (the pre-gzipped static files) pass through untouched."""

    def __init__(self, app, level: int = LEVEL, min_size: int = MIN_SIZE) -> None:
        self.app = app
        self.level = level
        self.min_size = min_size

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        request_headers = dict(scope.get("headers", []))
        wanted = (scope.get("method") != "HEAD" and
                  accepts_gzip(request_headers.get(b"accept-encoding", b"").decode("latin-1")))
        start: dict | None = None  # held back until the first body message says more
        compressor = None
        passing = True

        async def send_compressed(message) -> None:
            nonlocal start, compressor, passing
            kind = message["type"]
            if kind == "http.response.start":
                headers = list(message.get("headers", []))
                names = {name.lower(): value for name, value in headers}
                media = names.get(b"content-type", b"").decode("latin-1").lower()
                if b"content-encoding" in names or not media.startswith(COMPRESSIBLE):
                    return await send(message)
                message = {**message, "headers": _with_vary(headers)}
                if not wanted or message["status"] in (204, 304):
                    return await send(message)
                start, passing = message, False
                return None
            if passing or kind != "http.response.body":
                return await send(message)

            body, more = message.get("body", b""), message.get("more_body", False)
            if start is not None:
                head, start = start, None
                headers = [(n, v) for n, v in head["headers"] if n.lower() != b"content-length"]
                if not more and len(body) < self.min_size:
                    passing = True
                    await send({**head, "headers": [*headers, (b"content-length",
                                                               str(len(body)).encode())]})
                    return await send(message)
                compressor = (stream_compressor() if more else
                              zlib.compressobj(self.level, zlib.DEFLATED, 31))
                headers.append((b"content-encoding", b"gzip"))
                if not more:  # the whole body at once: its length is known
                    data = compressor.compress(body) + compressor.flush()
                    await send({**head, "headers": [*headers, (b"content-length",
                                                               str(len(data)).encode())]})
                    return await send({"type": kind, "body": data, "more_body": False})
                await send({**head, "headers": headers})
                writer = scope.get("extensions", {}).get(WRITE)
                if writer is not None:  # a body part written at once: compressed here first
                    scope["extensions"][WRITE] = CompressedWriter(writer, compressor)
            if more and not body:
                return await send(message)
            data = compressor.compress(body) + compressor.flush(
                zlib.Z_SYNC_FLUSH if more else zlib.Z_FINISH)
            await send({"type": kind, "body": data, "more_body": more})

        await self.app(scope, receive, send_compressed)
