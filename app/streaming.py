"""A run's frames on the wire: chunks computed off the loop, pacing, keep-alive, resume,
recording, the SSE and NDJSON formats, and a response that ends when its client stops reading.

Memory a stream holds is bounded: a chunk is at most CHUNK_BYTES of JSON (and one computed
ahead); the server's transport buffers at most its high-water mark (64 KiB) before a send waits;
a recording in progress is counted against the recordings budget; and a send that waits
longer than RLC_STALL_SECONDS ends the stream, so a client that never reads frees its slot.
"""

from __future__ import annotations

import asyncio
import json
import logging
import sys
import time
from array import array
from collections.abc import AsyncIterator, Iterator
from typing import Any

import anyio
from fastapi.responses import StreamingResponse
from fastapi.sse import format_sse_event

from app.recordings import record_result, recordings
from app.runner import Run, RunTimeout

log = logging.getLogger("rl_classroom.streaming")

CHUNK_SECONDS = 0.02  # compute at most this long off the loop before handing frames over
CHUNK_FRAMES = 512
CHUNK_BYTES = 256_000  # and at most this much JSON: what a stream holds beyond the socket's
PACED_CHUNK_FRAMES = 8  # a paced stream computes only a little ahead of its schedule
RETRY_MS = 3000
KEEPALIVE_SECONDS = 15.0  # a comment line when nothing else was sent for this long

Frame = tuple[int, bytes]  # a frame's id and its JSON


def dumps(obj: Any) -> str:
    return json.dumps(obj, separators=(",", ":"), allow_nan=False)


class Recording:
    """A finished run's frames (ids 1..n) as one block of JSON lines, and its summary: about
    a third of the memory of a list of strings, and ``nbytes`` is what it really takes."""

    def __init__(self, parts: list[bytes], ends: array, summary: dict):
        self.blob = b"".join(parts)  # the frames' JSON, each followed by a newline
        self.ends = ends  # where each frame's line ends in ``blob``
        self.summary = summary
        self.nbytes = (sys.getsizeof(self.blob) + sys.getsizeof(self.ends) +
                       2 * sys.getsizeof(dumps(summary)))  # a small dict: about twice its JSON

    def __len__(self) -> int:
        return len(self.ends)

    def chunk(self, start: int, stop: int) -> list[Frame]:
        """Frames start+1 .. stop (ids), as in a computed chunk."""
        blob, ends = self.blob, self.ends
        begin = ends[start - 1] if start else 0
        out = []
        for i in range(start, min(stop, len(ends))):
            out.append((i + 1, blob[begin:ends[i] - 1]))  # without its newline
            begin = ends[i]
        return out


async def _chunks(frames: Iterator[Frame], paced: bool) -> AsyncIterator[list[Frame] | None]:
    """Frames in chunks computed in a worker thread, so the event loop stays free.

    The first chunk is one frame (a quick first paint); later ones grow to CHUNK_FRAMES (a
    paced stream's to PACED_CHUNK_FRAMES), each at most CHUNK_SECONDS of work and CHUNK_BYTES
    of JSON. While a chunk takes longer than KEEPALIVE_SECONDS, ``None`` comes instead, so the
    caller can keep the connection alive. An error (a limit reached) comes after the frames
    made before it. (No task group spans a ``yield``: a client that leaves closes this
    generator from another task, and cancel scopes must not cross that.)
    """
    failed: list[BaseException] = []

    def take(limit: int) -> list[Frame]:
        if failed:
            raise failed[0]
        out: list[Frame] = []
        t0, size = time.perf_counter(), 0
        try:
            for frame in frames:  # (id, JSON): encoded here, off the loop too
                out.append(frame)
                size += len(frame[1])
                if (len(out) >= limit or size > CHUNK_BYTES
                        or time.perf_counter() - t0 > CHUNK_SECONDS):
                    break
        except RunTimeout as e:
            if not out:
                raise
            failed.append(e)  # send what was made first
        return out

    def start(limit: int) -> asyncio.Future:
        return asyncio.ensure_future(anyio.to_thread.run_sync(take, limit))

    limit = 1
    task = start(limit)
    try:
        while True:
            while not (await asyncio.wait({task}, timeout=KEEPALIVE_SECONDS))[0]:
                yield None
            chunk = task.result()
            if not chunk:
                return
            limit = min(PACED_CHUNK_FRAMES if paced else CHUNK_FRAMES, limit * 8)
            task = start(limit)  # compute the next chunk while this one goes out
            yield chunk
    finally:
        if not task.done():
            task.cancel()  # the thread finishes its chunk (<= CHUNK_SECONDS) and stops


