"""A state-by-state sweep's partial point (issue 20: the sweep plot was empty until the first
sweep ended). A curve declares ``live``; the page computes the point from the frames' V rows
(timeline.js) as below: the largest |change| of V over the states updated since the last
point. These tests pin the contract the page relies on: the meta says which curve is live, and
the rows the frames carry give, at a sweep's last state, the point the sweep then reports (to
the decimals the frames' V is rounded to: ``precision``), with no field added to a state's
frame."""

import pytest
from fastapi.testclient import TestClient

from app.main import app
from rl_core.core.protocol import Curve
from tests.app.sse import parse_sse

RUNS = {
    "Example 4.1": {"env": "gridworld", "preset": "sb-4x4", "algorithm": "policy_evaluation",
                    "gamma": 1, "granularity": "state", "max_sweeps": 6},
    "maze, value iteration": {"env": "gridworld", "preset": "maze", "algorithm": "value_iteration",
                              "gamma": 0.9, "granularity": "state", "max_sweeps": 4},
    "Example 4.1, full precision": {"env": "gridworld", "preset": "sb-4x4",
                                    "algorithm": "policy_evaluation", "gamma": 1, "precision": 17,
                                    "granularity": "state", "max_sweeps": 12},
    "Example 4.1, two arrays": {"env": "gridworld", "preset": "sb-4x4", "in_place": False,
                                "algorithm": "policy_evaluation", "gamma": 1,
                                "granularity": "state", "max_sweeps": 4},
}


def partials(frames: list[dict], name: str) -> tuple[list, list]:
    """What the page computes: each frame's partial point (None on a frame with a point), and
    the points the sweeps report."""
    v, sofar, out, points = None, None, [], []
    for f in frames:
        rows = f.get("dV") or ([[i, f["V"][i]] for i in f.get("updated", [])] if "V" in f else [])
        if "m" not in f and f.get("updated") and v is not None:
            for i, x in rows:
                sofar = max(sofar or 0.0, abs(x - v[i]))
        if "V" in f:
            v = list(f["V"])
        else:
            for i, x in rows:
                v[i] = x
        if "m" in f:
            points.append(f["m"][name])
            out.append(None)
            sofar = None
        else:
            out.append(sofar)
    return out, points


@pytest.mark.parametrize("run", RUNS.values(), ids=list(RUNS))
def test_a_sweeps_partial_point_grows_to_the_point_it_reports(run):
    with TestClient(app) as client:
        events = parse_sse(client.get("/api/runs/stream", params=run).text)
    meta = next(e["data"] for e in events if e.get("event") == "meta")
    live = [c for c in meta["algorithm"]["curves"] if c["live"]]
    assert [(c["name"], c["live"]) for c in live] == [("delta", "max_abs_change")]
    frames = [e["data"] for e in events if e.get("event") == "frame"]
    states = [f for f in frames if f.get("updated") and "m" not in f]
    assert states and all({"m", "partial"}.isdisjoint(f) for f in states)
    out, points = partials(frames, "delta")
    assert len(points) == run["max_sweeps"] or meta["spec"]["max_sweeps"] >= len(points) > 1
    # mid-sweep there is a point to draw, it never shrinks within a sweep, and the last
    # state of each sweep shows the number the sweep then reports, to the frames' rounding
    # of V (two rounded values: at most one unit of the last decimal apart)
    unit = 10.0 ** -meta["spec"]["precision"]
    ends = [i for i, f in enumerate(frames) if "m" in f]
    for k, end in enumerate(ends):
        start = ends[k - 1] + 1 if k else 1
        sweep = [x for x in out[start:end] if x is not None]
        assert sweep, f"sweep {k + 1} has no partial point"
        assert sweep == sorted(sweep)
        assert abs(sweep[-1] - points[k]) <= unit * (1 + 1e-9), (k, sweep[-1], points[k])


def test_a_sweep_by_sweep_run_has_no_partial_points():
    with TestClient(app) as client:
        events = parse_sse(client.get("/api/runs/stream", params={
            "env": "gridworld", "preset": "sb-4x4", "algorithm": "policy_evaluation",
            "gamma": 1, "max_sweeps": 5}).text)
    frames = [e["data"] for e in events if e.get("event") == "frame"]
    out, points = partials(frames, "delta")
    assert len(points) == 5 and all(x is None for x in out)


def test_a_curve_names_only_a_partial_point_the_page_knows():
    live = Curve("delta", "Δ", "sweep", live="max_abs_change")
    assert live.describe()["live"] == "max_abs_change"
    assert Curve("delta", "Δ", "sweep").describe()["live"] is None
    with pytest.raises(ValueError, match="live"):
        Curve("delta", "Δ", "sweep", live="mean")
