"""Contextual bandits (S&B section 2.9, Exercise 2.10): several k-armed tasks, one per step.

Like the k-armed testbed (``bandit.py``) it is not an MDP (the task drawn does not depend on
the action), so it has no Gymnasium env; the sections follow toy_text's all the same.

## Description
On every step one of ``contexts`` k-armed tasks is drawn uniformly at random (independently
per run). With ``show_context`` the agent is told which task it faces (a context, such as the
colour of a slot machine) and keeps its estimates per task; without it, it sees one bandit
whose rewards change from step to step.

## Action Space
The k arms of the task, labelled 1 .. k.

## Observation Space
The step's task, 0 .. contexts - 1, when ``show_context``; else nothing.

## Starting State
A task drawn uniformly. ``preset`` ``exercise-2.10``: two 2-armed tasks, A with true values
(0.1, 0.2) and B with (0.9, 0.8); ``testbed``: ``contexts`` Gaussian 10-armed testbeds (q*(a)
~ N(0, 1)), drawn per run from the seed.

## Rewards
As the task's arm pays: Bernoulli(q*(A)) in ``exercise-2.10``, N(q*(A), 1) in ``testbed``.

## Episode End
After ``steps`` steps.

## Arguments
``preset`` (``exercise-2.10`` or ``testbed``), ``contexts`` (2), ``show_context`` (true),
``k`` (10), ``steps`` (1000).

## References
Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018), section 2.9 and
Exercise 2.10.

## Version History
- Exercise 2.10's two tasks and a testbed of several Gaussian tasks.
"""

from __future__ import annotations

from rl_core.bandits import Testbed
from rl_core.core.protocol import Environment, Limits, Param, Values, register

EXERCISE_2_10 = ((0.1, 0.2), (0.9, 0.8))  # tasks A and B, arms 1 and 2


def build(v: Values, limits: Limits) -> Testbed:
    if v["preset"] == "exercise-2.10":
        return Testbed("bernoulli", 2, v["steps"], contexts=2, show_context=v["show_context"],
                       values=EXERCISE_2_10)
    return Testbed("gaussian", v["k"], v["steps"], contexts=v["contexts"],
                   show_context=v["show_context"])


register(Environment(
    "contextual_bandit", "Contextual bandit", "Several k-armed tasks, one drawn per step",
    "bandit", (
        Param("preset", "choice", "exercise-2.10", "exercise-2.10: tasks A (0.1, 0.2) and B "
              "(0.9, 0.8), Bernoulli rewards; testbed: `contexts` Gaussian 10-armed testbeds",
              choices=("exercise-2.10", "testbed"), names=True),
        Param("contexts", "int", 2, "testbed preset: how many tasks", lo=2, hi=20),
        Param("show_context", "bool", True, "the agent is told the step's task (and keeps "
              "estimates per task)"),
        Param("k", "int", 10, "testbed preset: arms per task", lo=2, hi=100),
        Param("steps", "int", 1000, "time steps per run", lo=1, hi=100_000),
    ), build, book="S&B 2.9, Exercise 2.10", order=95, default_algorithm="epsilon_greedy"))
