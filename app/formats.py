"""A run's stream on the wire: Server-Sent Events (``meta``, ``frame``s, ``done`` or ``error``,
keep-alive comments, a retry hint) and NDJSON lines, each a RunStream (app.stalls) over the
frames app.scheduling hands on; a recorded run's whole stream compressed once per worker."""

from __future__ import annotations

from collections.abc import AsyncIterator
from typing import Any

from fastapi.responses import Response
from fastapi.sse import format_sse_event

from app.compression import accepts_gzip
from app.encoder import dumps
from app.recordings import GZIP_HEADERS, recordings
from app.runner import Run, RunTimeout
from app.scheduling import Frame, Frames, Outlet
from app.stalls import RunStream

RETRY_MS = 3000


def sse_event(event: str, data: Any, **fields: Any) -> bytes:
    return format_sse_event(event=event, data_str=dumps(data), **fields)


def sse_frames(chunk: list[Frame]) -> bytes:
    # The SSE frame event written directly: compact JSON holds no line break, so it is one
    # data line, exactly what format_sse_event makes of it. (A paced stream's chunk is one
    # frame: written without the join.)
    if len(chunk) == 1:
        fid, js = chunk[0]
        return b"event: frame\ndata: %s\nid: %d\n\n" % (js, fid)
    return b"".join(b"event: frame\ndata: %s\nid: %d\n\n" % (js, fid) for fid, js in chunk)


KEEPALIVE = format_sse_event(comment="keep-alive")


def meta_event(run: Run) -> bytes:
    """The stream's first event: the run's meta (its JSON written once per problem) and the
    retry hint."""
    return format_sse_event(event="meta", data_str=run.meta_json(), retry=RETRY_MS)


async def sse_events(run: Run, after: int, outlet: Outlet | None = None
                     ) -> AsyncIterator[bytes]:
    """``meta``, ``frame``s (one computed chunk per write; a paced stream's through
    ``outlet`` where it takes them), ``done`` or ``error``."""
    yield meta_event(run)
    try:
        frames = Frames(run, after)
        async for chunk in frames.chunks(outlet):
            yield KEEPALIVE if chunk is None else sse_frames(chunk)
        yield sse_event("done", frames.summary())
    except RunTimeout as e:
        yield sse_event("error", {"message": str(e)})


async def ndjson_lines(run: Run) -> AsyncIterator[bytes]:
    """The same as lines of JSON: meta, frames, then done or error."""
    yield (dumps({"event": "meta", **run.meta()}) + "\n").encode()
    try:
        frames = Frames(run, 0)
        async for chunk in frames.chunks():
            if chunk is not None:  # NDJSON has no comments: nothing to send while waiting
                yield b"".join(js + b"\n" for _, js in chunk)
        yield (dumps({"event": "done", **frames.summary()}) + "\n").encode()
    except RunTimeout as e:
        yield (dumps({"event": "error", "message": str(e)}) + "\n").encode()


async def replayed_gzipped(run: Run, after: int, accept_encoding: str) -> Response | None:
    """A whole recorded run's stream (no pacing, no resume) for a client that takes gzip:
    the same events as ``sse_events`` replaying it, compressed once per worker rather than
    for every student (so the gzip middleware passes it on as it is). None if the run has no
    recording at hand (this worker's or the shared one)."""
    if after or run.spec["delay_ms"] or not accepts_gzip(accept_encoding):
        return None
    query = run.spec.query()
    recording = await recordings.find(run.settings, ("frames", query), wait=False)
    if recording is None:
        return None

    def body() -> bytes:
        return b"".join([meta_event(run),
                         sse_frames(recording.chunk(0, len(recording))),
                         sse_event("done", {**recording.summary, "recorded": True})])
    packed = await recordings.gzipped(run.settings, ("sse.gz", query), body)
    return Response(packed, media_type="text/event-stream",
                    headers={**GZIP_HEADERS, "Cache-Control": "no-cache"})


def event_stream(run: Run, after: int) -> RunStream:
    outlet = Outlet(sse_frames)
    return RunStream(sse_events(run, after, outlet), stall_seconds=run.settings.stall_seconds,
                     media_type="text/event-stream",
                     headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
                     outlet=outlet)


def ndjson_stream(run: Run) -> RunStream:
    return RunStream(ndjson_lines(run), stall_seconds=run.settings.stall_seconds,
                     media_type="application/x-ndjson")
