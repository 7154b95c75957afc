"""The run API: catalog, result (JSON), stream (SSE) and frames (NDJSON)."""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import AsyncIterator, Iterator
from typing import Annotated, Any

import anyio
from fastapi import APIRouter, Depends, Header, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response, StreamingResponse
from fastapi.sse import EventSourceResponse, format_sse_event

from app.catalog import describe_algorithms, describe_environments, openapi_parameters
from app.compute import ClientGone, StoppableRun, finish, off_loop
from app.deps import RunDep
from app.recordings import ENTRY_OVERHEAD, recordings
from app.runner import Run, RunTimeout

router = APIRouter(prefix="/api", tags=["runs"])

CHUNK_SECONDS = 0.02  # compute at most this long off the loop before handing frames over
CHUNK_FRAMES = 512
RETRY_MS = 3000
KEEPALIVE_SECONDS = 15.0  # a comment line when nothing else was sent for this long


def _openapi(summary: str) -> dict:
    props = {p["name"]: p["schema"] for p in openapi_parameters()}
    return {"parameters": openapi_parameters(), "summary": summary,
            "requestBody": {"required": False, "content": {"application/json": {
                "schema": {"type": "object", "properties": props}}}}}


def _dumps(obj: Any) -> str:
    return json.dumps(obj, separators=(",", ":"), allow_nan=False)


Frame = tuple[int, str]  # a frame's id and its JSON


async def _chunks(frames: Iterator[dict], paced: bool) -> AsyncIterator[list[Frame] | None]:
    """Frames in chunks computed in a worker thread, so the event loop stays free.

    The first chunk is one frame (a quick first paint); later ones grow to CHUNK_FRAMES. While
    a chunk takes longer than KEEPALIVE_SECONDS, ``None`` comes instead, so the caller can keep
    the connection alive. (No task group spans a ``yield``: a client that leaves closes this
    generator from another task, and cancel scopes must not cross that.)
    """

    def take(limit: int) -> list[Frame]:
        out: list[Frame] = []
        t0 = time.perf_counter()
        for frame in frames:
            out.append((frame["id"], _dumps(frame)))  # encoded here, off the loop too
            if len(out) >= limit or time.perf_counter() - t0 > CHUNK_SECONDS:
                break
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
            limit = min(8 if paced else CHUNK_FRAMES, limit * 8)
            task = start(limit)  # compute the next chunk while this one goes out
            yield chunk
    finally:
        if not task.done():
            task.cancel()  # the thread finishes its chunk (<= CHUNK_SECONDS) and stops


class _Frames:
    """A run's frames in chunks: replayed from this worker's recording of the same run if it
    has one, else computed (and recorded once the run is complete, so the next client asking
    for it gets the recording; a client that leaves early records nothing)."""

    def __init__(self, run: Run, after: int):
        self.run, self.after = run, after
        self.query = run.spec.query()
        self.recording = recordings.get(run.settings, ("frames", self.query))

    async def chunks(self) -> AsyncIterator[list[Frame] | None]:
        run = self.run
        # A paced run computes at its pace: nobody waits for it, and it waits for nobody.
        paced = run.spec["delay_ms"] > 0
        if self.recording is None and not paced:
            await recordings.wait_for_others(run.settings, self.query, ("frames",))
            self.recording = recordings.get(run.settings, ("frames", self.query))
        if self.recording is not None:
            frames = self.recording[0]
            for i in range(self.after, len(frames), CHUNK_FRAMES):
                yield frames[i:i + CHUNK_FRAMES]
            return
        kept: list[Frame] | None = [] if self.after == 0 else None
        nbytes, most = 0, recordings.largest(run.settings)
        with recordings.computing(run.settings, self.query, "frames", mark=not paced):
            async for chunk in _chunks(run.frames(self.after), paced=paced):
                if chunk is not None and kept is not None:
                    kept.extend(chunk)
                    nbytes += sum(len(js) + ENTRY_OVERHEAD for _, js in chunk)
                    if nbytes > most:
                        kept = None  # too large to keep: do not hold it in memory meanwhile
                yield chunk
            if kept is not None:
                recordings.put(run.settings, ("frames", self.query), (kept, run.summary()),
                               nbytes)
            if recordings.wants(run.settings, ("result", self.query)):
                await _record_result(run, self.query)  # the run is complete: result at hand

    def summary(self) -> dict:
        if self.recording is not None:
            return {**self.recording[1], "recorded": True}
        return self.run.summary()


