"""The world API: a world's problems, all at once (for an editor), and the challenges."""

from __future__ import annotations

from typing import Annotated

import anyio
from fastapi import APIRouter, Depends, HTTPException
from fastapi.exceptions import RequestValidationError

from app import challenges, worlds
from app.challenges_data import BY_ID, CHALLENGES
from app.deps import SettingsDep, SlotDep, raw_params
from app.routes.api import ERRORS
from app.runner import RunTimeout
from app.spec import SpecError

router = APIRouter(prefix="/api/worlds", tags=["worlds"])

PROBLEMS = {200: {"description": "every problem of the world (an empty list: it can run)",
                  "content": {"application/json": {"schema": {
                      "type": "object", "properties": {"problems": {"type": "array", "items": {
                          "type": "object", "properties": {
                              "parameter": {"type": "string"},
                              "cell": {"type": ["array", "null"], "items": {"type": "integer"},
                                       "description": "[row, col]"},
                              "message": {"type": "string"}}}}}}}}},
            422: ERRORS[422]}


@router.get("/problems", responses=PROBLEMS)
async def problems(raw: Annotated[dict, Depends(raw_params)], s: SettingsDep) -> dict:
    """What a run with this world would refuse: ``env`` and the environment's own parameters
    in the query, every problem listed with its parameter and, where there is one, its cell
    ``[row, col]``. A run with such a world answers 422 with the same problems in
    ``detail`` (``loc``, ``msg``, ``cell``)."""
    try:
        found = await anyio.to_thread.run_sync(worlds.problems, raw, s)
    except SpecError as e:
        raise RequestValidationError(e.detail()) from None
    return {"problems": found}


challenges_router = APIRouter(prefix="/api/challenges", tags=["challenges"])


@challenges_router.get("")
def challenge_list() -> list[dict]:
    """Every challenge: ``id``, ``title``, ``goal``, its starting ``query`` (a run's query
    string), the ``lab`` page that shows it and the parameters it lets a student change."""
    return [c.describe() for c in CHALLENGES]


@challenges_router.get("/{challenge_id}/check", responses={404: {"description": "no such "
                                                                  "challenge"}, **ERRORS})
async def challenge_check(challenge_id: str, raw: Annotated[dict, Depends(raw_params)],
                          s: SettingsDep, _slot: SlotDep) -> dict:
    """``{"met": bool, "why": ...}`` for the run the query describes (the challenge's
    starting query with the free parameters changed): whether the greedy roll-out of its
    exact planning solution meets the goal, and what it did instead when it does not."""
    challenge = BY_ID.get(challenge_id)
    if challenge is None:
        raise HTTPException(404, detail=f"no challenge {challenge_id!r}; GET /api/challenges "
                            "lists them")
    try:
        return await anyio.to_thread.run_sync(challenges.check, challenge, raw, s)
    except SpecError as e:
        raise RequestValidationError(e.detail()) from None
    except RunTimeout as e:
        raise RequestValidationError([{"type": "limit", "loc": ["query", "limit"],
                                       "msg": str(e)}]) from None
