"""Request dependencies, as Annotated aliases: the validated run and a stream slot."""

from __future__ import annotations

import json
from typing import Annotated, Any

import anyio
from fastapi import Depends, HTTPException, Request
from fastapi.exceptions import RequestValidationError

from app.compute import StoppableRun
from app.runner import known_problem
from app.settings import Settings, settings
from app.spec import RunSpec, SpecError, parse, single_values


async def get_settings() -> Settings:
    """The settings (async: FastAPI runs a plain function's dependency in a worker thread,
    and under a class arriving together every such hop waits for the GIL)."""
    return settings


SettingsDep = Annotated[Settings, Depends(get_settings)]


MAX_BODY_BYTES = 1_000_000  # a run's parameters, a 100x100 map included, take a few kB


async def _body(request: Request) -> bytes:
    """The request body, read up to MAX_BODY_BYTES (beyond: 413, before holding it all)."""
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > MAX_BODY_BYTES:
            raise HTTPException(413, detail=f"the body is over {MAX_BODY_BYTES} bytes; a run's "
                                "parameters take a few kB")
        chunks.append(chunk)
    return b"".join(chunks)


async def raw_params(request: Request) -> dict[str, Any]:
    """Run parameters from the query string, or from a JSON object body on POST."""
    try:
        if request.method == "POST" and (text := await _body(request)):
            try:
                body = json.loads(text)
            except (ValueError, RecursionError):  # RecursionError: nested past Python's stack
                raise RequestValidationError([{"type": "json_invalid", "loc": ["body"],
                                               "msg": "the body is not valid JSON"}]) from None
            if not isinstance(body, dict):
                raise RequestValidationError([{"type": "value_error", "loc": ["body"],
                                               "msg": "the body must be a JSON object of "
                                                      "parameter values"}])
            for key, value in body.items():
                if isinstance(value, dict | list):
                    raise SpecError(key, f"{key} takes one value (a number, string or "
                                    "boolean), not a list or an object", str(value)[:60])
            return body
        return single_values(request.query_params)
    except SpecError as e:
        raise RequestValidationError(e.detail()) from None


async def run_spec(raw: Annotated[dict, Depends(raw_params)], s: SettingsDep) -> RunSpec:
    try:
        return parse(raw, s)
    except SpecError as e:
        raise RequestValidationError(e.detail()) from None


SpecDep = Annotated[RunSpec, Depends(run_spec)]


class Slots:
    """Concurrent runs per worker (streams and results): a capacity limiter sized by the
    setting, taken without waiting (a full worker answers 503 at once)."""

    def __init__(self) -> None:
        self.limiter = anyio.CapacityLimiter(1)

    @property
    def active(self) -> int:
        return self.limiter.borrowed_tokens

    def acquire(self, limit: int, borrower: object) -> bool:
        if limit <= 0:
            return False
        self.limiter.total_tokens = limit  # the setting may differ between requests (tests)
        try:
            self.limiter.acquire_on_behalf_of_nowait(borrower)
        except anyio.WouldBlock:
            return False
        return True

    def release(self, borrower: object) -> None:
        self.limiter.release_on_behalf_of(borrower)


slots = Slots()


async def run_slot(s: SettingsDep):
    """Hold one of the worker's run slots for the whole response, or answer 503."""
    borrower = object()  # this request (its dependency may finish in another task)
    if not slots.acquire(s.max_streams, borrower):
        raise HTTPException(503, detail=f"this worker is running {s.max_streams} runs already "
                            "(limit RLC_MAX_STREAMS); retry shortly",
                            headers={"Retry-After": str(s.retry_after)})
    try:
        yield
    finally:
        slots.release(borrower)


SlotDep = Annotated[None, Depends(run_slot)]


async def open_run(spec: SpecDep, s: SettingsDep, _slot: SlotDep) -> StoppableRun:
    """Build the run (environment, generator): on the event loop when its problem is built
    already (a class of students on one world: a fraction of a millisecond, less than the
    hop to a thread and back under load), else off it (a new world may take seconds)."""
    try:
        if known_problem(spec, s):
            return StoppableRun(spec, s)
        return await anyio.to_thread.run_sync(StoppableRun, spec, s)
    except SpecError as e:
        raise RequestValidationError(e.detail()) from None


RunDep = Annotated[StoppableRun, Depends(open_run)]
