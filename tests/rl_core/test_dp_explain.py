"""rl_core.dp.explain: the explanation of a backup recomputes the very value the frame shows,
from the V that backup read (the previous sweep's with two arrays, the one just before it in
place, the evaluated V at an improvement), for every state and snapshot of short runs; and
its table shows each outcome's numbers (or one row of expectations for many outcomes).
"""

from __future__ import annotations

import numpy as np
import pytest

import rl_core
from rl_core.core.explain import fixed, fmt
from rl_core.core.mdp import TabularMDP
from rl_core.core.protocol import algorithms, options
from rl_core.dp.explain import (
    EXPECTATION,
    MAX,
    backup_table,
    bellman_terms,
    explain_dp,
    table_decimals,
)

ALGORITHMS = algorithms()


def snapshots(alg, mdp, p):
    return list(alg.run(mdp, p, 0))


@pytest.mark.parametrize("name, given", [
    ("policy_evaluation", {"granularity": "state"}),
    ("policy_evaluation", {"granularity": "state", "in_place": True}),
    ("policy_evaluation", {"granularity": "sweep", "in_place": True}),
    ("policy_evaluation", {"granularity": "sweep"}),
    ("value_iteration", {"granularity": "state"}),
    ("value_iteration", {"granularity": "sweep", "in_place": True}),
    ("policy_iteration", {"granularity": "state"}),
    ("policy_iteration", {"granularity": "state", "theta": 0.5, "max_sweeps": 12}),
])
def test_an_explanation_recomputes_the_value_its_frame_shows(name, given):
    """Kills: a backup explained from the wrong V (the new one for two arrays, the old sweep's
    in place, the states after s for a whole in-place sweep), under another policy, with the
    max for an expectation (or the reverse), of another state or snapshot."""
    alg = ALGORITHMS[name]
    mdp = rl_core.make_gridworld("sb-4x4", slip=0.2)
    p = options(alg.params, **{"gamma": 0.9, "max_sweeps": 3, **given})
    snaps = snapshots(alg, mdp, p)
    chosen = range(1, len(snaps) + 1, max(1, len(snaps) // 12))
    around = [i for i, x in enumerate(snaps, 1) if x.kind == "improvement"]
    assert bool(around) == ("theta" in given)  # the short policy iteration improves
    for upto in sorted({*chosen, *around, *[i - 1 for i in around], len(snaps)}):
        snap = snaps[upto - 1]
        states = (*snap.updated, 9) if snap.kind == "backup" else (1, 6, 14)
        for s in states:
            if snap.kind == "backup" and s not in snap.updated:  # a state the backup left
                v = explain_dp(alg, mdp, p, 0, s, upto)
                assert v["shown"] == replayed(snaps, upto)[s]
                continue
            e = explain_dp(alg, mdp, p, 0, s, upto, rule="max" if name == "value_iteration"
                           else "expectation")
            # edges: Example 4.1's states carry the book's number first ("1 (0, 1)")
            assert e["note"] == snap.note and e["state_name"] == f"{s} {mdp.state_name(s)}"
            if snap.kind == "start":  # overlays: V_0 before the first sweep, no backup yet
                assert (name, upto) == ("policy_evaluation", 1) and snap.iteration == 0
                assert e["heading"] == f"{alg.title} ({alg.book}), before the first sweep"
                assert e["shown"] == snap.v[s] == e["numbers"]["shown"] == 0.0
                assert e["value"] is None and e["table"] is None and e["terms"] is None
                continue
            assert e["heading"] == f"{alg.title} ({alg.book}), sweep {snap.iteration}"
            shown = snap.v[s] if snap.v is not None else snap.v_rows[s]
            assert e["shown"] == shown == e["numbers"]["shown"]
            if snap.kind == "improvement":
                assert e["value"]["value"] == pytest.approx(snap.q[s].max(), abs=1e-12)
                assert e["equation"] == MAX and "V of the policy just evaluated" in e["context"]
                continue
            assert e["value"]["value"] == pytest.approx(shown, abs=1e-12), (upto, s)
            assert e["numbers"]["value"] == e["value"]["value"] == e["terms"]["value"]
            assert e["table"] == backup_table(e["terms"])
            maximum = name == "value_iteration"
            assert e["equation"] == (MAX if maximum else EXPECTATION)
            assert e["value"]["name"] == ("max over actions" if maximum else "Σₐ π(a|s) q(s,a)")
            if p.in_place:
                assert e["context"] == ("γ = 0.9, from V as it was just before this backup "
                                        "(in place: one array).")
            else:
                assert e["context"] == (f"γ = 0.9, from V of sweep {snap.iteration - 1} (two "
                                        "arrays: the old one is read, the new one written).")


def replayed(snaps, upto):
    """V as the frames up to ``upto`` show it (rows applied over the last whole V)."""
    v = None
    for snap in snaps[:upto]:
        if snap.v is not None:
            v = np.array(snap.v)
        for state, value in snap.v_rows.items():
            v[state] = value
    return v


def test_a_terminal_state_is_explained_as_one():
    """Kills: a terminal state given a table or a value, its message lost."""
    alg = ALGORITHMS["policy_evaluation"]
    mdp = rl_core.make_gridworld("sb-4x4")
    e = explain_dp(alg, mdp, options(alg.params, gamma=1.0), 0, 0, 2)
    assert e["message"] == "A terminal state: nothing follows, so its value stays 0."
    assert e["table"] is None and e["value"] is None and e["lines"] == []
    assert e["terms"]["absorbing"] and e["shown"] == 0.0
    live = explain_dp(alg, mdp, options(alg.params, gamma=1.0), 0, 1, 2)
    assert "message" not in live and live["lines"] == [] and not live["terms"]["absorbing"]


def test_a_max_backups_terms_name_its_best_actions_and_outcomes():
    """Kills: an outcome's target without its discount or bootstrapping past the end, the best
    actions off by round-off, an action's q summed over the wrong outcomes."""
    ns = np.array([[[1, 2], [2, 2]], [[1, 1], [1, 1]], [[2, 2], [2, 2]]])
    prob = np.array([[[0.25, 0.75], [1.0, 0.0]], [[1, 0], [1, 0]], [[1, 0], [1, 0]]])
    reward = np.array([[[1.0, 2.0], [2.75, 0.0]], [[0.0] * 2] * 2, [[0.0] * 2] * 2])
    term = np.array([[[False, True], [False, False]], [[True] * 2] * 2, [[True] * 2] * 2])
    mdp = TabularMDP(ns, prob, reward, term, np.eye(3)[0], ("x", "y"))
    v = np.array([0.0, 4.0, -1.0])
    terms = bellman_terms(mdp, v, None, 0, 0.5)
    x, y = terms["actions"]
    assert [o["s_next"] for o in x["outcomes"]] == [1, 2]
    assert [(o["target"], o["product"]) for o in x["outcomes"]] == [(3.0, 0.75), (2.0, 1.5)]
    assert x["q"] == 2.25 and y["q"] == 2.25 and x["pi"] is None
    assert y["outcomes"] == [{"s_next": 2, "name": "2", "p": 1.0, "r": 2.75,
                              "terminated": False, "v_next": -1.0, "target": 2.25,
                              "product": 2.25}]
    assert terms["value"] == 2.25 and terms["best"] == [0, 1] and terms["mode"] == "max"
    assert (terms["state"], terms["name"], terms["gamma"]) == (0, "0", 0.5)
    table = backup_table(terms)
    assert table == {"columns": ["a", "p", "s′", "r", "V(s′)", "r + γV(s′)", "q(s,a)"],
                     "rows": [["x", "0.25", "1", "1", "4", "3", "2.25"],
                              ["", "0.75", "2 (end)", "2", "—", "2", ""],
                              ["y", "1", "2", "2.75", "−1", "2.25", "2.25"]],
                     "best": [0, 2]}
    pi = np.array([[1 / 3, 2 / 3], [1, 0], [1, 0]])
    mean = bellman_terms(mdp, v, pi, 0, 0.5)
    assert mean["mode"] == "expectation" and mean["best"] == [] and mean["value"] == 2.25
    assert backup_table(mean)["columns"][:3] == ["a", "π(a|s)", "p"]
    assert backup_table(mean)["rows"][0] == ["x", "0.333", "0.25", "1", "1", "4", "3", "2.25"]
    assert backup_table(mean)["rows"][2][:3] == ["y", "0.667", "1"]
    assert backup_table(mean)["rows"][1][:2] == ["", ""]


def test_an_action_with_many_outcomes_is_one_row_of_expectations():
    """Kills: the expectation row's expected reward or V(s') wrong (a terminated outcome's
    V counted), the row not marked best, 12 outcomes already collapsed."""
    n = 14
    ns = np.broadcast_to(np.arange(n), (n, 1, n)).copy()
    prob = np.full((n, 1, n), 1.0 / 13)
    prob[:, 0, 13] = 0.0
    reward = np.broadcast_to(np.arange(n, dtype=float), (n, 1, n)).copy()
    term = np.zeros((n, 1, n), bool)
    term[:, 0, 12] = True  # the 13th outcome ends the episode
    mdp = TabularMDP(ns, prob, reward, term, np.eye(n)[0], ("go",))
    v = np.arange(n, dtype=float) * 2
    terms = bellman_terms(mdp, v, None, 0, 1.0)
    table = backup_table(terms)
    expected_r = sum(range(13)) / 13
    expected_v = sum(2 * k for k in range(12)) / 13
    q = expected_r + expected_v
    assert terms["actions"][0]["q"] == pytest.approx(q, rel=1e-12)
    assert table["rows"] == [["go", "Σ = 1", "any of 13 (expected)", f"E[r] = {fmt(expected_r)}",
                              f"E[V] = {fmt(expected_v)}", fmt(terms["actions"][0]["q"]),
                              fmt(terms["actions"][0]["q"])]]
    assert table["best"] == [0]
    # Two actions of many outcomes, under a policy: each one row, with pi to the table's
    # decimals (edges: one number of decimals per explanation, so every line adds up).
    two = TabularMDP(np.concatenate([ns, ns], 1), np.concatenate([prob, prob], 1),
                     np.concatenate([reward, reward + 1], 1), np.concatenate([term, term], 1),
                     np.eye(n)[0], ("go", "run"))
    pi = np.tile([1 / 3, 2 / 3], (n, 1))
    mean = bellman_terms(two, v, pi, 0, 1.0)
    d = table_decimals(mean)
    rows = backup_table(mean)["rows"]
    assert d == 2 and [r[:3] for r in rows] == [["go", "0.33", "Σ = 1"],
                                                 ["run", "0.67", "Σ = 1"]]
    assert rows[1][4] == f"E[r] = {fixed(expected_r + 1, d)}"
    # the rows as shown add up: E[r] + E[V] is each q, and Σ π q the backup's value
    for r, row in zip(rows, mean["actions"], strict=True):
        er, ev = (float(x.split(" = ")[1]) for x in r[4:6])
        assert fixed(er + ev, d) == r[6] == fixed(row["q"], d)
    assert fixed(sum(float(r[1]) * float(r[6]) for r in rows), d) == fixed(mean["value"], d)
    twelve = TabularMDP(ns[:, :, 1:], np.full((n, 1, 13), 1.0 / 13) * (np.arange(13) < 12)
                        * 13 / 12, reward[:, :, 1:], term[:, :, 1:], np.eye(n)[0], ("go",))
    assert len(backup_table(bellman_terms(twelve, v, None, 0, 1.0))["rows"]) == 12
