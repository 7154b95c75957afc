"""The run contract over HTTP: catalog, result, stream, frames, bad input, limits."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.catalog import ALGORITHMS, ENVIRONMENTS, fits
from app.deps import get_settings
from app.main import app
from app.settings import Settings
from rl_core.modelfree import lockstep

from .sse import parse_sse

client = TestClient(app)

# A small run of each kind, by what the algorithm counts.
SMALL = {"iterations": {"max_sweeps": 3}, "episodes": {"episodes": 2, "max_steps": 50},
         "steps": {"steps": 5, "runs": 10}}
ENV = {"gridworld": {"preset": "sb-4x4"}, "frozenlake": {"preset": "4x4"},
       "randomwalk": {}, "bandit": {"testbed": "bernoulli"}}
PAIRS = [(e, a) for e in ENVIRONMENTS for a in fits(e)]


def small(algorithm):
    return SMALL[next(iter(ALGORITHMS[algorithm].counters))]


def params(env, algorithm, **extra):
    return {"env": env, "algorithm": algorithm, **ENV.get(env, {}), **small(algorithm),
            **extra}


def events(query, headers=None):
    r = client.get("/api/runs/stream", params=query, headers=headers or {})
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("text/event-stream")
    return parse_sse(r.text)


def check_order(evs):
    assert evs[0]["event"] == "meta" and evs[0].get("retry")
    assert evs[-1]["event"] == "done"
    frames = evs[1:-1]
    assert frames and all(e["event"] == "frame" for e in frames)
    ids = [int(e["id"]) for e in frames]
    assert ids == list(range(1, len(ids) + 1))
    assert [e["data"]["id"] for e in frames] == ids
    return [e["data"] for e in frames]


def replay_v(frames, n_states):
    v = np.full(n_states, np.nan)
    for f in frames:
        if "V" in f:
            v = np.array(f["V"], dtype=float)
        for s, x in f.get("dV", []):
            v[s] = x
    return v


def test_catalog_endpoints():
    envs = {e["name"]: e for e in client.get("/api/environments").json()}
    algs = {a["name"]: a for a in client.get("/api/algorithms").json()}
    assert set(envs) == set(ENVIRONMENTS) >= {"gridworld", "frozenlake", "randomwalk", "bandit"}
    assert set(algs) == set(ALGORITHMS)
    gamma = next(p for p in algs["value_iteration"]["params"] if p["name"] == "gamma")
    assert (gamma["min"], gamma["max"], gamma["default"]) == (0.0, 1.0, 1.0) and gamma["help"]
    assert "sarsa" in envs["gridworld"]["algorithms"] and envs["bandit"]["algorithms"] == [
        "epsilon_greedy", "ucb", "gradient_bandit", "thompson"]


@pytest.mark.parametrize("env, algorithm", PAIRS)
def test_every_pair_streams_to_done(env, algorithm):
    evs = events(params(env, algorithm))
    check_order(evs)
    assert evs[-1]["data"]["status"] in ("converged", "policy_stable", "budget_exhausted")
    assert evs[0]["data"]["spec"]["algorithm"] == algorithm


@pytest.mark.parametrize("env, algorithm", [("gridworld", "value_iteration"),
                                            ("gridworld", "policy_evaluation"),
                                            ("frozenlake", "q_learning"),
                                            ("randomwalk", "td0")])
def test_last_frame_equals_result(env, algorithm):
    q = params(env, algorithm, precision=17, granularity="state" if algorithm in (
        "value_iteration", "policy_evaluation") else "step")
    frames = check_order(events(q))
    q.pop("precision")
    result = client.get("/api/runs/result", params=q).json()
    v = replay_v(frames, len(result["V"]))
    assert np.array_equal(v, np.array(result["V"]))
    assert frames[-1].get("status", "budget_exhausted") == result["status"]


def replay_rows(frames, name):
    """The array ``name`` after all frames: whole when sent, else its changed rows."""
    a = None
    for f in frames:
        if name in f:
            a = [list(row) for row in f[name]]
        for s, row in f.get("d" + name, []):
            a[s] = row
    return a


@pytest.mark.parametrize("query, name, key", [
    ({"env": "frozenlake", "preset": "8x8", "algorithm": "value_iteration"}, "pi", "policy"),
    ({"env": "frozenlake", "preset": "4x4", "algorithm": "q_learning", "episodes": 200},
     "Q", "Q")])
def test_policy_and_q_changes_come_as_rows_and_replay_to_the_result(query, name, key):
    frames = check_order(events({**query, "precision": 17}))
    # most frames that change it send only the changed rows
    assert sum("d" + name in f for f in frames) > sum(name in f for f in frames)
    result = client.get("/api/runs/result", params=query).json()
    assert replay_rows(frames, name) == result[key]


def test_result_fields_full_precision():
    r = client.get("/api/runs/result", params={"env": "gridworld", "preset": "sb-4x4",
                                               "algorithm": "policy_evaluation", "gamma": 1})
    body = r.json()
    assert body["status"] == "converged" and body["iterations"] > 100
    assert len(body["V"]) == 16 and len(body["Q"]) == 16 and len(body["policy"][0]) == 4
    assert abs(body["V"][1] + 14) < 1e-4 and body["V"][1] != round(body["V"][1], 4)
    assert body["curves"]["delta"][0] == 1.0 and body["env"]["shape"] == [4, 4]
    assert body["env"]["action_labels"] == ["up", "right", "down", "left"]


def test_stream_delta_keeps_its_significant_digits():
    # precision 4 rounds values to 4 decimals, but a delta of 1e-6 must not become 0 (it is
    # drawn on a log axis): it keeps 4 significant digits of the exact result's delta.
    q = {"env": "gridworld", "preset": "sb-5x5", "algorithm": "value_iteration",
         "gamma": 0.9, "precision": 4}
    frames = [json.loads(line) for line in client.get("/api/runs/frames", params=q).text
              .splitlines()][1:-1]
    deltas = [f["m"]["delta"] for f in frames if "delta" in f.get("m", {})]
    exact = client.get("/api/runs/result", params=q).json()["curves"]["delta"]
    assert len(deltas) == len(exact) and 0 < exact[-1] < 1e-5
    assert all(d == float(f"{e:.4g}") for d, e in zip(deltas, exact, strict=True))


def test_runs_average_curves_with_standard_errors():
    body = client.get("/api/runs/result", params={
        "env": "gridworld", "preset": "cliff", "algorithm": "sarsa", "episodes": 20,
        "runs": 5, "alpha": 0.5}).json()
    assert len(body["curves"]["episode_return"]) == 20
    assert len(body["curves"]["episode_return_se"]) == 20 and body["runs"] == 5
    bandit = client.get("/api/runs/result", params={"env": "bandit", "algorithm": "ucb",
                                                    "runs": 50, "steps": 20}).json()
    assert all(0 <= x <= 1 for x in bandit["curves"]["optimal_action"])
    assert len(bandit["curves"]["average_reward_se"]) == 20


def test_resume_with_last_event_id_yields_exactly_the_rest():
    q = params("gridworld", "value_iteration", granularity="state", max_sweeps=2)
    full = check_order(events(q))
    for n in (1, 7, len(full) - 1):
        rest = events(q, headers={"Last-Event-ID": str(n)})
        assert rest[0]["event"] == "meta" and rest[-1]["event"] == "done"
        assert [e["data"] for e in rest[1:-1]] == full[n:]


def test_every_keeps_one_in_n_and_always_the_last():
    q = params("gridworld", "value_iteration", granularity="state", max_sweeps=2)
    full = check_order(events(q))
    thin = check_order(events({**q, "every": 5}))
    assert len(thin) == -(-len(full) // 5)
    assert thin[-1]["note"] == full[-1]["note"] and thin[-1]["id"] == len(thin)


def test_state_backups_send_only_the_changed_entry():
    frames = check_order(events(params("gridworld", "policy_evaluation", granularity="state",
                                       max_sweeps=1)))
    assert "V" in frames[0]
    assert all("V" not in f and len(f.get("dV", [])) <= 1 for f in frames[1:-1])


def test_same_url_same_stream_and_other_seed_other_stream():
    q = params("frozenlake", "q_learning", granularity="step", episodes=3)
    a, b = events(q), events(q)
    assert [e["data"] for e in a[1:-1]] == [e["data"] for e in b[1:-1]]
    c = events({**q, "seed": 1})
    assert [e["data"] for e in a[1:-1]] != [e["data"] for e in c[1:-1]]


def test_ndjson_frames_match_the_stream():
    q = params("gridworld", "sarsa", granularity="step")
    r = client.get("/api/runs/frames", params=q)
    assert r.headers["content-type"].startswith("application/x-ndjson")
    lines = [json.loads(line) for line in r.text.splitlines()]
    assert lines[0]["event"] == "meta" and lines[-1]["event"] == "done"
    assert lines[1:-1] == [e["data"] for e in events(q)[1:-1]]


def test_post_json_body_on_all_three():
    body = {"env": "gridworld", "preset": "sb-4x4", "algorithm": "value_iteration",
            "gamma": 1.0, "in_place": True}
    assert client.post("/api/runs/result", json=body).json()["status"] == "converged"
    assert parse_sse(client.post("/api/runs/stream", json=body).text)[-1]["event"] == "done"
    assert client.post("/api/runs/frames", json=body).text.count("\n") >= 3
    bad = client.post("/api/runs/result", json={**body, "gamma": 2})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["query", "gamma"]
    assert client.post("/api/runs/result", json=[1, 2]).status_code == 422
    listed = client.post("/api/runs/result", json={**body, "gamma": [0.9, 1]})
    assert listed.status_code == 422 and listed.json()["detail"][0]["loc"] == ["query", "gamma"]
    assert "one value" in listed.json()["detail"][0]["msg"]
    assert client.post("/api/runs/result", content=b"{nope",
                       headers={"content-type": "application/json"}).status_code == 422


@pytest.mark.parametrize("query, param, words", [
    ({"env": "mars"}, "env", "one of"),
    ({"env": "bandit", "algorithm": "value_iteration"}, "algorithm", "does not apply"),
    ({"algorithm": "sarsa", "env": "gridworld", "gamma": "1.5"}, "gamma", "<= 1"),
    ({"algorithm": "sarsa", "episodes": "-3"}, "episodes", ">= 1"),
    ({"algorithm": "sarsa", "alpha": "abc"}, "alpha", "a number"),
    ({"algorithm": "sarsa", "episodes": "2.5"}, "episodes", "whole number"),
    ({"map": "S..G/..", "algorithm": "value_iteration"}, "map", "ragged"),
    ({"map": "S" + "." * 20_000}, "map", "over the limit of 10000"),
    ({"map": "S" + "." * 60_000}, "map", "characters long"),
    ({"map": "S.Q."}, "map", "unknown letter 'Q' at (row 0, column 2)"),
    ({"algorithm": "value_iteration", "alpha": "0.5"}, "alpha", "does not apply"),
    ({"colour": "red"}, "colour", "unknown parameter"),
    ({"env": "bandit", "algorithm": "thompson"}, "testbed", "bernoulli"),
    ({"env": "bandit", "runs": 10_000, "steps": 100_000}, "steps", "RLC_MAX_RUNS_X_STEPS"),
    ({"algorithm": "sarsa", "episodes": 1_000_000, "runs": 1000}, "episodes",
     "RLC_MAX_EPISODES"),
    ({"env": "randomwalk", "n_states": 4}, "n_states", "odd"),
    ({"slippery": "maybe", "env": "frozenlake"}, "slippery", "true or false"),
    ({"gamma": "nan"}, "gamma", "a number"),
])
def test_bad_input_gets_422_naming_the_parameter(query, param, words):
    for path in ("/api/runs/result", "/api/runs/stream", "/api/runs/frames"):
        r = client.get(path, params=query)
        assert r.status_code == 422, (path, r.text)
        detail = r.json()["detail"][0]
        assert detail["loc"][-1] == param and words in detail["msg"], detail


def test_repeated_parameter_and_bad_last_event_id():
    r = client.get("/api/runs/result?gamma=0.5&gamma=0.9")
    assert r.status_code == 422 and "2 times" in r.json()["detail"][0]["msg"]
    r = client.get("/api/runs/stream", headers={"Last-Event-ID": "seven"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["header", "last-event-id"]


def test_worker_full_gives_503_with_retry_after():
    app.dependency_overrides[get_settings] = lambda: Settings(max_streams=0)
    try:
        for path in ("/api/runs/stream", "/api/runs/result", "/api/runs/frames"):
            r = client.get(path)
            assert r.status_code == 503 and r.headers["retry-after"] == "5"
            assert "RLC_MAX_STREAMS" in r.json()["detail"]
    finally:
        app.dependency_overrides.clear()


def test_time_limit_ends_stream_with_error_event():
    app.dependency_overrides[get_settings] = lambda: Settings(max_seconds=0.0)
    try:
        evs = events({"algorithm": "policy_evaluation", "max_sweeps": 50})
        # Said for a student: what happened and what to do, no setting's name.
        message = evs[-1]["data"]["message"]
        assert evs[-1]["event"] == "error" and "s of computing" in message
        assert "shorter run" in message and "RLC_" not in message
        r = client.get("/api/runs/result", params={"algorithm": "policy_evaluation"})
        assert r.status_code == 422 and "s of computing" in r.json()["detail"][0]["msg"]
        assert "RLC_" not in r.json()["detail"][0]["msg"]
    finally:
        app.dependency_overrides.clear()


def test_time_limit_counts_computing_not_pacing():
    # 258 sweeps paced at 5 ms take over a second on the clock but a few ms of computing:
    # a watched stream must not be cut by the limit meant for runaway work.
    app.dependency_overrides[get_settings] = lambda: Settings(max_seconds=0.3)
    try:
        t0 = time.perf_counter()
        evs = events({"algorithm": "policy_evaluation", "gamma": 1, "delay_ms": 5})
        assert time.perf_counter() - t0 > 0.3 * 2
        assert evs[-1]["event"] == "done", evs[-1]
    finally:
        app.dependency_overrides.clear()


def test_openapi_lists_run_parameters():
    spec = client.get("/openapi.json").json()
    names = {p["name"] for p in spec["paths"]["/api/runs/result"]["get"]["parameters"]}
    assert {"env", "algorithm", "gamma", "alpha", "preset", "map", "seed", "every"} <= names


VALUES = st.one_of(st.text(max_size=12), st.integers(-10**12, 10**12),
                   st.floats(allow_nan=True, allow_infinity=True).map(str),
                   st.sampled_from(["", "true", "1e400", "-0", "4x4", "sb-5x5", "S.G", "#"]))
NAMES = st.sampled_from(sorted({p for a in ALGORITHMS.values() for p in
                                (x.name for x in a.params)} |
                               {p.name for e in ENVIRONMENTS.values() for p in e.params} |
                               {"every", "delay_ms", "precision", "seed", "runs", "bogus"}))


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(env=st.sampled_from(list(ENVIRONMENTS) + ["x"]),
       algorithm=st.sampled_from(list(ALGORITHMS) + ["y"]),
       extra=st.dictionaries(NAMES, VALUES, max_size=4))
def test_generated_requests_never_get_a_500(env, algorithm, extra):
    q = {"env": env, "algorithm": algorithm, **extra}
    # Keep accepted runs small so the property test stays quick.
    fam = ALGORITHMS.get(algorithm)
    if fam is not None:
        q.update({k: v for k, v in small(algorithm).items() if k not in extra})
    q.pop("delay_ms", None)
    r = client.get("/api/runs/result", params=q)
    assert r.status_code in (200, 422), (q, r.status_code, r.text[:300])


def test_slow_stream_gets_keepalive_comments(monkeypatch):
    import time

    from app import scheduling
    from app.runner import Run

    frames = Run.frames

    def slow_frames(self, after=0):  # each frame takes 5x the keep-alive interval
        for frame in frames(self, after):
            time.sleep(0.05)
            yield frame

    monkeypatch.setattr(scheduling, "KEEPALIVE_SECONDS", 0.01)
    monkeypatch.setattr(Run, "frames", slow_frames)
    r = client.get("/api/runs/stream", params={"algorithm": "policy_evaluation",
                                               "max_sweeps": 3})
    assert r.text.count(": keep-alive") >= 3
    check_order(parse_sse(r.text))


def test_bandit_curves_have_every_step_whatever_every_is():
    body = client.get("/api/runs/result", params={"env": "bandit", "runs": 20, "steps": 50,
                                                  "every": 10}).json()
    assert len(body["curves"]["average_reward"]) == 50
    frames = check_order(events({"env": "bandit", "runs": 20, "steps": 50, "every": 10}))
    assert [f["step"] for f in frames] == [10, 20, 30, 40, 50]


def test_frozenlake_random_map_is_made_from_the_seed():
    q = {"env": "frozenlake", "random_size": 6, "algorithm": "value_iteration", "gamma": 0.9}
    a, b = (client.get("/api/runs/result", params={**q, "seed": 3}).json() for _ in range(2))
    c = client.get("/api/runs/result", params={**q, "seed": 4}).json()
    assert a["env"]["shape"] == [6, 6] and a["env"]["cell_kinds"] == b["env"]["cell_kinds"]
    assert a["env"]["cell_kinds"] != c["env"]["cell_kinds"]
    r = client.get("/api/runs/result", params={**q, "random_size": 101})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "random_size"


def test_visits_and_td_error_travel_in_frames_and_the_result():
    """The frames rebuild the result's overlays (whole tables or changed rows), the visits sum
    to the steps taken; runs in lockstep carry run 0's where the compiled kernel counts them
    (numba), none from the numpy engine (100 runs or more without numba)."""
    q = params("gridworld", "sarsa", preset="cliff", episodes=12, precision=17)
    frames = check_order(events(q))
    q.pop("precision")
    result = client.get("/api/runs/result", params=q).json()
    visits, errors = None, None
    for f in frames:
        if "visits" in f:
            visits = [row[:] for row in f["visits"]]
        for s, row in f.get("dvisits", []):
            visits[s] = row
        if "td_error" in f:
            errors = f["td_error"][:]
        for s, x in f.get("dtd_error", []):
            errors[s] = x
    assert visits == result["visits"] and errors == result["td_error"]
    assert all(type(x) is int for row in result["visits"] for x in row)
    assert sum(map(sum, result["visits"])) == result["steps"]
    many = client.get("/api/runs/result", params={**q, "runs": 100, "episodes": 2}).json()
    assert ("visits" in many and "td_error" in many) == lockstep.COMPILED
    ev = client.get("/api/runs/result", params=params("gridworld", "policy_evaluation",
                                                      preset="sb-4x4", gamma=1)).json()
    assert "visits" not in ev and len(ev["greedy"]) == 16
