"""Mutation testing of the algorithm files with mutmut 3 (issue 9, point 6). Not run in CI.

Run:   pip install mutmut            (3.x; tested with 3.10.0)
       python benchmarks/mutation.py                    # the algorithm files, fast tests
       python benchmarks/mutation.py --before    # only FAST_TESTS (without NEW_TESTS)
       python benchmarks/mutation.py --files rl_core/algorithms/sarsa.py rl_core/dp/__init__.py

It copies the repository into a temporary directory, adds a ``[tool.mutmut]`` table to the
copy's pyproject.toml (so nothing changes how ``pytest`` runs here), runs ``mutmut run`` there
and prints the killed share per file and in total, then the surviving mutants (``--show`` prints
their diffs). mutmut runs, for each mutant, only the tests that call the mutated function, so the
test selection is the fast rl_core tests: the few tests of several seconds (book figures
averaged over many runs) are left out; they pin the same lines more slowly.

Nothing is excluded from mutation (no ``# pragma: no mutate``): notes, labels and the explain
terms' names are mutated and counted like any other line, and the tests check the parts a
learner reads. Equivalent mutants (a ``terminated = False`` before a loop that always runs,
``<`` for ``<=`` against a continuous uniform draw, round-off guards, ``errstate`` arguments)
count as survivors.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# The algorithm files: every module of rl_core/algorithms, each an algorithm's box (what the
# families share, their fast paths and explanations, is in rl_core/dp, modelfree, bandits).
ALGORITHM_FILES = sorted(
    str(p.relative_to(ROOT)) for p in (ROOT / "rl_core" / "algorithms").glob("*.py")
    if p.name != "__init__.py")
FAST_TESTS = ["tests/rl_core/test_dp.py", "tests/rl_core/test_td_mc.py",
              "tests/rl_core/test_bandits.py", "tests/rl_core/test_explain.py"]
NEW_TESTS = ["tests/rl_core/test_defining_lines.py", "tests/rl_core/test_dp_statuses.py",
             "tests/rl_core/test_off_policy.py", "tests/rl_core/test_mc_updates.py",
             "tests/rl_core/test_model_free_updates.py",
             "tests/rl_core/test_policy_iteration_steps.py", "tests/rl_core/test_blocks.py",
             "tests/rl_core/test_learner.py", "tests/rl_core/test_study_window.py"]
SLOW = [  # each takes several seconds; mutmut would run them for every mutant they cover
    "tests/rl_core/test_td_mc.py::test_frozenlake_q_learning_reaches_goal_about_as_often_as_optimal",
    "tests/rl_core/test_td_mc.py::test_td_beats_mc_on_the_random_walk_figure_6_2",
    "tests/rl_core/test_td_mc.py::test_cliff_sarsa_safer_online_than_q_learning_figure_6_4",
    "tests/rl_core/test_td_mc.py::test_windy_sarsa_episodes_by_step_8000_like_figure_6_3",
    "tests/rl_core/test_td_mc.py::test_episode_arrays_read_late_are_those_of_their_episode",
    "tests/rl_core/test_bandits.py::test_nonstationary_constant_alpha_beats_sample_averages_exercise_2_5",
    "tests/rl_core/test_dp.py::test_properties_on_random_mdps",
    # Figure 5.3 over 1000 runs, and off-policy control on Blackjack: the off-policy files'
    # lines are pinned exactly by tests/rl_core/test_mc_updates.py and test_off_policy.py's
    # faster tests.
    "tests/rl_core/test_off_policy.py::test_weighted_has_lower_error_than_ordinary_early_figure_5_3",
    "tests/rl_core/test_off_policy.py::test_off_policy_control_nears_the_optimal_blackjack_policy",
]


def toml_list(items: list[str]) -> str:
    return "[" + ", ".join(f'"{x}"' for x in items) + "]"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--files", nargs="+", default=ALGORITHM_FILES, help="files to mutate")
    ap.add_argument("--before", action="store_true", help="only FAST_TESTS: leave out NEW_TESTS")
    ap.add_argument("--max-children", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--show", action="store_true", help="print each surviving mutant's diff")
    ap.add_argument("--keep", type=Path, help="work in this directory and keep it")
    args = ap.parse_args()

    work = args.keep or Path(tempfile.mkdtemp(prefix="rlc-mutation-"))
    repo = work / "repo"
    if repo.exists():
        shutil.rmtree(repo)
    shutil.copytree(ROOT, repo, ignore=shutil.ignore_patterns(
        ".git", "mutants", "__pycache__", "*.egg-info", ".pytest_cache", ".hypothesis",
        ".ruff_cache", "build", "dist"))
    tests = FAST_TESTS + ([] if args.before else NEW_TESTS)
    selection = ["-x", "-q", "-p", "no:cacheprovider", *tests,
                 *[x for slow in SLOW for x in ("--deselect", slow)]]
    with open(repo / "pyproject.toml", "a", encoding="utf-8") as f:
        f.write("\n[tool.mutmut]\n"
                'source_paths = ["rl_core"]\n'
                f"only_mutate = {toml_list(args.files)}\n"
                f"pytest_add_cli_args_test_selection = {toml_list(selection)}\n"
                'also_copy = ["app", "templates", "static"]\n')
    print(f"mutating {len(args.files)} files in {repo} with: pytest {' '.join(selection)}",
          flush=True)
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children",
                    str(args.max_children)], cwd=repo, env=env, check=False,
                   stdout=subprocess.DEVNULL)
    out = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"],
                         cwd=repo, env=env, capture_output=True, text=True).stdout
    status: dict[str, Counter] = defaultdict(Counter)
    survivors = []
    for line in out.splitlines():
        m = re.match(r"\s*([\w.]+)__mutmut_\d+: (.+)$", line)
        if not m:
            continue
        name, state = line.strip().split(": ", 1)
        module = m.group(1).rsplit(".", 1)[0]
        module = re.sub(r"\.x.*$|\.x[A-Za-zǁ_]+.*$", "", module)
        status[module.split(".x")[0].split(".xǁ")[0]][state] += 1
        if state == "survived":
            survivors.append(name)
    total: Counter = Counter()
    print(f"\n{'file':48} {'mutants':>7} {'killed':>7} {'score':>6}  other")
    for module in sorted(status):
        c = status[module]
        total += c
        report(module.replace(".", "/") + ".py", c)
    report("TOTAL", total)
    print(f"\nsurviving mutants ({len(survivors)}):")
    for name in survivors:
        print(" ", name)
        if args.show:
            diff = subprocess.run([sys.executable, "-m", "mutmut", "show", name], cwd=repo,
                                  env=env, capture_output=True, text=True).stdout
            print("   " + diff.replace("\n", "\n    "))
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)


def report(name: str, c: Counter) -> None:
    # Killed: a test failed; a timeout counts as killed too (mutmut's own score does so).
    killed = c["killed"] + c["timeout"]
    tested = sum(c.values()) - c["skipped"] - c["not checked"]
    other = ", ".join(f"{k} {v}" for k, v in sorted(c.items()) if k not in ("killed",))
    score = f"{100 * killed / tested:5.1f}%" if tested else "  -  "
    print(f"{name:48} {tested:7d} {killed:7d} {score:>6}  {other}")


if __name__ == "__main__":
    main()
