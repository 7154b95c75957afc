from fastapi.testclient import TestClient

from app.main import app


def test_healthz():
    assert TestClient(app).get("/healthz").json() == {
        "status": "ok", "active_runs": 0, "recorded_runs": 0, "recorded_bytes": 0,
        "replays": 0}
