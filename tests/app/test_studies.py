"""Parameter studies (issue 11): the API, its limits, and the numbers of chapters 2 and 6."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.main import app
from app.spec import SpecError
from app.studies import parse_values, parse_window
from rl_core import modelfree as mf
from rl_core.core.mdp import Sampler
from rl_core.core.protocol import ENVIRONMENTS, load

client = TestClient(app)
load()


def study(query: str) -> dict:
    r = client.get("/api/studies/result?" + query)
    assert r.status_code == 200, r.text
    return r.json()


def test_values_take_powers_of_two():
    assert parse_values("2^-7..2^-2") == [2.0 ** e for e in range(-7, -1)]
    assert parse_values("0.1, 2^1,3") == [0.1, 2.0, 3.0]


def test_a_study_point_is_the_runs_curve_mean_over_the_window():
    """The mean over runs of per-run window means equals the window mean of the mean curve
    (both are sums of the same numbers): exact up to round-off."""
    base = "env=bandit&algorithm=epsilon_greedy&runs=50&steps=100&epsilon=0.1"
    out = study(base + "&sweep=epsilon&values=0.1&metric=average_reward&window=11:60")
    run = client.get("/api/runs/result?" + base).json()
    assert out["window"] == [11, 60] and out["runs"] == 50 and out["status"] == "complete"
    assert out["mean"][0] == pytest.approx(np.mean(run["curves"]["average_reward"][10:60]),
                                           abs=1e-12)
    assert 0 < out["se"][0] < 0.2


@pytest.mark.parametrize("query", [
    "algorithm=epsilon_greedy&sweep=epsilon&values=0,2^-4,0.5",
    "algorithm=ucb&sweep=c&values=2^-2..2^1",
    "algorithm=gradient_bandit&sweep=alpha&values=0.1,4",
    "algorithm=epsilon_greedy&epsilon=0&alpha=0.1&sweep=q0&values=0,5",
    "algorithm=epsilon_greedy&sweep=mean&values=-1,2",  # a testbed's parameter: run by run
])
def test_each_study_point_is_its_own_runs_curve_and_the_ses_are_per_run(query):
    """Kills: a value's point taken from another value's runs, or from other problems than
    its own run's. A study (its values side by side where the algorithm can, else one run per
    value) gives each value its own run's window mean with the seed, to round-off; and the
    SE, the spread of per-run means, is bit for bit that of the value studied alone."""
    base = "env=bandit&runs=30&steps=40&seed=11&"
    out = study(base + query + "&metric=optimal_action&window=4:33")
    sweep = query.split("sweep=")[1].split("&")[0]
    assert out["status"] == "complete" and len(out["mean"]) == len(out["values"]) >= 2
    for x, mean, se in zip(out["values"], out["mean"], out["se"], strict=True):
        fixed = base + query.split("&sweep=")[0] + f"&{sweep}={x}"
        curve = client.get("/api/runs/result?" + fixed).json()["curves"]["optimal_action"]
        assert mean == pytest.approx(np.mean(curve[3:33]), abs=1e-12)
        alone = study(fixed + f"&sweep={sweep}&values={x}&metric=optimal_action&window=4:33")
        assert alone["mean"] == [mean] and alone["se"] == [se] and 0 < se < 0.2
    assert len(set(out["mean"])) == len(out["mean"])  # the values differ


def test_model_free_studies_report_per_run_spread():
    out = study("env=gridworld&preset=cliff&algorithm=sarsa&runs=5&episodes=30&sweep=alpha"
                "&values=0.1,0.5&metric=episode_return")
    assert len(out["mean"]) == 2 and all(se > 0 for se in out["se"])


def test_stream_sends_one_frame_per_value_then_done():
    r = client.get("/api/studies/stream?env=bandit&runs=20&steps=20&sweep=epsilon"
                   "&values=2^-3..2^-1&metric=optimal_action")
    assert r.text.count("event: frame") == 3 and "event: done" in r.text
    # the axis reads the curve's own label and unit, not its field name
    meta = json.loads(r.text.split("event: meta\ndata: ", 1)[1].split("\n", 1)[0])
    assert meta["metric"] == "optimal_action" and meta["metric_label"] == "% optimal action"
    assert meta["unit"] == "step" and meta["window"] == [1, 20]


@pytest.mark.parametrize("query, param", [
    ("sweep=epsilon&values=0.1&metric=nope", "metric"),
    ("sweep=epsilon&values=x&metric=average_reward", "values"),
    ("sweep=epsilon&values=0.1&metric=average_reward&window=9:3", "window"),
    ("sweep=epsilon&values=2^-2..2^1&metric=average_reward", "epsilon"),
    ("runs=10000&steps=5000&sweep=epsilon&values=0.1,0.2&metric=average_reward", "values"),
])
def test_bad_studies_are_422s_naming_the_parameter(query, param):
    r = client.get("/api/studies/result?env=bandit&" + query)
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"][-1] == param


@pytest.mark.parametrize("path", ["/api/studies/result", "/api/studies/stream"])
@pytest.mark.parametrize("values", ["2^" + "9" * 5000, "2^-" + "9" * 5000 + "..2^1",
                                    "2^1000..2^1001", "2^99999", "2^x"],
                         ids=["5000-digit", "5000-digit-range", "overflow", "5-digit", "x"])
def test_a_huge_or_malformed_exponent_is_a_422_naming_values(path, values):
    # int() refuses strings over 4,300 digits, and 2.0 ** 1000 overflows: neither is a 500.
    r = client.get(path, params={"env": "bandit", "algorithm": "epsilon_greedy",
                                 "metric": "average_reward", "sweep": "epsilon",
                                 "values": values})
    assert r.status_code == 422, r.text[:200]
    assert r.json()["detail"][0]["loc"][-1] == "values"
    assert "2^-64 and 2^64" in r.json()["detail"][0]["msg"]


@pytest.mark.parametrize("values", ["\u0660.\u0661", "0.1,\u0661", "2^-\u0663",
                                    "2^\u0661..2^\u0663", "1_0", "0x10"])
def test_values_take_ascii_numbers_only_as_last_event_id_does(values):
    with pytest.raises(SpecError) as e:
        parse_values(values)
    assert e.value.param == "values"


def test_window_takes_ascii_digits_only():
    with pytest.raises(SpecError) as e:
        parse_window("\u0661:\u0663")
    assert e.value.param == "window"


@pytest.mark.parametrize("order", [1, -1])
def test_the_work_limit_counts_every_values_own_length(order):
    # 200 runs x (1 + 31 x 100,000) steps is 620 million steps, whichever value comes first.
    # (Parsed, not requested: before the fix the request would start them all.)
    from app.settings import Settings
    from app.studies import parse_study

    values = ",".join((["1"] + ["100000"] * 31)[::order])
    with pytest.raises(SpecError) as e:
        parse_study({"env": "bandit", "algorithm": "epsilon_greedy", "metric": "average_reward",
                     "runs": 200, "sweep": "steps", "values": values}, Settings())
    assert e.value.param == "values" and "620,000,200" in e.value.message


def test_the_work_limit_counts_swept_runs_too():
    from app.settings import Settings
    from app.studies import parse_study

    raw = {"env": "bandit", "algorithm": "epsilon_greedy", "metric": "average_reward",
           "steps": 1000, "sweep": "runs", "values": "1,1000,1000"}
    with pytest.raises(SpecError) as e:
        parse_study(raw, Settings(max_study_work=2_000_000))  # 2,001,000 steps in all
    assert e.value.param == "values"
    parse_study(raw, Settings(max_study_work=2_001_000))  # exactly at the limit


@pytest.mark.parametrize("query", [
    "algorithm=gradient_bandit&sweep=baseline&values=0,1",
    "algorithm=epsilon_greedy&sweep=granularity&values=1,2",
    "algorithm=epsilon_greedy&sweep=testbed&values=1"])
def test_only_a_numeric_parameter_can_be_swept(query):
    r = client.get("/api/studies/result?env=bandit&metric=average_reward&" + query)
    assert r.status_code == 422, r.text[:200]
    assert r.json()["detail"][0]["loc"][-1] == "sweep"


def test_study_page_and_lessons_open():
    from app.lessons import LESSONS

    for lesson in LESSONS:
        for link in lesson.links:
            assert client.get(link.url).status_code == 200, link.url
    books = {lesson.id: lesson.book for lesson in LESSONS}
    assert books["example-6-6"] == "Example 6.6" and books["example-6-5"] == "Example 6.5"
    assert books["example-6-2"] == "Example 6.2" and "Figure 6.2" in books["figure-6-2"]


def test_figure_2_6_epsilon_greedy_peaks_between_1_32_and_1_8():
    """200 runs x 1000 steps: a point's SE is about 0.02 (printed by the study); the book's
    curve is about 1.1-1.3 at the peak and 0.15-0.3 lower at 1/128 and 1/4 (several SEs)."""
    out = study("env=bandit&algorithm=epsilon_greedy&runs=200&steps=1000&sweep=epsilon"
                "&values=2^-7..2^-2&metric=average_reward")
    mean = np.array(out["mean"])
    assert max(out["se"]) < 0.04
    assert out["values"][int(mean.argmax())] in (1 / 32, 1 / 16, 1 / 8)
    assert mean.max() - mean[0] > 3 * 0.04 and mean.max() - mean[-1] > 3 * 0.04


def test_example_6_7_q_learning_goes_left_more_than_double_q():
    """Left-from-A fraction over episodes 1-50, 200 runs (a fraction's SE <= 0.5/sqrt(200)
    = 0.035 per run mean): Q-learning's is about 0.75, Double Q's about 0.45; both well
    apart from each other and Q-learning's far above the optimal 5%."""
    q = "env=maximization_bias&epsilon=0.1&alpha=0.1&runs=200&episodes=50&sweep=alpha" \
        "&values=0.1&metric=left_from_a&window=1:50&algorithm="
    ql, dq = study(q + "q_learning"), study(q + "double_q_learning")
    assert ql["mean"][0] > 0.5
    assert ql["mean"][0] - dq["mean"][0] > 4 * (ql["se"][0] ** 2 + dq["se"][0] ** 2) ** 0.5
    late = client.get("/api/runs/result?env=maximization_bias&algorithm=double_q_learning"
                      "&runs=300&episodes=300").json()["curves"]["left_from_a"][-100:]
    assert 0.02 < np.mean(late) < 0.12  # near 5% (its SE over 100 episodes ~0.004)


