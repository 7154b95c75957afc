"""The study API: one number per value of a swept parameter, as JSON or as a stream."""

from __future__ import annotations

from collections.abc import AsyncIterator
from typing import Annotated

import anyio
from fastapi import APIRouter, Depends, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response, StreamingResponse

from app.catalog import every_param
from app.compute import ClientGone, off_loop
from app.deps import SettingsDep, SlotDep, raw_params
from app.encoder import dumps
from app.formats import KEEPALIVE, RETRY_MS, sse_event, sse_frames
from app.routes.api import ERRORS, run_doc, sse_doc
from app.runner import RunTimeout
from app.scheduling import computed_chunks
from app.spec import SpecError
from app.stalls import RunStream
from app.studies import Study, parse_study

router = APIRouter(prefix="/api/studies", tags=["studies"])

# The grammar of each (what parse_study accepts); which sweep, values and metric apply to a
# run depends on its env and algorithm, as a run parameter's does.
NUMBER = r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?"
POWER = r"2\^-?([0-9]|[1-5][0-9]|6[0-4])"  # 2^-64 to 2^64
VALUE = rf"\s*({POWER}(\s*\.\.\s*{POWER})?|{NUMBER})\s*"
STUDY = (
    {"name": "sweep", "in": "query", "required": True, "description": "the numeric parameter "
     "to vary", "schema": {"type": "string", "enum": sorted(
         p.name for p in every_param().values() if p.kind in ("int", "float")
         and p.name != "seed")}},
    {"name": "values", "in": "query", "required": True,
     "schema": {"type": "string", "pattern": rf"^{VALUE}(,{VALUE})*$"},
     "description": "comma list of values; 2^-7..2^-2 is every integer power of two between"},
    {"name": "metric", "in": "query", "required": True,
     "schema": {"type": "string", "pattern": r"^\s*[a-z][a-z0-9_]*\s*$"},
     "description": "the curve to average (its mean over the window, per run)"},
    {"name": "window", "in": "query", "required": False,
     "schema": {"type": "string", "pattern": r"^\s*([0-9]{1,9}\s*:\s*([0-9]{1,9})?)?\s*$"},
     "description": "first:last step or episode, 1-based inclusive (default: the whole run)"})
SUMMARY = "A parameter study (every run parameter is shared by its values)"
STREAM_DOC = {**ERRORS, 200: {"description": "text/event-stream: meta, frame... (one per "
                                             "value), done | error",
                              "content": sse_doc(("meta", "frame", "done", "error"))}}


async def open_study(raw: Annotated[dict, Depends(raw_params)], s: SettingsDep,
                     _slot: SlotDep) -> Study:
    """Validate the study (it builds the problem once, off the event loop)."""
    try:
        spec = await anyio.to_thread.run_sync(parse_study, raw, s)
    except SpecError as e:
        raise RequestValidationError(e.detail()) from None
    return Study(spec, s)


StudyDep = Annotated[Study, Depends(open_study)]


async def _result(request: Request, study: Study) -> Response:
    try:
        body = await off_loop(request, study, study.result)
    except ClientGone:
        return Response(status_code=499)  # nobody is listening: the work stopped
    except (RunTimeout, SpecError) as e:
        raise RequestValidationError([{"type": "limit", "loc": ["query", getattr(
            e, "param", "limit")], "msg": str(e)}]) from None
    return JSONResponse(body)


@router.get("/result", responses=ERRORS, openapi_extra=run_doc(SUMMARY, "GET", STUDY))
async def result(request: Request, study: StudyDep) -> Response:
    """{sweep, values, metric, window, mean, se, runs, status}: one mean (and SE) per value."""
    return await _result(request, study)


@router.post("/result", responses=ERRORS, openapi_extra=run_doc(SUMMARY, "POST", STUDY))
async def result_post(request: Request, study: StudyDep) -> Response:
    return await _result(request, study)


async def study_events(study: Study) -> AsyncIterator[bytes]:
    """``meta``, one ``frame`` per value as it finishes, then ``done`` (or ``error``)."""
    yield sse_event("meta", study.meta(), retry=RETRY_MS)
    try:
        frames = ((f["id"], dumps(f).encode()) for f in study.frames())
        async for chunk in computed_chunks(frames):
            yield (KEEPALIVE if chunk is None
                   else sse_frames(chunk))
        yield sse_event("done", study.summary())
    except (RunTimeout, SpecError) as e:
        yield sse_event("error", {"message": str(e)})
    finally:
        study.stop.set()  # a client that left stops the study at its next snapshot


def _stream(study: Study) -> RunStream:
    return RunStream(study_events(study), stall_seconds=study.settings.stall_seconds,
                     media_type="text/event-stream",
                     headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})


@router.get("/stream", response_class=StreamingResponse, responses=STREAM_DOC,
            openapi_extra=run_doc(SUMMARY, "GET", STUDY))
async def stream(study: StudyDep) -> RunStream:
    """The study as Server-Sent Events: the progress of a long study, value by value."""
    return _stream(study)


@router.post("/stream", response_class=StreamingResponse, responses=STREAM_DOC,
             openapi_extra=run_doc(SUMMARY, "POST", STUDY))
async def stream_post(study: StudyDep) -> RunStream:
    return _stream(study)
