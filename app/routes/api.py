"""The run API: catalog, result (JSON), stream (SSE) and frames (NDJSON)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Header, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import Response, StreamingResponse

from app.catalog import describe_algorithms, describe_environments, openapi_parameters
from app.compression import accepts_gzip
from app.compute import ClientGone, StoppableRun, finish, off_loop
from app.deps import RunDep
from app.formats import event_stream, ndjson_stream, replayed_gzipped
from app.recordings import GZIP_HEADERS, record_result, recordings
from app.runner import RunTimeout
from app.stalls import RunStream

# What every run endpoint may answer besides its success: a parameter that is not allowed
# (422, naming it: FastAPI's own error shape) and a full worker (503 with Retry-After).
ERRORS = {422: {"description": "a parameter is not allowed: detail[0].loc names it, msg says "
                               "what is allowed",
                "content": {"application/json": {"schema": {
                    "type": "object", "properties": {"detail": {"type": "array", "items": {
                        "type": "object", "properties": {
                            "loc": {"type": "array", "items": {"type": "string"}},
                            "msg": {"type": "string"}, "type": {"type": "string"}}}}}}}}},
          503: {"description": "this worker runs RLC_MAX_STREAMS runs already; retry after "
                               "the Retry-After header's seconds",
                "headers": {"Retry-After": {"schema": {"type": "integer"},
                                            "description": "seconds"}},
                "content": {"application/json": {"schema": {
                    "type": "object", "properties": {"detail": {"type": "string"}}}}}}}
router = APIRouter(prefix="/api", tags=["runs"])


def run_doc(summary: str, method: str, extra: tuple[dict, ...] = ()) -> dict:
    """Every run parameter (which apply depends on env and algorithm: /api/algorithms and
    /api/environments say) and ``extra`` ones: as query parameters on GET, as a JSON object
    on POST (a POST without a body reads the query string instead, as a GET)."""
    params = [*extra, *openapi_parameters()]
    if method != "POST":
        return {"parameters": params, "summary": summary}
    required = [p["name"] for p in params if p.get("required")]
    body = {"type": "object", "properties": {p["name"]: p["schema"] for p in params},
            "additionalProperties": False, **({"required": required} if required else {})}
    return {"summary": summary, "requestBody": {"required": bool(required), "content": {
        "application/json": {"schema": body}}}}


def sse_doc(events: tuple[str, ...]) -> dict:
    """A text/event-stream's events, as FastAPI describes its own (OpenAPI's itemSchema):
    each has an ``event`` name, JSON ``data`` and, for frames, an ``id``."""
    return {"text/event-stream": {"itemSchema": {
        "type": "object", "required": ["event", "data"], "properties": {
            "event": {"type": "string", "enum": list(events)},
            "data": {"type": "string", "contentMediaType": "application/json"},
            "id": {"type": "string", "pattern": "^[0-9]+$"},
            "retry": {"type": "integer", "minimum": 0}}}}}


async def last_event_id(last_event_id: Annotated[str | None, Header(json_schema_extra={
        "pattern": r"^\s*[0-9]{0,18}\s*$"})] = None) -> int:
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


async def _result(request: Request, run: StoppableRun) -> Response:
    query = run.spec.query()
    # finished before (here or on another worker), or being computed by another request?
    body = await recordings.find(run.settings, ("result", query), ("frames", "result"))
    if body is not None:
        if accepts_gzip(request.headers.get("accept-encoding", "")):  # compressed once
            packed = await recordings.gzipped(run.settings, ("result.gz", query), lambda: body)
            return Response(packed, media_type="application/json", headers=GZIP_HEADERS)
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
    return Response(await record_result(run, query), media_type="application/json")


@router.get("/runs/result", responses=ERRORS,
            openapi_extra=run_doc("The finished run as JSON", "GET"))
async def result(request: Request, run: RunDep) -> Response:
    """The finished run: status, counters, V, Q, policy, curves and env, full precision."""
    return await _result(request, run)


@router.post("/runs/result", responses=ERRORS,
             openapi_extra=run_doc("The finished run as JSON", "POST"))
async def result_post(request: Request, run: RunDep) -> Response:
    return await _result(request, run)


SSE_DOC = {**ERRORS, 200: {"description": "text/event-stream: meta, frame..., done | error",
                           "content": sse_doc(("meta", "frame", "done", "error"))}}


@router.get("/runs/stream", response_class=StreamingResponse, responses=SSE_DOC,
            openapi_extra=run_doc("The run as Server-Sent Events", "GET"))
async def stream(request: Request, run: RunDep, after: AfterDep) -> Response:
    """``meta``, then ``frame`` events (ids 1, 2, ...), then ``done`` or ``error``.

    ``Last-Event-ID: n`` resumes after frame n (the run is replayed deterministically).
    """
    return await _stream(request, run, after)


@router.post("/runs/stream", response_class=StreamingResponse, responses=SSE_DOC,
             openapi_extra=run_doc("The run as Server-Sent Events", "POST"))
async def stream_post(request: Request, run: RunDep, after: AfterDep) -> Response:
    return await _stream(request, run, after)


async def _stream(request: Request, run: StoppableRun, after: int) -> Response:
    packed = await replayed_gzipped(run, after, request.headers.get("accept-encoding", ""))
    return packed or event_stream(run, after)


NDJSON_DOC = {**ERRORS, 200: {
    "description": "application/x-ndjson: meta, frame..., done | error",
    "content": {"application/x-ndjson": {"itemSchema": {"type": "object"}}}}}


@router.get("/runs/frames", response_class=StreamingResponse, responses=NDJSON_DOC,
            openapi_extra=run_doc("The run's frames as NDJSON", "GET"))
async def frames(run: RunDep) -> RunStream:
    """The same frames as the stream, one JSON object per line (first meta, last done)."""
    return ndjson_stream(run)


@router.post("/runs/frames", response_class=StreamingResponse, responses=NDJSON_DOC,
             openapi_extra=run_doc("The run's frames as NDJSON", "POST"))
async def frames_post(run: RunDep) -> RunStream:
    return ndjson_stream(run)