def test_the_sampler_draws_b_rewards_from_n_minus_0_1_1():
    mdp = ENVIRONMENTS["maximization_bias"].build({"n_b_actions": 10, "b_mean": -0.1}, None)
    sampler = Sampler(mdp, np.random.default_rng(3))
    r = np.array([sampler.step(1, 4)[1] for _ in range(20000)])
    assert abs(r.mean() + 0.1) < 4 / np.sqrt(20000) and abs(r.std() - 1) < 0.03
    assert mdp.expected_reward[1, 4] == -0.1  # DP sees the mean only


def test_figure_6_2_batch_td_ends_below_batch_mc():
    base = ("/api/runs/result?env=randomwalk&batch=true&alpha=0.001&alpha_schedule=constant"
            "&q0=0.5&episodes=100&runs=100&algorithm=")
    td = client.get(base + "td0").json()["curves"]
    mc = client.get(base + "mc_prediction").json()["curves"]
    # Both see the same episodes (run i's seed is seed + i for each): the comparison is
    # paired, so the unpaired 2-SE bound below is conservative. Observed: 0.043 against 0.054.
    gap = np.mean(mc["rms_error"][50:]) - np.mean(td["rms_error"][50:])
    assert gap > 2 * (mc["rms_error_se"][-1] ** 2 + td["rms_error_se"][-1] ** 2) ** 0.5


