"""Against a real uvicorn on 127.0.0.1: a client that disconnects stops its run."""

from __future__ import annotations

import time

import httpx
import pytest


def active_runs(url: str) -> int:
    return httpx.get(url + "/healthz", timeout=5).json()["active_runs"]


@pytest.mark.parametrize("path", ["/api/runs/stream", "/api/runs/frames"])
def test_disconnect_stops_the_run(base_url, path):
    # 5000 paced frames would take minutes; the client leaves after three.
    query = {"env": "gridworld", "preset": "sb-4x4", "algorithm": "policy_evaluation",
             "granularity": "state", "delay_ms": 20, "max_sweeps": 400}
    with httpx.Client(timeout=10) as client, client.stream("GET", base_url + path,
                                                           params=query) as r:
        assert r.status_code == 200
        seen = 0
        for line in r.iter_lines():
            if '"kind"' in line:
                seen += 1
                if seen == 2:
                    assert active_runs(base_url) == 1  # while the client reads
                if seen == 3:
                    break  # leaving the iterator closes the connection
    deadline = time.monotonic() + 3
    while active_runs(base_url) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert active_runs(base_url) == 0


def test_result_client_that_leaves_stops_the_run(base_url):
    query = {"env": "bandit", "algorithm": "epsilon_greedy", "runs": 2000, "steps": 10_000}
    with pytest.raises(httpx.ReadTimeout):
        httpx.get(base_url + "/api/runs/result", params=query, timeout=0.5)
    deadline = time.monotonic() + 3
    while active_runs(base_url) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert active_runs(base_url) == 0
