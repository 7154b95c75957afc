"""A run of one, as a lab page streams it: where numba is installed, TD control goes through
the compiled kernel (rl_core/modelfree/compiled.py) instead of the book's box, and its frames
must be the box's byte for byte, the overlays included (the box is the reference)."""

from __future__ import annotations

import importlib

import pytest

from app.encoder import FrameEncoder
from app.runner import Run
from app.settings import Settings
from app.spec import parse
from rl_core.core.protocol import ALGORITHMS
from rl_core.modelfree import lockstep
from rl_core.modelfree.runs import repeated

SETTINGS = Settings()
METHODS = ("sarsa", "q_learning", "expected_sarsa", "double_q_learning")
WORLDS = {
    "cliff": {"env": "gridworld", "preset": "cliff", "alpha": "0.5", "episodes": "60"},
    # stochastic transitions (a draw per step beside the choices), gamma < 1
    "frozenlake": {"env": "frozenlake", "episodes": "300", "gamma": "0.95", "alpha": "0.1"},
    # normal reward noise, the % left indicator among the metrics
    "maximization_bias": {"env": "maximization_bias", "episodes": "100", "alpha": "0.1"},
    # 1/n step sizes and a decaying epsilon
    "windy": {"env": "gridworld", "preset": "windy", "episodes": "40", "alpha_schedule": "1/n",
              "epsilon_schedule": "exponential", "epsilon_decay": "0.9"},
}


def box_frames(run: Run) -> list[bytes]:
    """The frames the book's box makes of the same run, encoded as the stream encodes."""
    name = run.spec["algorithm"]
    box = getattr(importlib.import_module(f"rl_core.algorithms.{name}"), name)
    problem, options = run.problem, run.options
    encoder = FrameEncoder(run.spec["precision"])
    snaps = repeated(lambda gen: box(problem, options, gen), 1, run.spec["seed"])
    return [encoder.encode(snap, i) for i, snap in enumerate(snaps, 1)]


@pytest.mark.skipif(not lockstep.COMPILED, reason="numba is not installed: the box runs")
@pytest.mark.parametrize("world", WORLDS)
@pytest.mark.parametrize("method", METHODS)
def test_one_run_through_the_kernel_streams_the_box_s_frames(method, world):
    query = {**WORLDS[world], "algorithm": method, "seed": "3"}
    run = Run(parse(query, SETTINGS), SETTINGS)
    frames = [js for _, js in run.frames()]
    assert frames == box_frames(Run(parse(query, SETTINGS), SETTINGS))
    assert b'"visits"' in frames[0] and b'"td_error"' in frames[0]  # the overlays are there


def test_one_run_goes_to_the_kernel_where_numba_is():
    """Which path a run of one takes: the kernel where it is compiled, else the box."""
    from rl_core.modelfree.runs import lockstep_from

    update = next(c.cell_contents for c in ALGORITHMS["sarsa"].run.__closure__
                  if isinstance(c.cell_contents, lockstep.Update))
    assert lockstep_from(update) == (1 if lockstep.COMPILED else 100)
