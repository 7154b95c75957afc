"""From a RunSpec to rl_core: the environment, the snapshot stream, frames and the result."""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import replace
from typing import Any

import numpy as np

from app.catalog import ALGORITHMS
from app.presenters import FrameEncoder, env_description
from app.settings import Settings
from app.spec import RunSpec, SpecError
from rl_core import bandits
from rl_core.dp import DPParams, q_from_v
from rl_core.environments import frozenlake, random_walk, random_walk_true_values
from rl_core.experiment import repeated, true_values
from rl_core.gridworld import GridWorldEnv
from rl_core.mdp import TabularMDP
from rl_core.modelfree import MCParams, ModelFreeParams

TRUE_VALUES_MAX_STATES = 2500  # prediction reports its RMS error against exact DP up to this


class RunTimeout(RuntimeError):
    """The run used up its computing time, or its frames (settings)."""


def build_mdp(spec: RunSpec, settings: Settings) -> TabularMDP | None:
    """The environment of a run; a bad map becomes a SpecError naming ``map``."""
    v = spec.values
    try:
        if spec.env == "gridworld":
            opts = {} if v["step_reward"] is None else {"step_reward": v["step_reward"]}
            if v["map"]:
                env = GridWorldEnv(map=v["map"], slip=v["slip"], max_cells=settings.max_cells,
                                   **opts)
            else:
                env = GridWorldEnv(preset=v["preset"], slip=v["slip"], **opts)
            return env.to_mdp()
        if spec.env == "frozenlake":
            if v["random_size"] and v["random_size"] ** 2 > settings.max_cells:
                raise SpecError("random_size", f"random_size {v['random_size']} makes more than "
                                f"{settings.max_cells} cells (limit RLC_MAX_CELLS)")
            return frozenlake(v["preset"], v["map"] or None, slippery=v["slippery"],
                              success_rate=v["success_rate"], random_size=v["random_size"],
                              seed=v["seed"], max_cells=settings.max_cells)
        if spec.env == "randomwalk":
            return random_walk(v["n_states"])
    except ValueError as e:
        raise SpecError("map" if v.get("map") else "preset", str(e), v.get("map")) from None
    return None


def _params(cls: type, spec: RunSpec) -> Any:
    names = cls.__dataclass_fields__
    return cls(**{k: val for k, val in spec.values.items() if k in names})


def snapshots(spec: RunSpec, mdp: TabularMDP | None) -> Iterator[Any]:
    """The algorithm's snapshot generator for this spec (seeded, reproducible)."""
    alg = ALGORITHMS[spec.algorithm]
    seed = spec["seed"]
    if alg.family == "dp":
        return alg.run(mdp, _params(DPParams, spec), np.random.default_rng(seed))
    if alg.family == "bandit":
        # Every step is a snapshot (the curves need them all); the stream's own `every`
        # thins the frames, so it must not thin the snapshots as well.
        p = replace(_params(bandits.BanditParams, spec), every=1)
        agent = _params(bandits.AgentParams, spec)
        return bandits.experiment(p, [bandits.AgentParams(**{**agent.__dict__,
                                                             "method": spec.algorithm})], seed)
    params = _params(MCParams if alg.family == "mc" else ModelFreeParams, spec)
    extra = {}
    if alg.prediction:
        if spec.env == "randomwalk" and params.gamma == 1.0:
            extra["v_true"] = random_walk_true_values(spec["n_states"])
        elif mdp.n_states <= TRUE_VALUES_MAX_STATES:
            v_true = true_values(mdp, params.gamma)
            if v_true is not None:  # None: v_pi does not exist (gamma = 1, no terminal)
                extra["v_true"] = v_true
    return repeated(lambda rng: alg.run(mdp, params, rng, **extra), spec["runs"], seed)


