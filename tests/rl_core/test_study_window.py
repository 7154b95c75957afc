"""A parameter study's window (PER_RUN_WINDOW) is a declared parameter: the algorithms that
declare it report each run's means over it, and only they do."""

from __future__ import annotations

import numpy as np
import pytest

import rl_core
from rl_core.bandits import Testbed as Bandit  # not "Test...": pytest would collect it
from rl_core.core.protocol import PER_RUN_WINDOW, algorithms, options
from rl_core.envs.randomwalk import random_walk

ALGORITHMS = algorithms()


def problem_for(alg):
    if alg.problem == "bandit":
        return Bandit(kind="bernoulli", k=3, steps=30)
    return random_walk(5) if alg.prediction else rl_core.make_gridworld("sb-4x4")


@pytest.mark.parametrize("name", list(ALGORITHMS))
def test_a_window_gives_per_run_means_where_it_is_declared(name):
    """Kills: a family reading the window under another name (no per_run), an algorithm
    declaring it without reporting it, or reporting it undeclared."""
    alg = ALGORITHMS[name]
    declared = PER_RUN_WINDOW in alg.hidden
    runs = (alg.runs,) if alg.runs is not None else ()
    p = options(alg.params + runs + alg.hidden, **({"runs": 3} if runs else {}),
                **({"episodes": 12} if alg.problem == "mdp" and alg.runs else {}),
                **({"per_run_window": "2:9"} if declared else {}))
    last = list(alg.run(problem_for(alg), p, 4))[-1]
    assert ("per_run" in last.results) == declared
    if declared:
        means = last.results["per_run"]
        assert means and all(len(np.asarray(x)) == 3 for x in means.values())
        # each run's mean over episodes (or steps) 2..9, not over the whole run
        whole = options(alg.params + runs + alg.hidden, runs=3, **(
            {"episodes": 12} if alg.problem == "mdp" else {}), per_run_window="1:")
        assert not all(np.array_equal(means[k], list(alg.run(problem_for(alg), whole, 4))[-1]
                                      .results["per_run"][k]) for k in means)


def test_the_window_is_declared_by_every_method_that_repeats_runs_but_no_form_shows_it():
    with_runs = {n for n, a in ALGORITHMS.items() if a.runs is not None}
    declared = {n for n, a in ALGORITHMS.items() if PER_RUN_WINDOW in a.hidden}
    # off-policy prediction averages its runs itself, its curves already per episode over runs
    assert declared == with_runs - {"mc_off_policy_prediction"}
    assert all(PER_RUN_WINDOW not in a.params for a in ALGORITHMS.values())