def test_batch_td_is_the_fixed_point_of_sweeping_with_a_small_alpha():
    batch, v = mf.Batch(4, 1.0), [0.5] * 4
    data = [(1, 0.0, 2, False), (2, 1.0, 3, True), (1, 0.0, 0, True), (2, 0.0, 1, False),
            (1, 0.0, 2, False), (2, 1.0, 3, True)]
    for t in data:
        batch.transition(*t)
    batch.td_values(v)
    w = np.full(4, 0.5)
    w[[0, 3]] = 0.0
    for _ in range(200_000):  # the book's procedure: sum the increments, then apply
        inc = np.zeros(4)
        for s, r, s2, term in data:
            inc[s] += 0.001 * (r + (0 if term else w[s2]) - w[s])
        w += inc
        if np.abs(inc).max() < 1e-12:
            break
    assert v[1] == pytest.approx(w[1], abs=1e-6) and v[2] == pytest.approx(w[2], abs=1e-6)


def test_exercise_2_10_shown_context_beats_hidden_and_hidden_is_worth_0_5():
    base = ("/api/runs/result?env=contextual_bandit&preset=exercise-2.10&runs=500&steps=500"
            "&algorithm=epsilon_greedy&show_context=")
    shown = client.get(base + "true").json()["curves"]["average_reward"]
    hidden = client.get(base + "false").json()["curves"]["average_reward"]
    # 500 steps x 500 runs of Bernoulli rewards: a mean's SE is about 0.5/sqrt(250000) = 0.001
    assert abs(np.mean(hidden) - 0.5) < 0.005
    assert np.mean(shown[-100:]) > 0.53 and np.mean(shown) - np.mean(hidden) > 0.02


