"""Blackjack speed: Figure 5.1's Monte Carlo prediction and Figure 5.3's off-policy runs.

Run: python benchmarks/blackjack.py [--episodes 500000] [--gym-episodes 50000]

1. mc_prediction of stick_20 on the exact model's Sampler, 500,000 episodes, as the app's
   runs read it (the registry's ``blocks``: a snapshot per block of episodes, each episode's
   own snapshot made when read); target under 3 s. Also timed: the same through the app
   (app.runner.Run to its result, every episode's curve points collected), and the registry's
   ``run`` that makes one snapshot per episode.
2. The same learner with every transition from Gymnasium's Blackjack-v1 (sab=True) instead
   (its episodes stepped one by one in Gymnasium and handed to the learner in the same
   blocks), on fewer episodes (per-episode times are compared); target: ours at least 10x
   faster.
3. Figure 5.3: 2 samplings x 100 runs x 10,000 episodes of mc_off_policy_prediction; under 5 s.
A plain reference loop (10 million float additions) is timed in the same run, so the printed
ratios stay comparable on a busy or a slower machine.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import deque
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's code

import gymnasium as gym  # noqa: E402

from app.runner import Run  # noqa: E402
from app.settings import Settings  # noqa: E402
from app.spec import parse  # noqa: E402
from rl_core import modelfree  # noqa: E402
from rl_core.core.mdp import Block, Sampler  # noqa: E402
from rl_core.core.protocol import ALGORITHMS, load, options  # noqa: E402
from rl_core.envs.blackjack import NATURAL0, blackjack, state_index  # noqa: E402
from rl_core.modelfree import episodes as learner_episodes  # noqa: E402


class GymnasiumSampler(Sampler):
    """Our sampler's interface, every transition from Blackjack-v1's own reset and step (the
    player's hand lives in Gymnasium; below 12 the player hits, as in our model)."""

    def __init__(self, mdp, rng):
        super().__init__(mdp, rng)  # the same uniforms for the learner's own choices
        env = gym.make("Blackjack-v1", sab=True)
        env.reset(seed=0)
        raw = env.unwrapped

        def index(obs):
            if sorted(raw.player) == [1, 10]:
                return NATURAL0 + obs[1] - 1
            return state_index(obs[0], obs[1], bool(obs[2]))

        def step(s, a):
            obs, r, terminated, _, _ = env.step(a)
            return (mdp.n_states - 1 if terminated else index(obs)), float(r), terminated

        def reset():
            obs, _ = env.reset()
            while obs[0] < 12:
                obs, _, _, _, _ = env.step(1)
            return index(obs)

        self.step, self.reset = step, reset

    def blocks(self, pi, limit):
        """The learner's blocks of episodes, each step of each episode one Blackjack-v1 step
        (the actions drawn from pi with the run's uniforms)."""
        act = modelfree.policy_sampler(pi, self.uniform)
        size = 1
        while True:
            episodes = []
            for _ in range(size):
                s, steps, terminated = self.reset(), [], False
                while not terminated and len(steps) < limit:
                    a = act(s)
                    s_next, r, terminated = self.step(s, a)
                    steps.append((s, a, r))
                    s = s_next
                episodes.append((steps, s, terminated))
            yield Block.of(episodes)
            size = min(4096, size * 2)


def timed(fn) -> tuple[float, object]:
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def last(snaps):
    return deque(snaps, maxlen=1)[0]


def reference() -> float:
    def loop():
        x = 0.0
        for _ in range(10_000_000):
            x += 1.0
        return x
    return timed(loop)[0]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=500_000)
    ap.add_argument("--gym-episodes", type=int, default=50_000)
    args = ap.parse_args()
    load()
    ref = reference()
    print(f"plain reference loop (10M additions): {ref:.2f} s")
    mc = ALGORITHMS["mc_prediction"]
    m = blackjack()

    def prediction(episodes, how=mc.blocks):
        return last(how(m, options(mc.params, policy="stick_20", episodes=episodes, runs=1),
                        0))

    def through_the_app():
        settings = Settings()
        run = Run(parse({"env": "blackjack", "algorithm": "mc_prediction",
                         "episodes": args.episodes}, settings), settings)
        for _ in run:
            pass
        return run.result()

    ours, _ = timed(lambda: prediction(args.episodes))
    print(f"mc_prediction, {args.episodes:,} episodes (exact model's Sampler): {ours:.2f} s "
          f"({ours / ref:.2f} x reference; target < 3 s)")
    app_time, result = timed(through_the_app)
    assert len(result["curves"]["episode_return"]) == args.episodes
    print(f"  the same through the app (Run to its result, {args.episodes:,} points per curve): "
          f"{app_time:.2f} s")
    units_time, _ = timed(lambda: prediction(args.episodes, mc.run))
    print(f"  the same as a snapshot per episode (the registry's run): {units_time:.2f} s")
    ours_small, _ = timed(lambda: prediction(args.gym_episodes))
    original = learner_episodes.Sampler
    learner_episodes.Sampler = GymnasiumSampler
    try:
        theirs, _ = timed(lambda: prediction(args.gym_episodes))
    finally:
        learner_episodes.Sampler = original
    print(f"same learner, {args.gym_episodes:,} episodes: ours {ours_small:.2f} s, stepping "
          f"Gymnasium's Blackjack-v1 {theirs:.2f} s: {theirs / ours_small:.1f}x faster "
          "(target >= 10x)")
    off = ALGORITHMS["mc_off_policy_prediction"]
    start = blackjack(13, 2, True)

    def figure_5_3():
        for sampling in ("ordinary", "weighted"):
            last(off.run(start, options(off.params, sampling=sampling, policy="stick_20",
                                        episodes=10_000, runs=100), 0))

    t53, _ = timed(figure_5_3)
    print(f"Figure 5.3, 2 samplings x 100 runs x 10,000 episodes: {t53:.2f} s "
          f"({t53 / ref:.2f} x reference; target < 5 s)")


if __name__ == "__main__":
    main()
