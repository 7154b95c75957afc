"""Runs share the problem their environment built for the same values (app.runner.problems):
a class of distinct seeds builds the grid once, and values a build reads keep it apart."""

from __future__ import annotations

from app.runner import Problems, Run, problems
from app.settings import Settings
from app.spec import parse

S = Settings()


def run(**query) -> Run:
    return Run(parse(query, S), S)


def test_runs_of_one_environment_share_its_problem_whatever_their_seed():
    problems.clear()
    a = run(env="gridworld", preset="cliff", algorithm="sarsa", seed=1)
    b = run(env="gridworld", preset="cliff", algorithm="q_learning", seed=2, alpha=0.5)
    assert a.problem is b.problem
    assert run(env="gridworld", preset="windy", algorithm="sarsa").problem is not a.problem
    assert run(env="gridworld", preset="cliff", slip=0.1).problem is not a.problem


def test_a_build_that_reads_the_seed_is_kept_apart_by_it():
    # A random FrozenLake map is made from the seed: two seeds, two maps.
    problems.clear()
    a = run(env="frozenlake", random_size=6, seed=3)
    b = run(env="frozenlake", random_size=6, seed=4)
    again = run(env="frozenlake", random_size=6, seed=3)
    assert a.problem is not b.problem and a.env != b.env
    assert again.problem is a.problem


def test_the_store_is_bounded_and_a_kept_problem_runs_as_a_fresh_one():
    store = Problems()
    store.MOST = 2
    env = run(env="randomwalk").environment
    values = dict(run(env="randomwalk").spec.values)
    for n in (3, 5, 7):
        store.build(env, {**values, "n_states": n}, S)
    assert len(store._items) == 2
    problems.clear()
    first = run(env="gridworld", preset="cliff", algorithm="sarsa", episodes=5, seed=9)
    fresh = list(first.frames())
    problems.clear()
    run(env="gridworld", preset="cliff", algorithm="sarsa", episodes=1, seed=1)
    shared = run(env="gridworld", preset="cliff", algorithm="sarsa", episodes=5, seed=9)
    assert list(shared.frames()) == fresh


def test_a_kept_problem_is_described_once_and_a_new_one_each_time():
    """Runs of one world share its description (made once: a class of students asks for it at
    every run); a problem not kept (a new world) is described anew, never another's."""
    from app.runner import Run, problems
    from app.settings import Settings
    from app.spec import parse

    s = Settings()
    problems.clear()
    a, b = (Run(parse({"env": "gridworld", "preset": "cliff", "seed": str(i)}, s), s)
            for i in (1, 2))
    assert a.problem is b.problem and a.env is b.env
    assert a.env == a.problem.describe()
    other = Run(parse({"env": "gridworld", "preset": "windy"}, s), s)
    assert other.env == other.problem.describe() and other.env != a.env
