"""The run API: catalog, result (JSON), stream (SSE) and frames (NDJSON)."""

from __future__ import annotations

import json
import time
from collections.abc import AsyncIterator, Iterator
from typing import Annotated, Any

import anyio
from fastapi import APIRouter, Depends, Header, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response, StreamingResponse
from fastapi.sse import EventSourceResponse, ServerSentEvent

from app.catalog import describe_algorithms, describe_environments, openapi_parameters
from app.deps import RunDep
from app.runner import Run, RunTimeout

router = APIRouter(prefix="/api", tags=["runs"])

CHUNK_SECONDS = 0.02  # compute at most this long off the loop before handing frames over
CHUNK_FRAMES = 512
RETRY_MS = 3000


def _openapi(summary: str) -> dict:
    props = {p["name"]: p["schema"] for p in openapi_parameters()}
    return {"parameters": openapi_parameters(), "summary": summary,
            "requestBody": {"required": False, "content": {"application/json": {
                "schema": {"type": "object", "properties": props}}}}}


def _dumps(obj: Any) -> str:
    return json.dumps(obj, separators=(",", ":"), allow_nan=False)


async def _chunks(frames: Iterator[dict], paced: bool) -> AsyncIterator[list[dict]]:
    """Frames in chunks computed in a worker thread, so the event loop stays free."""
    limit = 8 if paced else CHUNK_FRAMES

    def take() -> list[dict]:
        out: list[dict] = []
        t0 = time.perf_counter()
        for frame in frames:
            out.append(frame)
            if len(out) >= limit or time.perf_counter() - t0 > CHUNK_SECONDS:
                break
        return out

    while chunk := await anyio.to_thread.run_sync(take):
        yield chunk


def last_event_id(last_event_id: Annotated[str | None, Header()] = None) -> int:
    """The frame a reconnecting client already has (0: none), checked before streaming."""
    if last_event_id is None or not last_event_id.strip():
        return 0
    try:
        return max(0, int(last_event_id.strip()))
    except ValueError:
        raise RequestValidationError([{"type": "value_error", "loc": ["header", "last-event-id"],
                                       "msg": "Last-Event-ID must be a frame id (an integer)",
                                       "input": last_event_id[:60]}]) from None


AfterDep = Annotated[int, Depends(last_event_id)]


@router.get("/environments")
def environments() -> list[dict]:
    """Every environment with its parameters and the algorithms that apply to it."""
    return describe_environments()


@router.get("/algorithms")
def algorithms() -> list[dict]:
    """Every algorithm with its parameters (default, range, help) and environments."""
    return describe_algorithms()


async def _result(request: Request, run: Run) -> Response:
    it = iter(run)

    def advance() -> bool:
        t0 = time.perf_counter()
        for _ in it:
            if time.perf_counter() - t0 > 0.05:
                return False
        return True

    try:
        while not await anyio.to_thread.run_sync(advance):
            if await request.is_disconnected():
                return Response(status_code=499)  # nobody is listening: stop the work
    except RunTimeout as e:
        raise RequestValidationError([{"type": "limit", "loc": ["query", "limit"],
                                       "msg": str(e)}]) from None
    return JSONResponse(run.result())


@router.get("/runs/result", openapi_extra=_openapi("The finished run as JSON"))
async def result(request: Request, run: RunDep) -> Response:
    """The finished run: status, counters, V, Q, policy, curves and env, full precision."""
    return await _result(request, run)


@router.post("/runs/result", openapi_extra=_openapi("The finished run as JSON"))
async def result_post(request: Request, run: RunDep) -> Response:
    return await _result(request, run)


async def _events(run: Run, after: int) -> AsyncIterator[ServerSentEvent]:
    delay = run.spec["delay_ms"] / 1000
    yield ServerSentEvent(event="meta", raw_data=_dumps(run.meta()), retry=RETRY_MS)
    try:
        async for chunk in _chunks(run.frames(after), paced=delay > 0):
            for frame in chunk:
                yield ServerSentEvent(event="frame", id=str(frame["id"]), raw_data=_dumps(frame))
                if delay:
                    await anyio.sleep(delay)
        yield ServerSentEvent(event="done", raw_data=_dumps(run.summary()))
    except RunTimeout as e:
        yield ServerSentEvent(event="error", raw_data=_dumps({"message": str(e)}))


@router.get("/runs/stream", response_class=EventSourceResponse,
            openapi_extra=_openapi("The run as Server-Sent Events"))
async def stream(run: RunDep, after: AfterDep) -> AsyncIterator[ServerSentEvent]:
    """``meta``, then ``frame`` events (ids 1, 2, ...), then ``done`` or ``error``.

    ``Last-Event-ID: n`` resumes after frame n (the run is replayed deterministically).
    """
    async for event in _events(run, after):
        yield event


@router.post("/runs/stream", response_class=EventSourceResponse,
             openapi_extra=_openapi("The run as Server-Sent Events"))
async def stream_post(run: RunDep, after: AfterDep) -> AsyncIterator[ServerSentEvent]:
    async for event in _events(run, after):
        yield event


async def _ndjson(run: Run) -> AsyncIterator[bytes]:
    delay = run.spec["delay_ms"] / 1000
    yield (_dumps({"event": "meta", **run.meta()}) + "\n").encode()
    try:
        async for chunk in _chunks(run.frames(), paced=delay > 0):
            if delay:
                for frame in chunk:
                    yield (_dumps(frame) + "\n").encode()
                    await anyio.sleep(delay)
            else:
                yield "".join(_dumps(f) + "\n" for f in chunk).encode()
        yield (_dumps({"event": "done", **run.summary()}) + "\n").encode()
    except RunTimeout as e:
        yield (_dumps({"event": "error", "message": str(e)}) + "\n").encode()


@router.get("/runs/frames", openapi_extra=_openapi("The run's frames as NDJSON"))
async def frames(run: RunDep) -> StreamingResponse:
    """The same frames as the stream, one JSON object per line (first meta, last done)."""
    return StreamingResponse(_ndjson(run), media_type="application/x-ndjson")


@router.post("/runs/frames", openapi_extra=_openapi("The run's frames as NDJSON"))
async def frames_post(run: RunDep) -> StreamingResponse:
    return StreamingResponse(_ndjson(run), media_type="application/x-ndjson")
