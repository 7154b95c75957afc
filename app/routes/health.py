from fastapi import APIRouter

from app.deps import slots
from app.recordings import recordings

router = APIRouter(tags=["health"])


@router.get("/healthz")
async def healthz() -> dict:
    """Liveness: answers while the worker's event loop is free; counts the runs in progress
    and the finished runs this worker keeps recorded."""
    return {"status": "ok", "active_runs": slots.active, "recorded_runs": len(recordings),
            "recorded_bytes": recordings.nbytes, "replays": recordings.hits}
