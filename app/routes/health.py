from fastapi import APIRouter

from app.deps import slots

router = APIRouter(tags=["health"])


@router.get("/healthz")
def healthz() -> dict:
    """Liveness: answers while the worker's event loop is free; counts the runs in progress."""
    return {"status": "ok", "active_runs": slots.active}
