"""Against a real uvicorn on 127.0.0.1: clients that leave, or stop reading, free their slot."""

from __future__ import annotations

import time

import httpx
import pytest

from .test_live_server import active_runs, base_url  # noqa: F401 (a fixture)

LONG_CLIFF = {"env": "gridworld", "preset": "cliff", "algorithm": "q_learning",
              "episodes": 100_000}  # about 10 s of computing


def wait_idle(url: str, seconds: float = 3.0) -> int:
    deadline = time.monotonic() + seconds
    while active_runs(url) and time.monotonic() < deadline:
        time.sleep(0.05)
    return active_runs(url)


@pytest.mark.parametrize("path, extra", [("/lab/explain", {"frame": 100_000_000}),
                                         ("/lab/export.csv", {"table": "curves"}),
                                         ("/api/runs/result", {})])
def test_a_client_that_leaves_a_computing_page_stops_it(base_url, path, extra):  # noqa: F811
    t0 = time.monotonic()
    with pytest.raises(httpx.ReadTimeout):
        httpx.get(base_url + path, params={**LONG_CLIFF, **extra}, timeout=0.5)
    assert wait_idle(base_url) == 0
    assert time.monotonic() - t0 < 4  # not the run's 10 s