async def _paced(chunks: AsyncIterator[list[Frame] | None], delay: float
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


def last_event_id(last_event_id: Annotated[str | None, Header()] = None) -> int:
    """The frame a reconnecting client already has (0: none), checked before streaming."""
    if last_event_id is None or not last_event_id.strip():
        return 0
    text = last_event_id.strip()
    # Digits only: int() would also take "-3", "+3", "1_000" and other scripts' digits.
    if not (text.isascii() and text.isdigit() and len(text) <= 18):
        raise RequestValidationError([{"type": "value_error", "loc": ["header", "last-event-id"],
                                       "msg": "Last-Event-ID must be a frame id (a whole "
                                              "number >= 0)",
                                       "input": last_event_id[:60]}])
    return int(text)


AfterDep = Annotated[int, Depends(last_event_id)]


@router.get("/environments")
def environments() -> list[dict]:
    """Every environment with its parameters and the algorithms that apply to it."""
    return describe_environments()


@router.get("/algorithms")
def algorithms() -> list[dict]:
    """Every algorithm with its parameters (default, range, help) and environments."""
    return describe_algorithms()


async def _record_result(run: Run, query: str) -> bytes:
    """The finished run's result as JSON (rendered off the loop: a 100x100 grid's is over a
    megabyte), kept for the next request for it."""
    body = await anyio.to_thread.run_sync(lambda: JSONResponse(run.result()).body)
    recordings.put(run.settings, ("result", query), body, len(body) + ENTRY_OVERHEAD)
    return body


async def _result(request: Request, run: StoppableRun) -> Response:
    query = run.spec.query()
    body = recordings.get(run.settings, ("result", query))  # finished here before?
    if body is None:
        await recordings.wait_for_others(run.settings, query, ("frames", "result"))
        body = recordings.get(run.settings, ("result", query))
    if body is not None:
        return Response(body, media_type="application/json")
    with recordings.computing(run.settings, query, "result"):
        return await _computed_result(request, run, query)


async def _computed_result(request: Request, run: StoppableRun, query: str) -> Response:
    try:
        await off_loop(request, run, lambda: finish(run))
    except ClientGone:
        return Response(status_code=499)  # nobody is listening: the work stopped
    except RunTimeout as e:
        raise RequestValidationError([{"type": "limit", "loc": ["query", "limit"],
                                       "msg": str(e)}]) from None
    return Response(await _record_result(run, query), media_type="application/json")


@router.get("/runs/result", openapi_extra=_openapi("The finished run as JSON"))
async def result(request: Request, run: RunDep) -> Response:
    """The finished run: status, counters, V, Q, policy, curves and env, full precision."""
    return await _result(request, run)


@router.post("/runs/result", openapi_extra=_openapi("The finished run as JSON"))
async def result_post(request: Request, run: RunDep) -> Response:
    return await _result(request, run)


def _sse(event: str, data: Any, **fields: Any) -> bytes:
    return format_sse_event(event=event, data_str=_dumps(data), **fields)


async def _events(run: Run, after: int) -> AsyncIterator[bytes]:
    """The SSE wire format, written with FastAPI's own encoder (fastapi.sse).

    Frames of one computed chunk go out in one write: FastAPI's per-item generator path
    measured about 80 us per event here, which caps a stream near 10,000 events/s.
    """
    yield _sse("meta", run.meta(), retry=RETRY_MS)
    try:
        frames = _Frames(run, after)
        async for chunk in _paced(frames.chunks(), run.spec["delay_ms"] / 1000):
            if chunk is None:
                yield format_sse_event(comment="keep-alive")
                continue
            yield b"".join(format_sse_event(event="frame", data_str=js, id=str(fid))
                           for fid, js in chunk)
        yield _sse("done", frames.summary())
    except RunTimeout as e:
        yield _sse("error", {"message": str(e)})


def _event_stream(run: Run, after: int) -> EventSourceResponse:
    return EventSourceResponse(_events(run, after), headers={
        "Cache-Control": "no-cache", "X-Accel-Buffering": "no"})


SSE_DOC = {200: {"description": "text/event-stream: meta, frame..., done | error",
                 "content": {"text/event-stream": {"schema": {"type": "string"}}}}}


@router.get("/runs/stream", responses=SSE_DOC,
            openapi_extra=_openapi("The run as Server-Sent Events"))
async def stream(run: RunDep, after: AfterDep) -> EventSourceResponse:
    """``meta``, then ``frame`` events (ids 1, 2, ...), then ``done`` or ``error``.

    ``Last-Event-ID: n`` resumes after frame n (the run is replayed deterministically).
    """
    return _event_stream(run, after)


@router.post("/runs/stream", responses=SSE_DOC,
             openapi_extra=_openapi("The run as Server-Sent Events"))
async def stream_post(run: RunDep, after: AfterDep) -> EventSourceResponse:
    return _event_stream(run, after)


async def _ndjson(run: Run) -> AsyncIterator[bytes]:
    yield (_dumps({"event": "meta", **run.meta()}) + "\n").encode()
    try:
        frames = _Frames(run, 0)
        async for chunk in _paced(frames.chunks(), run.spec["delay_ms"] / 1000):
            if chunk is not None:  # NDJSON has no comments: nothing to send while waiting
                yield "".join(js + "\n" for _, js in chunk).encode()
        yield (_dumps({"event": "done", **frames.summary()}) + "\n").encode()
    except RunTimeout as e:
        yield (_dumps({"event": "error", "message": str(e)}) + "\n").encode()


NDJSON_DOC = {200: {"description": "application/x-ndjson: meta, frame..., done | error",
                    "content": {"application/x-ndjson": {"schema": {"type": "string"}}}}}


@router.get("/runs/frames", response_class=StreamingResponse, responses=NDJSON_DOC,
            openapi_extra=_openapi("The run's frames as NDJSON"))
async def frames(run: RunDep) -> StreamingResponse:
    """The same frames as the stream, one JSON object per line (first meta, last done)."""
    return StreamingResponse(_ndjson(run), media_type="application/x-ndjson")


@router.post("/runs/frames", response_class=StreamingResponse, responses=NDJSON_DOC,
             openapi_extra=_openapi("The run's frames as NDJSON"))
async def frames_post(run: RunDep) -> StreamingResponse:
    return StreamingResponse(_ndjson(run), media_type="application/x-ndjson")
