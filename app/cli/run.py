"""``rl-classroom run``: one run in the terminal, validated like the API.

The options come from the declared parameters of the chosen environment and algorithm
(argparse, built in two passes: first ``--env`` and ``--algorithm``, then their options).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time

import numpy as np

from app.catalog import ALGORITHMS, ENVIRONMENTS, fits, run_params
from app.runner import Run, RunTimeout
from app.settings import settings
from app.spec import SpecError, parse
from rl_core.core.explain import fmt
from rl_core.core.protocol import number

ARROWS = {"up": "\u2191", "right": "\u2192", "down": "\u2193", "left": "\u2190"}
DESCRIPTION = ("Run one algorithm headless. Every run parameter of the API is an option; "
               "'rl-classroom run --env ENV --algorithm ALG --help' lists those that apply. "
               "Prints V as a grid and the greedy policy as arrows (or the curves' last "
               "values); --json prints the result JSON, --frames the frames as NDJSON.")
PROGRESS_SECONDS = 1.0  # runs longer than this report progress on standard error


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # a bad option is a usage error: exit status 2
        raise SpecError("options", message)


def _parser(env: str | None, algorithm: str | None) -> argparse.ArgumentParser:
    parser = _Parser(prog="rl-classroom run", description=DESCRIPTION, add_help=False)
    parser.add_argument("-h", "--help", action="store_true", help="show the options and exit")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--frames", action="store_true", help="print the frames as NDJSON")
    parser.add_argument("--full", action="store_true", help="print grids wider than the "
                        "terminal whole (else a summary)")
    parser.add_argument("--env", choices=list(ENVIRONMENTS), help="the environment")
    parser.add_argument("--algorithm", choices=list(ALGORITHMS), help="the algorithm")
    if env in ENVIRONMENTS:
        alg = algorithm if algorithm in fits(env) else fits(env)[0]
        group = parser.add_argument_group(f"options of {alg} on {env}")
        for p in run_params(env, alg):
            if p.name in ("env", "algorithm"):
                continue
            default = "empty" if p.default is None else (
                number(p.default) if p.kind in ("int", "float") else str(p.default).lower())
            group.add_argument(f"--{p.name.replace('_', '-')}", dest=p.name, metavar="VALUE",
                               help=f"{p.help} ({p.allowed()}; default {default})")
    return parser


def _options(argv: list[str]) -> argparse.Namespace:
    first, _ = _parser(None, None).parse_known_args(argv)
    env = first.env or next(iter(ENVIRONMENTS))
    return _parser(env, first.algorithm).parse_args(argv)


def render_grid(result: dict, full: bool = False) -> str:
    """V as a grid of numbers and the greedy policy as arrows (ties: several arrows)."""
    env = result["env"]
    rows, cols = env["shape"]
    v = np.array(result["V"]).reshape(rows, cols)
    # each cell's declared kind (rl_core.core.view): one without arrows shows its letter
    declared = {k["name"]: k for k in env.get("kinds") or []}
    kinds = [declared.get(k, {}) for k in env.get("cell_kinds") or [None] * v.size]
    marks = env.get("cell_marks") or [""] * v.size
    labels = env["actions"]
    pi = np.array(result["policy"]) if "policy" in result else None
    width = max(7, max(len(f"{x:.2f}") for x in v.ravel()) + 1)
    if not full and cols * width > shutil.get_terminal_size((100, 40)).columns:
        finite = v[np.isfinite(v)]
        return (f"V over a {rows}x{cols} grid (wider than the terminal; --full prints it): "
                f"min {fmt(finite.min())}, max {fmt(finite.max())}, mean {fmt(finite.mean())}")
    out = ["V:"]
    out += ["".join(f"{v[r, c]:>{width}.2f}" for c in range(cols)) for r in range(rows)]
    if pi is None:
        return "\n".join(out)
    out.append("greedy policy:")
    absorbing = set(env.get("absorbing", []))
    for r in range(rows):
        cells = []
        for c in range(cols):
            s = r * cols + c
            if not kinds[s].get("arrows", True) or s in absorbing:
                # a filled cell (a block) as its map character; an absorbing one without a
                # letter of its own as the goal it is
                mark = kinds[s]["char"] if kinds[s].get("role") == "block" else marks[s] or "G"
                cells.append(mark.center(width))
                continue
            best = np.flatnonzero(pi[s] >= pi[s].max() - 1e-9)
            cells.append("".join(ARROWS.get(labels[a], labels[a][:1]) for a in best)
                         .center(width))
        out.append("".join(cells))
    return "\n".join(out)


def _progress(run: Run, started: float, shown: list[float]) -> None:
    """A progress line on standard error, at most twice a second, for runs over a second."""
    now = time.monotonic()
    if now - started < PROGRESS_SECONDS or now - shown[0] < 0.5:
        return
    shown[0] = now
    last = run.last
    done = ", ".join(f"{name} {getattr(last, attr):,}" for name, attr in run.alg.counters.items()
                     if getattr(last, attr, None) is not None)
    print(f"\r{run.alg.title}: {done} ...", end="", file=sys.stderr, flush=True)


def run_cli(argv: list[str]) -> int:
    try:
        opts = _options(argv)
        if opts.help:
            _parser(opts.env or next(iter(ENVIRONMENTS)), opts.algorithm).print_help()
            return 0
        flags = ("help", "json", "frames", "full")
        raw = {k: v for k, v in vars(opts).items() if v is not None and k not in flags}
        run = Run(parse(raw, settings), settings)
        if opts.frames:
            print(json.dumps({"event": "meta", **run.meta()}))
            for _, frame in run.frames():
                print(frame.decode())
            print(json.dumps({"event": "done", **run.summary()}))
            return 0
        started, shown = time.monotonic(), [0.0]
        for _ in run:
            _progress(run, started, shown)
        if shown[0]:
            print(file=sys.stderr)
    except SpecError as e:
        print(f"rl-classroom run: {e.message}", file=sys.stderr)
        return 2
    except RunTimeout as e:
        print(f"rl-classroom run: {e}", file=sys.stderr)
        return 3
    except BrokenPipeError:  # e.g. piped into head
        return 0
    result = run.result()
    if opts.json:
        print(json.dumps(result))
        return 0
    summary = run.summary()
    counters = ", ".join(f"{k} {summary[k]:,}" for k in run.alg.counters)
    print(f"{run.title()}: {summary['status']} ({counters})")
    for name, value in summary["final"].items():
        if not name.endswith("_se"):
            print(f"  {name}: {fmt(value)} (last)")
    if "V" in result and result["env"].get("view") == "grid":
        print(render_grid(result, opts.full))
    elif "V" in result:
        for label, value in zip(result["env"]["states"], result["V"], strict=True):
            print(f"  V({label}) = {fmt(value)}")
    return 0