def test_contextual_runs_draw_one_row_of_arms_per_task():
    r = client.get("/api/runs/result?env=contextual_bandit&preset=testbed&contexts=3"
                   "&runs=10&steps=20&algorithm=ucb").json()
    assert r["env"]["view"] == "contexts" and len(r["q_star"]) == 3
    assert len(r["tasks"]) == 3 and len(r["tasks"][0]["Q"]) == 10 and r["context"] in (0, 1, 2)


def test_maximization_bias_is_viewed_as_each_states_action_values():
    """A and B as rows of bars (a 1x4 grid has no room for B's actions): each row lists its
    state's allowed actions, labelled, with the true values (gamma 1) to mark."""
    env = client.get("/api/runs/result?env=maximization_bias&algorithm=q_learning&episodes=3"
                     "&n_b_actions=4&b_mean=-0.2").json()["env"]
    assert env["view"] == "bars" and env["shape"] is None
    rows = {env["states"][row["state"]]: row for row in env["view_options"]["rows"]}
    assert set(rows) == {"A", "B"}
    assert rows["A"]["labels"] == ["left", "right"] and rows["A"]["reference"] == [-0.2, 0.0]
    assert rows["B"]["labels"] == ["b1", "b2", "b3", "b4"] and rows["B"]["reference"] == [-0.2] * 4
    for name, row in rows.items():
        s = row["state"]
        assert [a for a, ok in enumerate(env["allowed"][s]) if ok] == row["actions"], name


@pytest.mark.parametrize("query", ["env=randomwalk&algorithm=td0",
                                   "env=maximization_bias&algorithm=q_learning"])
def test_curves_of_different_quantities_get_panels_of_their_own(query):
    """A panel is one y axis: an RMS error beside a return, or a % of left actions beside a
    number of steps, would be read on the wrong scale."""
    meta = client.get(f"/api/runs/stream?{query}&episodes=2").text
    meta = json.loads(meta.split("event: meta\ndata: ", 1)[1].split("\n", 1)[0])
    curves = meta["algorithm"]["curves"]  # the environment's own (left_from_a) included
    panels = {}
    for c in curves:
        panels.setdefault(c["panel"], []).append(c["label"])
    assert all(len(labels) == 1 for labels in panels.values()), panels
