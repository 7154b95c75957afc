"""The world API for an editor: a world's problems, all at once."""

from __future__ import annotations

from typing import Annotated

import anyio
from fastapi import APIRouter, Depends
from fastapi.exceptions import RequestValidationError

from app import worlds
from app.deps import SettingsDep, raw_params
from app.routes.api import ERRORS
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
