"""Gzip for pages, JSON, NDJSON and the event stream, flushed per message so streams stay live.

Starlette's ``GZipMiddleware`` leaves ``text/event-stream`` alone and buffers small bodies;
a run's stream is most of what a class downloads (a comparison page's two streams are
1.5 MB), so it is compressed here too, with a sync flush after every ASGI body message: each
frame the app sends reaches the browser as soon as it is sent, decodable on its own.
"""

from __future__ import annotations

import zlib

COMPRESSIBLE = ("text/", "application/json", "application/x-ndjson", "application/problem+json")
MIN_SIZE = 256  # a whole body shorter than this goes as it is: gzip's 18 bytes outweigh it
LEVEL = 6
# A body sent in messages (a stream) is compressed as it goes, one compressor per stream for
# its whole life, at a level that costs about half the CPU of level 5 (and a third of LEVEL's)
# for a fifth more bytes at most: on a class's server the CPU runs out long before a
# classroom's network does. The memLevel holds about half the memory for the same bytes (a
# class's streams are hundreds of compressors on one worker). Whole bodies keep LEVEL.
STREAM_LEVEL = 2
STREAM_MEM_LEVEL = 5
# And a 16 kB window, not 32 kB: a worker's hundreds of compressors each touch their window
# and hash tables at every frame, and the smaller state stays in the caches (150 paced streams
# side by side: a frame's compression 101-104 -> 70-85 us, the same bytes; a frame is 4 kB, so
# a match reaches the four before it either way).
STREAM_WBITS = 16 + 14  # gzip's header, 2**14 bytes of window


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


class Gzip:
    """Pure ASGI middleware: it only rewrites what the app sends (``receive`` is the server's,
    so disconnects still reach the app and stop its run). Responses that already carry a
    ``Content-Encoding`` (the pre-gzipped static files) pass through untouched."""

    def __init__(self, app, level: int = LEVEL, min_size: int = MIN_SIZE,
                 stream_level: int = STREAM_LEVEL) -> None:
        self.app = app
        self.level, self.stream_level = level, stream_level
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
                compressor = (zlib.compressobj(self.stream_level, zlib.DEFLATED, STREAM_WBITS,
                                               STREAM_MEM_LEVEL) if more else
                              zlib.compressobj(self.level, zlib.DEFLATED, 31))
                headers.append((b"content-encoding", b"gzip"))
                if not more:  # the whole body at once: its length is known
                    data = compressor.compress(body) + compressor.flush()
                    await send({**head, "headers": [*headers, (b"content-length",
                                                               str(len(data)).encode())]})
                    return await send({"type": kind, "body": data, "more_body": False})
                await send({**head, "headers": headers})
            if more and not body:
                return await send(message)
            data = compressor.compress(body) + compressor.flush(
                zlib.Z_SYNC_FLUSH if more else zlib.Z_FINISH)
            await send({"type": kind, "body": data, "more_body": more})

        await self.app(scope, receive, send_compressed)
