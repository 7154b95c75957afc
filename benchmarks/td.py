"""Tabular Q-learning steps per second: rl_core's sampler against stepping Gymnasium directly.

Run: python benchmarks/td.py
Both run rl_core's own epsilon-greedy Q-learning on FrozenLake 8x8 (slippery), best of 3; the
only difference is where the next state comes from: our Sampler, or
gymnasium.make("FrozenLake-v1", map_name="8x8").step().
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's code

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import rl_core  # noqa: E402
from rl_core.algorithms.q_learning import q_learning  # noqa: E402
from rl_core.algorithms.sarsa import sarsa  # noqa: E402
from rl_core.core.mdp import Sampler  # noqa: E402
from rl_core.core.protocol import algorithms, options  # noqa: E402
from rl_core.envs.frozenlake import frozenlake  # noqa: E402
from rl_core.modelfree import episodes as learner_episodes  # noqa: E402
from rl_core.modelfree import repeated  # noqa: E402


def ModelFreeParams(**given):  # noqa: N802 - the options of a TD control method
    return options(algorithms()["sarsa"].params, **given)

EPISODES = 3000


class GymnasiumSampler(Sampler):
    """Our sampler's interface, but every transition comes from Gymnasium's env.step."""

    def __init__(self, mdp, rng):
        super().__init__(mdp, rng)  # keeps the same uniform stream for the agent's choices
        env = gym.make("FrozenLake-v1", map_name="8x8")
        env.reset(seed=0)
        raw = env.unwrapped

        def step(s, a):
            raw.s = s  # the learner is in s; Gymnasium's own step draws s'
            s_next, r, terminated, _truncated, _ = env.step(a)
            return int(s_next), float(r), terminated

        def reset():
            return int(env.reset()[0])

        self.step, self.reset = step, reset


def best_of(n, fn):
    times = []
    for _ in range(n):
        t = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t)
    return min(times), result


def main() -> None:
    mdp = frozenlake("8x8")
    p = ModelFreeParams(gamma=0.99, alpha=0.1, epsilon=0.1, episodes=EPISODES)

    def run():
        return list(q_learning(mdp, p, np.random.default_rng(0)))[-1].step

    ours_time, ours_steps = best_of(3, run)
    learner_episodes.Sampler = GymnasiumSampler  # the same learner code, Gymnasium's transitions
    try:
        gym_time, gym_steps = best_of(3, run)
    finally:
        learner_episodes.Sampler = Sampler
    ours_rate, gym_rate = ours_steps / ours_time, gym_steps / gym_time
    print(f"Q-learning, FrozenLake 8x8, {EPISODES} episodes (a snapshot per episode), best of 3")
    print(f"  rl_core sampler: {ours_steps:>8} steps in {ours_time:6.2f} s = "
          f"{ours_rate:>9,.0f} steps/s")
    print(f"  gymnasium step : {gym_steps:>8} steps in {gym_time:6.2f} s = "
          f"{gym_rate:>9,.0f} steps/s")
    print(f"  ratio: {ours_rate / gym_rate:.1f}x")

    cliff = rl_core.make_gridworld("cliff")
    pc = ModelFreeParams(alpha=0.5, epsilon=0.1, episodes=500)
    for alg in (sarsa, q_learning):
        t = time.perf_counter()
        last = list(repeated(lambda rng, alg=alg: alg(cliff, pc, rng), 50, 0))[-1]
        print(f"cliff walking, {alg.__name__:>10}, 50 runs x 500 episodes: "
              f"{time.perf_counter() - t:5.2f} s (last-episode mean return "
              f"{last.metrics['episode_return']:.1f})")


if __name__ == "__main__":
    main()