class Run:
    """One run: its description, its frames (for streams) and its result (for /result)."""

    def __init__(self, spec: RunSpec, settings: Settings):
        self.spec, self.settings = spec, settings
        self.alg = ALGORITHMS[spec.algorithm]
        self.mdp = build_mdp(spec, settings)
        self.env = env_description(spec, self.mdp)
        self._snapshots = snapshots(spec, self.mdp)
        self.last: Any = None
        self.curves: dict[str, list] = {}
        self.started = time.monotonic()

    def meta(self) -> dict:
        return {"spec": self.spec.normalised(), "query": self.spec.query(), "env": self.env,
                "algorithm": {"name": self.alg.name, "title": self.alg.title,
                              "family": self.alg.family, "book": self.alg.book,
                              "prediction": self.alg.prediction}}

    def _track(self, snap: Any) -> None:
        """Collect curves from every snapshot, whatever frames are kept."""
        self.last = snap
        if self.alg.family == "bandit":
            agent = snap.agents[0]
            for key in ("average_reward", "average_reward_se", "optimal_action",
                        "optimal_action_se"):
                self.curves.setdefault(key, []).append(agent[key])
        elif self.alg.family == "dp":
            if snap.kind == "sweep":
                self.curves.setdefault("delta", []).append(snap.delta)
        elif snap.kind == "episode":
            for key, value in snap.metrics.items():
                if not key.startswith(("total_steps", "runs")):
                    self.curves.setdefault(key, []).append(value)

    def __iter__(self) -> Iterator[Any]:
        """The snapshots, timed: RLC_MAX_SECONDS bounds the time spent computing them, not
        the time a paced stream or a slow client spends between them."""
        budget, spent = self.settings.max_seconds, 0.0
        snapshots = iter(self._snapshots)
        while True:
            t0 = time.monotonic()
            snap = next(snapshots, None)
            if snap is None:
                return
            self._track(snap)
            spent += time.monotonic() - t0
            yield snap
            if spent > budget:
                raise RunTimeout(f"the run computed for longer than {budget:g} s "
                                 "(limit RLC_MAX_SECONDS)")

    def frames(self, after: int = 0) -> Iterator[dict]:
        """Frames with ids 1, 2, ...: one snapshot in ``every`` and always the last one.

        Frames up to ``after`` are computed (replay is deterministic) but not returned. At
        most RLC_MAX_FRAMES frames are returned; a frame beyond them raises RunTimeout.
        """
        encoder = FrameEncoder(self.spec, self.mdp)
        every, limit = self.spec["every"], self.settings.max_frames

        def sent(frame: dict) -> dict:
            if frame["id"] - after > limit:
                raise RunTimeout(f"the stream reached {limit} frames (limit "
                                 "RLC_MAX_FRAMES); use every= to thin it")
            return frame

        pending, index, fid = None, 0, 0
        for snap in self:
            if pending is not None:
                index += 1
                if index % every == 0:
                    fid += 1
                    frame = encoder.encode(pending, fid)
                    if fid > after:
                        yield sent(frame)
            pending = snap
        if pending is not None:
            fid += 1
            frame = encoder.encode(pending, fid)
            if fid > after:
                yield sent(frame)
        self.frame_count = fid

    def summary(self) -> dict:
        """What the done event says: status, counters and the last value of each curve."""
        last = self.last
        out: dict[str, Any] = {"status": getattr(last, "status", None) or "budget_exhausted",
                               "frames": getattr(self, "frame_count", None),
                               "seconds": round(time.monotonic() - self.started, 3)}
        out.update(self._counters())
        out["final"] = {k: v[-1] for k, v in self.curves.items() if v}
        return out

    def _counters(self) -> dict:
        last = self.last
        if self.alg.family == "dp":
            return {"iterations": last.iteration}
        if self.alg.family == "bandit":
            return {"steps": last.step, "runs": self.spec["runs"]}
        return {"episodes": last.iteration, "steps": last.step, "runs": self.spec["runs"]}

    def result(self) -> dict:
        """The finished run, full precision (call after iterating the run to its end)."""
        last = self.last
        out: dict[str, Any] = {"status": self.summary()["status"], **self._counters(),
                               "spec": self.spec.normalised(), "env": self.env,
                               "curves": self.curves}
        if self.alg.family == "bandit":
            agent = last.agents[0]
            out.update(label=agent["label"], q_star=last.q_star.tolist(), Q=agent["Q"],
                       N=agent["N"])
            return out
        v = np.asarray(last.v)
        out["V"] = v.tolist()
        if self.alg.prediction:
            pi = np.full((self.mdp.n_states, self.mdp.n_actions), 1.0 / self.mdp.n_actions)
            out["policy"] = pi.tolist()
            if self.alg.family == "dp":
                out["Q"] = q_from_v(self.mdp, v, self.spec["gamma"]).tolist()
            return out
        q = last.q if last.q is not None else q_from_v(self.mdp, v, self.spec["gamma"])
        out["Q"] = np.asarray(q).tolist()
        out["policy"] = np.asarray(last.pi).tolist()
        return out