class Frames:
    """A run's frames in chunks: replayed from this worker's recording of the same run if it
    has one, else computed (and recorded once the run is complete, so the next client asking
    for it gets the recording; a client that leaves early records nothing)."""

    def __init__(self, run: Run, after: int):
        self.run, self.after = run, after
        self.query = run.spec.query()
        self.recording: Recording | None = recordings.get(run.settings, ("frames", self.query))

    async def chunks(self) -> AsyncIterator[list[Frame] | None]:
        run = self.run
        # A paced run computes at its pace: nobody waits for it, and it waits for nobody.
        paced = run.spec["delay_ms"] > 0
        if self.recording is None and not paced:
            await recordings.wait_for_others(run.settings, self.query, ("frames",))
            self.recording = recordings.get(run.settings, ("frames", self.query))
        if self.recording is not None:
            for i in range(self.after, len(self.recording), CHUNK_FRAMES):
                yield self.recording.chunk(i, i + CHUNK_FRAMES)
            return
        kept: list[bytes] | None = [] if self.after == 0 else None
        ends = array("Q")
        held = 0  # bytes of ``kept``, reserved from the recordings budget while streaming
        most = recordings.largest(run.settings)
        try:
            with recordings.computing(run.settings, self.query, "frames", mark=not paced):
                async for chunk in _chunks(run.frames(self.after), paced=paced):
                    if chunk is not None and kept is not None:
                        part = b"".join(js + b"\n" for _, js in chunk)
                        kept.append(part)
                        for _, js in chunk:
                            ends.append((ends[-1] if ends else 0) + len(js) + 1)
                        if (held + len(part) > most
                                or not recordings.reserve(run.settings, len(part))):
                            kept = None  # too large to keep: do not hold it meanwhile
                        else:
                            held += len(part)
                    yield chunk
                if kept is not None:
                    recording = Recording(kept, ends, run.summary())
                    kept = None
                    recordings.put(run.settings, ("frames", self.query), recording,
                                   recording.nbytes)
                if recordings.wants(run.settings, ("result", self.query)):
                    await record_result(run, self.query)  # the run is complete: at hand
        finally:
            recordings.release(held)

    def summary(self) -> dict:
        if self.recording is not None:
            return {**self.recording.summary, "recorded": True}
        return self.run.summary()


async def paced(chunks: AsyncIterator[list[Frame] | None], delay: float
                ) -> AsyncIterator[list[Frame] | None]:
    """Chunks as they come, or one frame per ``delay`` seconds on a fixed schedule (waiting
    for the schedule, not for a fixed pause, so slow frames do not add up to drift)."""
    if not delay:
        async for chunk in chunks:
            yield chunk
        return
    start: float | None = None  # the schedule starts with the first frame
    n = 0
    async for chunk in chunks:
        if chunk is None:  # a keep-alive passes straight through
            yield None
            continue
        for frame in chunk:
            if start is None:
                start = time.perf_counter()
            wait = start + n * delay - time.perf_counter()
            if wait > 0:
                await anyio.sleep(wait)
            n += 1
            yield [frame]


def _sse(event: str, data: Any, **fields: Any) -> bytes:
    return format_sse_event(event=event, data_str=dumps(data), **fields)


def _sse_frames(chunk: list[Frame]) -> bytes:
    # The SSE frame event written directly: compact JSON holds no line break, so it is one
    # data line, exactly what format_sse_event makes of it.
    return b"".join(b"event: frame\ndata: %s\nid: %d\n\n" % (js, fid) for fid, js in chunk)


async def sse_events(run: Run, after: int) -> AsyncIterator[bytes]:
    """``meta``, ``frame``s (one computed chunk per write), ``done`` or ``error``."""
    yield _sse("meta", run.meta(), retry=RETRY_MS)
    try:
        frames = Frames(run, after)
        async for chunk in paced(frames.chunks(), run.spec["delay_ms"] / 1000):
            yield (format_sse_event(comment="keep-alive") if chunk is None
                   else _sse_frames(chunk))
        yield _sse("done", frames.summary())
    except RunTimeout as e:
        yield _sse("error", {"message": str(e)})


async def ndjson_lines(run: Run) -> AsyncIterator[bytes]:
    """The same as lines of JSON: meta, frames, then done or error."""
    yield (dumps({"event": "meta", **run.meta()}) + "\n").encode()
    try:
        frames = Frames(run, 0)
        async for chunk in paced(frames.chunks(), run.spec["delay_ms"] / 1000):
            if chunk is not None:  # NDJSON has no comments: nothing to send while waiting
                yield b"".join(js + b"\n" for _, js in chunk)
        yield (dumps({"event": "done", **frames.summary()}) + "\n").encode()
    except RunTimeout as e:
        yield (dumps({"event": "error", "message": str(e)}) + "\n").encode()


class Stalled(Exception):
    """The client read nothing for the stall time."""


class RunStream(StreamingResponse):
    """A streaming response that gives up on a client that stopped reading.

    The server's ``send`` waits while the connection's write buffer is full (uvicorn's flow
    control), so a send that has not completed after ``stall_seconds`` means the client has
    read nothing for that long: the response ends there (the server closes the connection)
    and the stream's generator is closed, which frees the run and its slot.
    """

    def __init__(self, content: AsyncIterator[bytes], *, stall_seconds: float,
                 media_type: str, headers: dict[str, str] | None = None):
        super().__init__(content, media_type=media_type, headers=headers)
        self.stall_seconds = stall_seconds

    async def stream_response(self, send) -> None:
        async def guarded(message) -> None:
            with anyio.move_on_after(self.stall_seconds) as scope:
                await send(message)
            if scope.cancelled_caught:
                raise Stalled

        try:
            await super().stream_response(guarded)
        except Stalled:
            log.info("a client read nothing for %g s: its stream ends (RLC_STALL_SECONDS)",
                     self.stall_seconds)
        finally:
            await self.body_iterator.aclose()


def event_stream(run: Run, after: int) -> RunStream:
    return RunStream(sse_events(run, after), stall_seconds=run.settings.stall_seconds,
                     media_type="text/event-stream",
                     headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})


def ndjson_stream(run: Run) -> RunStream:
    return RunStream(ndjson_lines(run), stall_seconds=run.settings.stall_seconds,
                     media_type="application/x-ndjson")
