"""``rl-classroom run``: one run in the terminal, validated like the API."""

from __future__ import annotations

import json
import sys

import numpy as np

from app.catalog import ALGORITHMS, run_params
from app.runner import Run, RunTimeout
from app.settings import settings
from app.spec import SpecError, parse

ARROWS = {"up": "\u2191", "right": "\u2192", "down": "\u2193", "left": "\u2190"}
USAGE = """usage: rl-classroom run --env ENV --algorithm ALG [--PARAM VALUE ...] [--json | --frames]

Every run parameter of the API is an option (rl-classroom run --env gridworld --algorithm sarsa
--help lists those that apply). Prints V as a grid and the greedy policy as arrows; --json
prints the result JSON, --frames the frames as NDJSON."""


def _options(argv: list[str]) -> tuple[dict, set[str]]:
    raw: dict[str, str] = {}
    flags: set[str] = set()
    i = 0
    while i < len(argv):
        arg = argv[i]
        if not arg.startswith("--"):
            raise SpecError(arg, f"unexpected argument {arg!r}")
        name = arg[2:].replace("-", "_")
        if name in ("json", "frames", "help"):
            flags.add(name)
            i += 1
            continue
        if "=" in name:
            name, value = name.split("=", 1)
            i += 1
        elif i + 1 < len(argv):
            value = argv[i + 1]
            i += 2
        else:
            raise SpecError(name, f"--{name} needs a value")
        raw[name] = value
    return raw, flags


def _help(raw: dict) -> str:
    env = raw.get("env", "gridworld")
    alg = raw.get("algorithm", "epsilon_greedy" if env == "bandit" else "value_iteration")
    if alg not in ALGORITHMS or env not in ALGORITHMS[alg].envs:
        return USAGE
    lines = [USAGE, "", f"options for {alg} on {env}:"]
    for p in run_params(env, alg):
        lines.append(f"  --{p.name:<16} {p.help} ({p.allowed()}; default {p.default})")
    return "\n".join(lines)


def render_grid(result: dict) -> str:
    """V as a grid of numbers and the greedy policy as arrows (ties: several arrows)."""
    env = result["env"]
    shape = env.get("shape") or [1, len(result["V"])]
    v = np.array(result["V"]).reshape(shape)
    kinds = env.get("cell_kinds") or ["empty"] * v.size
    labels = env["action_labels"]
    pi = np.array(result["policy"])
    width = max(7, max(len(f"{x:.2f}") for x in v.ravel()) + 1)
    out = ["V:"]
    for r in range(shape[0]):
        out.append("".join(f"{v[r, c]:>{width}.2f}" for c in range(shape[1])))
    out.append("greedy policy:")
    for r in range(shape[0]):
        cells = []
        for c in range(shape[1]):
            s = r * shape[1] + c
            kind = kinds[s]
            if kind in ("wall", "goal", "hole", "cliff") or s in env.get("absorbing", []):
                cells.append({"wall": "#", "hole": "H", "cliff": "C"}.get(kind, "G")
                             .center(width))
                continue
            best = np.flatnonzero(pi[s] >= pi[s].max() - 1e-9)
            cells.append("".join(ARROWS.get(labels[a], labels[a][:1]) for a in best)
                         .center(width))
        out.append("".join(cells))
    return "\n".join(out)


def run_cli(argv: list[str]) -> int:
    try:
        raw, flags = _options(argv)
        if "help" in flags:
            print(_help(raw))
            return 0
        run = Run(parse(raw, settings), settings)
        if "frames" in flags:
            print(json.dumps({"event": "meta", **run.meta()}))
            for frame in run.frames():
                print(json.dumps(frame, separators=(",", ":")))
            print(json.dumps({"event": "done", **run.summary()}))
            return 0
        for _ in run:
            pass
    except SpecError as e:
        print(f"rl-classroom run: {e.message}", file=sys.stderr)
        return 2
    except RunTimeout as e:
        print(f"rl-classroom run: {e}", file=sys.stderr)
        return 3
    except BrokenPipeError:  # e.g. piped into head
        return 0
    result = run.result()
    if "json" in flags:
        print(json.dumps(result))
        return 0
    summary = run.summary()
    counters = ", ".join(f"{k} {summary[k]}" for k in ("iterations", "episodes", "steps")
                         if k in summary)
    print(f"{run.alg.title} on {run.env['name']}: {summary['status']} ({counters})")
    if run.alg.family == "bandit":
        final = summary["final"]
        print(f"average reward {final['average_reward']:.3f}, optimal action "
              f"{100 * final['optimal_action']:.1f}%")
    else:
        print(render_grid(result))
    return 0
