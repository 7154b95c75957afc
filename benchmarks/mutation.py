"""Mutation testing of every file of rl_core with mutmut 3 (issues 9 and 24). Not run in CI.

Run:   pip install mutmut            (3.x; tested with 3.10.0)
       python benchmarks/mutation.py --max-children 2        # every file of rl_core
       python benchmarks/mutation.py --files rl_core/modelfree rl_core/algorithms/sarsa.py
       python benchmarks/mutation.py --files rl_core/modelfree/lockstep.py --show
       python benchmarks/mutation.py --files rl_core/modelfree --run-equivalent

The files are grouped (the files whose longest matching key in ``SELECTION`` is the same), and
a group larger than a sixth of the whole is split into shares (``plan``); for each such run it
copies the repository into a directory of its own, adds a ``[tool.mutmut]`` table to the copy's
pyproject.toml (so nothing changes how ``pytest`` runs here) and runs ``mutmut run`` with that
group's tests. --max-children N tests N mutants at a time in all: N runs side by side (--jobs),
so that one run's stats and clean tests (45 s of one core for the model-free tests) overlap
another's mutants, each with N / jobs children. It prints, per file: the mutants, those
killed (a timeout counts as killed, as in mutmut's own score), those that survived, those no test
of the selection reaches, the equivalent ones (``EQUIVALENT`` below), and the share killed of the
non-equivalent mutants; then each survivor as ``function: line -> mutated line`` (``--show``
prints the whole diff). mutmut runs, for each mutant, only the selected tests that call the
mutated function, so a group's selection is the tests that pin its files, fast: the tests of
several seconds (book figures averaged over many runs, ``DESELECT``) pin the same lines more
slowly and are left out.

Nothing is excluded from mutation (no ``# pragma: no mutate``): notes, labels and the explain
terms' names are mutated and counted like any other line, and the tests check the parts a
learner reads. An equivalent mutant (no input can tell it from the code) is listed in
``EQUIVALENT`` by its file, its function and its line before and after (not by its number, which
changes when the code changes), with the reason; the listed ones are subtracted from the
denominator of the score. A listed mutant is not run at all (no test can kill it, and a
survivor pays every selected test that reaches its function: seconds each in the model-free
files, and a numba compilation for a dtype of compiled.py's), so the score is the same as if it
ran; --run-equivalent runs them too. An entry that matches no mutant any more (the line
changed) or, with --run-equivalent, a killed one, is printed as stale, to be mended or
removed. The kinds met so far:

- a line the code never reads the effect of: a snapshot field episode_snapshot does not read,
  an epsilon column of episode 0, the A that off-policy methods choose anew, arms read only
  after the first step made the bonus, t = -1 which is no first visit;
- the same numbers another way: float64 step counts, a truth value None for False, a scratch
  array or a copy of a read-only one, W and C doubled together, a zero weight that stays zero
  (break or continue), a zip of equal lengths with or without strict, numpy's default rcond;
- "<" for "<=" against a U[0, 1) draw (a draw equal to the threshold: 2**-53 at most);
- round-off guards that the next line clips anyway, numpy errstate arguments (warnings only),
  a bound runs cannot reach (CHUNK // runs >= 50), holding lockstep's run 0 back (memory only).

The lockstep engine and the box give the same numbers by design, so mutants that only choose
which of them runs (``runs.repeat``'s thresholds) would be equivalent too; the tests here call
``repeat`` at test time, since mutmut credits no test with what a module does at its import
(the registry's ``repeat(...)`` calls).

The compiled kernels (modelfree/compiled.py): mutmut 3 mutates no decorated function (its
file_mutation.py skips every function with a decorator but @staticmethod / @classmethod), so the
@jit / @inline kernels there give no mutant and cost nothing; compiled.py's plain functions
(Lanes, next_block, world_arrays, _c) are mutated and counted. Left so on purpose: a mutated
kernel is a new numba compilation (13.7 s cold for the two kernels lockstep.warm loads, at load
3 here), so their few hundred mutants would take hours; the kernels are pinned number for number
by tests/rl_core/test_lockstep.py, which compares each compiled run with the numpy engine's and
the box's. What the kernels cost the run is their loading: numba loads them from its cache in
each process (about 1 s; compiling them takes 7 s, so the copy takes rl_core's numba cache
along), so the copy gets a pytest plugin (``WARM`` below) that loads them in mutmut's own
process, before the stats and the clean tests, and every mutant's process, forked from it,
inherits them.

Time (mutmut 3.10, this machine's 2 cores, shared with the lead's work, load 2.1 to 2.5):
``python benchmarks/mutation.py --max-children 2`` took 33 min (1955 s from the first run's
start to the last one's end; 32:58 by /usr/bin/time), 14092 mutants (505 equivalent, 504 of
them not run), 14 runs two side by side with one child each. Per group, the seconds of its
runs, each on one core: modelfree 1719 (its four shares 564, 581, 476 and 98), envs 711 (675
and 36), algorithms 452, dp 285, bandits 195, core 190, core/mdp.py 188, core/rollout.py 68,
api.py 66, __init__.py 9 (no function, so no mutant: mutmut exits with 1 at once). The last
pass's run of the whole core took about an hour. Every file is at 90 % or more of its
non-equivalent mutants killed (the lowest: algorithms/policy_evaluation.py 90.1 %,
algorithms/thompson.py 90.5 %, dp/__init__.py 92.4 %), 98.8 % over the core.

One run at a time with one child, at load 1 to 3 (the other core often busy), after the
changes of issue 24's last pass (a listed equivalent not run, no lockstep.warm in a mutant's
run, the watch a thread, 2 s of slack, the killers first): learner.py + snapshots.py 235 s
before, 121 s after (the mutants' own seconds 172 -> 86); compiled.py + control_blocks.py
(752 mutants) 7.9 min; lockstep.py + episodes, params, policies, table (1734) 10.6 min;
blocks, importance, batch, explain, mc, runs (1816) 7.1 min; api.py (375) 72 s;
core/rollout.py (346) 72 s. A mutant's process takes 0.15 s (api.py) to 0.36 s
(control_blocks.py), 0.84 s in compiled.py, where a dtype mutant makes numba compile a kernel
before a test kills it. Its cost is the selected tests that reach its function up to the
first that fails: a survivor pays them all (3.4 s each in lockstep.py), a timeout its test's
4 times plus 2 s (2.8 s each, 22 of them in lockstep.py). The 45 s or so before a run's first
mutant (copy, mutants made, the stats run, the clean tests) is one core's; two runs side by
side fill the other.

--keep DIR keeps the copies and their mutants directories; --report --keep DIR prints their table
again without running anything.
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter, defaultdict
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parent.parent
T = "tests/rl_core/"

# A file's tests: the longest key that starts its path (a file or a folder, "/" at the end).
# A test file missing from the checkout (measuring an older commit) is left out, and said so.
MODELFREE = [T + f for f in (
    "test_model_free_updates.py", "test_mc_updates.py", "test_learner.py", "test_explain.py",
    "test_defining_lines.py", "test_off_policy.py", "test_blocks.py", "test_td_mc.py",
    "test_study_window.py", "test_lockstep.py", "test_lockstep_steps.py",
    "test_modelfree_pieces.py", "test_kernel_warm_up.py", "test_overlays.py")]
SELECTION: dict[str, list[str]] = {
    # Anything not given more precisely below: the fast tests of rl_core.
    "rl_core/": [T],
    # the boxes; their lockstep updates are reached through the engine's tests
    "rl_core/algorithms/": [*MODELFREE, *[T + f for f in (
        "test_dp.py", "test_bandits.py", "test_bandit_lockstep.py", "test_dp_statuses.py",
        "test_policy_iteration_steps.py")]],
    "rl_core/modelfree/": MODELFREE,
    # The families' and the core's files (mutation-b): each its own tests and the fast tests
    # written from its survivors (test_bandit_lockstep.py, test_dp_backup.py, ...).
    "rl_core/bandits/": [T + f for f in ("test_bandits.py", "test_bandit_lockstep.py",
                                         "test_study_window.py")],
    "rl_core/dp/": [T + f for f in (
        "test_dp.py", "test_dp_statuses.py", "test_policy_iteration_steps.py",
        "test_explain.py", "test_dp_backup.py", "test_dp_explain.py", "test_gambler.py")],
    # core, api and envs: each file's own tests and the fast tests written from its survivors
    "rl_core/core/mdp.py": [T + f for f in ("test_mdp.py", "test_mdp_model.py",
                                            "test_view.py", "test_mdp_fields.py")],
    "rl_core/core/": [T + f for f in ("test_core_pieces.py", "test_api.py", "test_view.py",
                                      "test_explain.py", "test_dp_explain.py",
                                      "test_protocol_pieces.py", "test_explain_numbers.py")],
    "rl_core/core/rollout.py": [T + f for f in ("test_rollout.py", "test_core_pieces.py",
                                                "test_rollout_cases.py")],
    "rl_core/api.py": [T + f for f in ("test_api.py", "test_core_pieces.py", "test_api_calls.py")],
    "rl_core/__init__.py": [T + "test_api.py"],
    "rl_core/envs/": [T + f for f in (
        "test_env_models.py", "test_environments.py", "test_gym_envs.py",
        "test_gridworld_gym.py", "test_blackjack.py", "test_car_rental.py", "test_gambler.py",
        "test_world_params.py", "test_rollout.py", "test_blackjack_model.py",
        "test_car_rental_model.py", "test_env_declarations.py", "test_gym_registration.py",
        "test_gridworld_problems.py")],
}
# Left out of every selection: each takes a second or more, and mutmut would run it for every
# mutant it reaches; faster tests pin the same lines (a node id's prefix: every parameter).
DESELECT = [
    T + "test_td_mc.py::test_frozenlake_q_learning_reaches_goal_about_as_often_as_optimal",
    T + "test_td_mc.py::test_td_beats_mc_on_the_random_walk_figure_6_2",
    T + "test_td_mc.py::test_cliff_sarsa_safer_online_than_q_learning_figure_6_4",
    T + "test_td_mc.py::test_windy_sarsa_episodes_by_step_8000_like_figure_6_3",
    T + "test_td_mc.py::test_episode_arrays_read_late_are_those_of_their_episode",
    T + "test_bandits.py::test_nonstationary_constant_alpha_beats_sample_averages_exercise_2_5",
    T + "test_dp.py::test_properties_on_random_mdps",
    # Figure 5.3 over 1000 runs, and off-policy control on Blackjack: the off-policy files'
    # lines are pinned exactly by test_mc_updates.py and test_off_policy.py's faster tests.
    T + "test_off_policy.py::test_weighted_has_lower_error_than_ordinary_early_figure_5_3",
    T + "test_off_policy.py::test_off_policy_control_nears_the_optimal_blackjack_policy",
    # The lockstep engine and the control blocks against the boxes over tens to thousands of
    # episodes: test_lockstep_steps.py compares them over a few, and checks steps by hand.
    T + "test_lockstep.py::test_lockstep_is_the_box_run_by_run",
    T + "test_lockstep.py::test_the_registry_runs_many_runs_in_lockstep_and_one_by_the_kernel"
        "_or_the_box",
    T + "test_lockstep.py::test_world_steps_as_the_sampler_steps",
    T + "test_lockstep.py::test_control_blocks_are_the_box_episode_by_episode",
    T + "test_lockstep.py::test_a_study_side_by_side_is_each_value_s_own_run",
    T + "test_blocks.py::test_blocks_are_the_step_by_step_run_bit_for_bit",
    T + "test_blocks.py::test_blocks_taken_apart_are_the_run_episode_by_episode[blackjack",
    T + "test_study_window.py::test_a_window_gives_per_run_means_where_it_is_declared"
        "[mc_control_es]",
    # The overlays over Blackjack's hundreds of episodes: the other cases count the same
    # visits in a few.
    T + "test_overlays.py::test_control_blocks_count_the_box_s_visits[mc_off_policy_control-mdp2",
    T + "test_overlays.py::test_off_policy_control_counts_the_steps_its_episodes_took",
    T + "test_overlays.py::test_mc_prediction_blocks_count_the_box_s_visits[blackjack",
    T + "test_overlays.py::test_visits_sum_to_the_steps_and_are_the_trajectories_counted"
        "[mc_control_es-mdp9",
]


class Equivalent(NamedTuple):
    """A mutant no input can tell from the code: its file, its function (``Class.method`` for a
    method), its changed line before and after (stripped; several lines joined by " / "), why."""
    file: str
    function: str
    before: str
    after: str
    reason: str


def variants(file: str, function: str, before: str, afters: list[str], reason: str
             ) -> list[Equivalent]:
    """One entry per mutated form of one line."""
    return [Equivalent(file, function, before, after, reason) for after in afters]


MF, ALG = "rl_core/modelfree/", "rl_core/algorithms/"
LOCKSTEP, POLICIES = MF + "lockstep.py", MF + "policies.py"
_ERRSTATE = 'with np.errstate(divide="ignore", invalid="ignore"):'
_ERRSTATES = [_ERRSTATE.replace('divide="ignore"', "divide=None"),
              _ERRSTATE.replace('invalid="ignore"', "invalid=None"),
              _ERRSTATE.replace('divide="ignore", ', ""),
              _ERRSTATE.replace('invalid="ignore"', "")]
_NO_WARNING = "errstate only silences numpy's warnings of a 0/0 that np.where then discards"
_ZIP = "the two sequences have the same length: strict never raises"


def strict(file: str, function: str, line: str) -> list[Equivalent]:
    """A zip(..., strict=True) whose sequences always have the same length."""
    return variants(file, function, line, [line.replace("strict=True", x) for x in (
        "strict=None", "strict=False", "")], _ZIP)

# The lockstep engine's snapshots come from Snapshots.episode_snapshot alone, which reads
# neither the MDP nor the table it was given.
_SNAPS = "snaps = Snapshots(mdp, Table(mdp, p.q0, None), episodes, None, None)"
# A study reads only each episode's columns: whether run 0's tables are kept (and run 0 held
# back while AHEAD episodes ahead) changes what is kept in memory, not a number.
_ADVANCE = "for episode, columns, _ in _advance(mdp, lanes, seed, update, {}):"
# U[0, 1) draws are multiples of 2**-53: one equal to epsilon (or to 0.5) has probability
# 2**-53 at most, so "<" and "<=" against it draw the same actions.
_DRAW = "a draw equal to the threshold has probability 2**-53 at most"
_WARM = ("warm's result is the kernels loaded and its own seconds: another tiny run loads "
         "the same kernels")
_ORDER = 'order = np.argsort(~keep, axis=2, kind="stable")  # each row\'s outcomes first'
_CUM = ("cum = np.take_along_axis(np.cumsum(mdp.prob, axis=2), order, 2).reshape(len(n_out), "
        "-1)")
_INF = "cum[np.arange(cum.shape[1])[None, :] >= n_out[:, None] - 1] = np.inf"
_ACTIONS = 'self.actions = np.argsort(~mdp.allowed, axis=1, kind="stable")'
_SHAPED = "cum, order.reshape(len(n_out), -1), mdp.next_state.reshape(len(n_out), -1),"
_SD = ("sd if sd is not None and sd.any() else None, start, "
       "np.cumsum(mdp.start[start])[:-1],")
_INFER = "numpy infers the size given as any negative number, -2 as -1"
_LAST_AXIS = "the axis named is the last one, numpy's default"
_KIND = "numpy reads the sort's kind in any case"
_W1 = "for snap in alg.run(world, options(alg.params, runs=2, episodes=1), 0):"
_W2 = "for _ in alg.blocks(world, options(alg.params, runs=1, episodes=2, max_steps=5), 0):"
EQUIVALENT: list[Equivalent] = [
    Equivalent(LOCKSTEP, "lockstep", _SNAPS, _SNAPS.replace("(mdp, T", "(None, T"),
               "episode_snapshot does not read the MDP"),
    Equivalent(LOCKSTEP, "lockstep", _SNAPS, _SNAPS.replace("Table(mdp, p.q0, None)", "None"),
               "episode_snapshot does not read the table"),
    Equivalent(LOCKSTEP, "lockstep", _SNAPS, _SNAPS.replace("p.q0", "None"),
               "episode_snapshot does not read the table"),
    *[Equivalent(LOCKSTEP, "study", _ADVANCE.format("keep=False"), _ADVANCE.format(keep),
                 "a study does not read run 0's tables") for keep in ("keep=None", "keep=True",
                                                                       "")],
    *[Equivalent(LOCKSTEP, "_advance", "schedules[x.epsilon] = [0.0] + [epsilon_at(x, e) for e "
                 "in range(1, episodes + 1)]", after, "epsilon of episode 0, or of episode "
                 "episodes + 1, is never read: a run steps in episodes 1 to episodes")
      for after in ("schedules[x.epsilon] = [1.0] + [epsilon_at(x, e) for e in range(1, "
                    "episodes + 1)]", "schedules[x.epsilon] = [0.0] + [epsilon_at(x, e) for e "
                    "in range(1, episodes + 2)]")],
    *variants(LOCKSTEP, "_advance",
              "if keep and len(waiting) >= AHEAD and rows.size and rows[0] == 0:",
              ["if keep and len(waiting) > AHEAD and rows.size and rows[0] == 0:",
               "if keep and len(waiting) >= AHEAD and rows.size and rows[1] == 0:"],
              "holding run 0 back bounds the tables kept for it (memory); every snapshot is "
              "yielded in episode order either way"),
    *[Equivalent(LOCKSTEP, "_advance", "t, g = np.zeros(n, dtype=np.int64), np.zeros(n)",
                 f"t, g = np.zeros(n, {x}), np.zeros(n)", "step counts in float64 are exact "
                 "(below 2**53) and are stored in float64 columns anyway")
      for x in ("dtype=None", "")],
    *[Equivalent(LOCKSTEP, "_advance", "else np.zeros(n, dtype=np.intp))",
                 f"else np.zeros(n, {x}))", "off-policy methods never read this A: they "
                 "choose A at the top of each step") for x in ("dtype=None", "")],
    *variants(LOCKSTEP, "Following.__init__",
              'self.equiprobable = np.array_equal(pi, mdp.policy("random"))',
              ["self.equiprobable = None",
               'self.equiprobable = np.array_equal(None, mdp.policy("random"))',
               "self.equiprobable = np.array_equal(pi, None)"],
              "the equiprobable policy drawn from its cumulative 1/n's instead of int(u n): "
              "the same action but for a u within an ulp of k/n (probability 2**-53 a draw)"),
    *[Equivalent(LOCKSTEP, "Following.__init__", f'self.actions = np.argsort(~{x}, axis=1, '
                 'kind="stable")', after.format(x), why)
      for x in ("mdp.allowed", "keep") for after, why in (
          ('self.actions = np.argsort(~{}, kind="stable")', "axis -1 is axis 1 of a table"),
          ('self.actions = np.argsort(~{}, axis=1, kind="STABLE")',
           "numpy reads the sort kind's name in any case"))],
    Equivalent(LOCKSTEP, "Following.__init__", "self.actions, 1)", "self.actions, )",
               "numpy 2's take_along_axis takes the last axis by default: axis 1 here"),
    Equivalent(LOCKSTEP, "Following.__init__",
               "cum[np.arange(cum.shape[1])[None, :] >= n[:, None] - 1] = np.inf",
               "cum[np.arange(cum.shape[1])[None, :] >= n[:, None] - 1] = None",
               "None stored in a float array is NaN, and NaN <= u is False as inf <= u is"),
    Equivalent(LOCKSTEP, "Following.__call__", "k[drawn] = ((u * self.count[ss]).astype("
               "np.intp) if self.equiprobable", "k[drawn] = ((u * self.count[ss]).astype(None) "
               "if self.equiprobable", "k is an intp array: the floats stored in it are "
               "truncated as astype(np.intp) truncates them (u n >= 0)"),
    Equivalent(LOCKSTEP, "Following.__call__", "else (self.cum[ss] <= u[:, None]).sum(axis=1))",
               "else (self.cum[ss] < u[:, None]).sum(axis=1))", _DRAW),
    *[Equivalent(LOCKSTEP, "td_prediction", before, after, "td_prediction reads only V "
                 "from its Table, and episode_snapshot reads neither the MDP, the table nor "
                 "the policy of its Snapshots") for before, after in (
        ("table = Table(mdp, p.q0, constant_alpha(p))", "table = Table(mdp, p.q0, None)"),
        ("table = Table(mdp, p.q0, constant_alpha(p))",
         "table = Table(mdp, p.q0, constant_alpha(None))"),
        ("snaps = Snapshots(mdp, table, episodes, pi, None)",
         "snaps = Snapshots(None, table, episodes, pi, None)"),
        ("snaps = Snapshots(mdp, table, episodes, pi, None)",
         "snaps = Snapshots(mdp, None, episodes, pi, None)"),
        ("snaps = Snapshots(mdp, table, episodes, pi, None)",
         "snaps = Snapshots(mdp, table, episodes, None, None)"))],
    *variants(LOCKSTEP, "td_prediction", "v = np.repeat(np.array(table.v, dtype=np.float64)"
              "[None], runs, axis=0)", [
                  "v = np.repeat(np.array(table.v, dtype=None)[None], runs, axis=0)",
                  "v = np.repeat(np.array(table.v, )[None], runs, axis=0)"],
              "Table.v holds floats (q0 is a float parameter, absorbing states 0.0): numpy "
              "makes them float64"),
    *variants(LOCKSTEP, "td_prediction", "counts = None if alpha else np.zeros((runs, "
              "mdp.n_states), dtype=np.int64)", [
                  "counts = None if alpha else np.zeros((runs, mdp.n_states), dtype=None)",
                  "counts = None if alpha else np.zeros((runs, mdp.n_states), )"],
              "counts in float64 are exact, and 1 / n is the same"),
    *variants(LOCKSTEP, "td_prediction", "t, g = np.zeros(runs, dtype=np.int64), np.zeros(runs)",
              ["t, g = np.zeros(runs, dtype=None), np.zeros(runs)",
               "t, g = np.zeros(runs, ), np.zeros(runs)"],
              "step counts in float64 are exact and are stored in float64 columns anyway"),
    Equivalent(LOCKSTEP, "td_prediction",
               "if len(waiting) >= AHEAD and rows.size and rows[0] == 0:",
               "if len(waiting) > AHEAD and rows.size and rows[0] == 0:",
               "holding run 0 back bounds the tables kept for it (memory); every snapshot is "
               "yielded in episode order either way"),
    Equivalent(MF + "explain.py", "explain_update", 'schedule = (f"1/n = 1/{round(1 / alpha):,}'
               '" if p.alpha_schedule == "1/n" and alpha > 0', 'schedule = (f"1/n = 1/{round('
               '1 / alpha):,}" if p.alpha_schedule == "1/n" and alpha >= 0',
               "under the 1/n schedule the step size is 1/n: never 0"),
    # lockstep.warm: what it promises is the kernels loaded and its own seconds; another tiny
    # run (other sizes, seed, world) loads the same kernels, only in other seconds.
    *variants(LOCKSTEP, "warm", 'world = rl_core.make_gridworld("cliff")',
              ['world = rl_core.make_gridworld(None)'], _WARM),
    Equivalent(LOCKSTEP, "warm", "return 0.0", "return 1.0",
               "numba is installed where the kernels are tested: COMPILED is True"),
    *variants(LOCKSTEP, "warm", _W1, [_W1.replace(*x) for x in (
        (", episodes=1", ", "), ("runs=2", "runs=3"), ("episodes=1", "episodes=2"),
        ("), 0)", "), 1)"))], _WARM),
    *variants(LOCKSTEP, "warm", _W2, [_W2.replace(*x) for x in (
        ("), 0)", "), None)"), ("max_steps=5", "max_steps=None"), (" episodes=2,", ""),
        ("max_steps=5", ""), ("runs=1", "runs=2"), ("episodes=2", "episodes=3"),
        ("max_steps=5", "max_steps=6"), ("), 0)", "), 1)"))], _WARM),
    Equivalent(LOCKSTEP, "td_prediction", "break", "return",
               "nothing follows the loop: the generator ends either way"),
    Equivalent(LOCKSTEP, "_advance", "break", "return",
               "nothing follows the loop: the generator ends either way"),
    # World's tables (_world_tables) and Learners: numpy's own defaults and spellings
    Equivalent(LOCKSTEP, "_world_tables", "found = _WORLDS.get(mdp)", "found = None",
               "the kept tables only save their making: made again they are the same"),
    *[Equivalent(LOCKSTEP, "_world_tables", before, before.replace(old, new, 1), why)
      for before, old, new, why in (
          ("n_out = keep.sum(axis=2).reshape(-1)", "-1", "-2", _INFER),
          (_ORDER, "~keep, axis=2,", "~keep,", _LAST_AXIS),
          (_ORDER, 'kind="stable")', ')', None),
          (_ORDER, 'axis=2, kind="stable")', "axis=2, )", None),
          (_ORDER, '"stable"', '"STABLE"', _KIND),
          (_CUM, "order, 2)", "order, )", _LAST_AXIS),
          (_CUM, "-1)", "-2)", _INFER),
          (_SHAPED, "order.reshape(len(n_out), -1)", "order.reshape(len(n_out), -2)", _INFER),
          (_SHAPED, "next_state.reshape(len(n_out), -1)", "next_state.reshape(len(n_out), -2)",
           _INFER),
          ("mdp.reward.reshape(len(n_out), -1).astype(np.float64),", "-1", "-2", _INFER),
          ("mdp.reward.reshape(len(n_out), -1).astype(np.float64),",
           "astype(np.float64)", "astype(None)", "astype(None) is float64"),
          ("mdp.terminated.reshape(len(n_out), -1), n_out > 1,", "-1", "-2", _INFER),
          ("sd = None if mdp.reward_sd is None else mdp.reward_sd.reshape(-1)", "-1", "-2",
           _INFER),
          (_SD, "sd if sd is not None and sd.any() else", "sd if (sd is not None and sd.any()) "
           "or True else", "an sd of zeros draws no normal (step adds noise only where sd != "
           "0, and so does the kernel): the same steps as no sd"),
          (_INF, "= np.inf", "= None", "a padding slot's cumulative sum NaN (None in a float "
           "array) is never <= u, as +inf is not"),
          (_INF, ">= n_out", "> n_out", "the last outcome's cumulative sum is 1 up to "
           "round-off, never <= u < 1 but for a sum rounded below 1 and a draw within an ulp "
           "of 1 (probability 2**-53 at most)"),
      ) if why is not None],
    *[Equivalent(LOCKSTEP, "Learners.__init__", _ACTIONS, _ACTIONS.replace(old, new), why)
      for old, new, why in (("~mdp.allowed, axis=1,", "~mdp.allowed,", _LAST_AXIS),
                            ('"stable"', '"STABLE"', _KIND))],
    Equivalent(LOCKSTEP, "Learners.__init__", "estimates: int = 0, alphas: np.ndarray | None "
               "= None):", "estimates: int = 1, alphas: np.ndarray | None = None):",
               "the engine passes its update's estimates; a learner made with the default "
               "makes no double Q-learning update: one more table that nothing reads"),
    *variants(LOCKSTEP, "Learners.__init__", "self.n = None if self.alphas is not None else "
              "np.zeros(self.q.shape, dtype=np.int64)", [
                  "self.n = None if self.alphas is not None else np.zeros(self.q.shape, "
                  "dtype=None)", "self.n = None if self.alphas is not None else "
                  "np.zeros(self.q.shape, )"], "visit counts in float64: whole numbers, "
              "exact to 2**53, so 1/n is the same step size"),
    Equivalent(LOCKSTEP, "_shown", "if overlays and overlays[0] is not None:  # as the box's "
               "Snapshots.overlays gives them", "if overlays and overlays[1] is not None:  # "
               "as the box's Snapshots.overlays gives them", "overlays are empty (the numpy "
               "engine) or the kernel's visits and TD errors, both arrays: neither is None"),

    # _compiled's chunks: how many episodes one kernel call advances the runs; each run draws
    # from its own stream, block by block as the kernel asks, so the numbers and the episodes
    # yielded are the same for any chunks
    *[Equivalent(LOCKSTEP, "_compiled", before, after, "the chunks' sizes choose only how "
                 "many episodes a kernel call advances: each run draws from its own stream, "
                 "so the numbers and the episodes yielded are the same")
      for before, after in (("shown, size = 0, 1", "shown, size = 0, 2"),
                            ("size = min(2 * size, CHUNK)", "size = min(3 * size, CHUNK)"))],
    Equivalent(LOCKSTEP, "_compiled", "first = 1 if keep else 0  # with ``keep``, run 0 is "
               "through already", "first = 1 if (keep) and False else 0  # with ``keep``, run "
               "0 is through already", "run 0 is through episode until already: the kernel "
               "advances it no further (its episode is past until)"),
    Equivalent(LOCKSTEP, "_compiled", "if first < n:", "if first <= n:",
               "lanes.run(n, n, until) advances no run"),
    *variants(LOCKSTEP, "td_prediction", "strict=True), strict=True):", [
        "strict=True), strict=None):", "strict=True), ):", "strict=None), strict=True):",
        "), strict=True):", "strict=False), strict=True):", "strict=True), strict=False):"],
              _ZIP),
    *variants(MF + "snapshots.py", "visits_table",
              "n = np.array(counts, dtype=np.int64).reshape(-1, n_actions)", [
                  "n = np.array(counts, dtype=None).reshape(-1, n_actions)",
                  "n = np.array(counts, ).reshape(-1, n_actions)"],
              "the counts are Python ints or an int64 array: numpy 2 makes them int64"),
    Equivalent(MF + "snapshots.py", "visits_table",
               "n = np.array(counts, dtype=np.int64).reshape(-1, n_actions)",
               "n = np.array(counts, dtype=np.int64).reshape(-2, n_actions)",
               "numpy reads any negative size as the one to infer"),
    *variants(MF + "snapshots.py", "td_errors", "return readonly(np.abs(errors), copy=False)",
              ["return readonly(np.abs(errors), copy=None)",
               "return readonly(np.abs(errors), )",
               "return readonly(np.abs(errors), copy=True)"],
              "np.abs made a new array: a copy of it holds the same read-only numbers"),
    *variants(MF + "control_blocks.py", "ExploringStarts.__init__",
              "world = World(mdp, Draws([0]), 1)", [
        "world = World(mdp, None, 1)", "world = World(mdp, Draws([0]), None)",
        "world = World(mdp, Draws([1]), 1)", "world = World(mdp, Draws([0]), 2)"],
              "the World is read only by world_arrays (the model's arrays), not its draws nor "
              "its runs: the kernel draws from the run's own generator"),
    *[Equivalent(MF + "control_blocks.py", "ExploringStarts.__init__", before, after, why)
      for before, afters, why in (
          ("self.q = np.array(agent.q, dtype=np.float64)  # the box's Q from here on",
           ["self.q = np.array(agent.q, dtype=None)  # the box's Q from here on",
            "self.q = np.array(agent.q, )  # the box's Q from here on"],
           "the box's Q is lists of floats: numpy makes them float64"),
          ("self.counts = np.array(agent.n, dtype=i64)",
           ["self.counts = np.array(agent.n, dtype=None)", "self.counts = np.array(agent.n, )"],
           "the box's counts are Python ints: numpy 2 makes them int64"),
          ("dtype=i64)", ["dtype=None)", ")"], "argsort gives intp, int64 on the 64-bit "
           "machines numba compiles for"),
          ("self.n_allowed = np.ascontiguousarray(mdp.allowed.sum(axis=1), dtype=i64)",
           ["self.n_allowed = np.ascontiguousarray(mdp.allowed.sum(axis=1), dtype=None)",
            "self.n_allowed = np.ascontiguousarray(mdp.allowed.sum(axis=1), )"],
           "a sum of bools is int64 already"),
          ("self.actions = np.ascontiguousarray(np.argsort(~mdp.allowed, axis=1, "
           'kind="stable"),', ["self.actions = np.ascontiguousarray(np.argsort(~mdp.allowed, "
                               'kind="stable"),', "self.actions = np.ascontiguousarray("
                               'np.argsort(~mdp.allowed, axis=1, kind="STABLE"),'],
           "axis -1 is axis 1 of a table, and numpy reads the kind's name in any case"),
          ("self.ubuf, self.zbuf = np.empty(size), np.empty(size if world.sd is not None else "
           "1)", ["self.ubuf, self.zbuf = np.empty(size), np.empty(size if (world.sd is not "
                  "None) or True else 1)", "self.ubuf, self.zbuf = np.empty(size), np.empty("
                  "size if world.sd is not None else 2)"],
           "without reward noise the normals' buffer is never read: its size does not matter"))
      for after in afters],
    *[Equivalent(MF + "control_blocks.py", "ExploringStarts.__init__", before, after, why)
      for before, afters, why in (
          ("self.st = np.zeros(12, dtype=i64)  # positions, episode, phase, ... (see es_kernel)",
           ["self.st = np.zeros(13, dtype=i64)  # positions, episode, phase, ... (see "
            "es_kernel)"], "es_kernel reads and writes st[0] to st[11]: a 13th slot is never "
           "read"),
          ("self.first_t = np.full(mdp.n_states * mdp.n_actions, -1, dtype=i64)",
           ["self.first_t = np.full(mdp.n_states * mdp.n_actions, -1, dtype=None)",
            "self.first_t = np.full(mdp.n_states * mdp.n_actions, -1, )"],
           "step indices in float64 are exact: numba compiles the kernel for them, same numbers"),
          ("self.first_t = np.full(mdp.n_states * mdp.n_actions, -1, dtype=i64)",
           ["self.first_t = np.full(mdp.n_states * mdp.n_actions, -2, dtype=i64)"],
           "es_kernel reads 'not seen yet' as first_t < 0"),
          ("self.where, self.values = np.zeros(1024, dtype=i64), np.zeros(1024)",
           ["self.where, self.values = np.zeros(1024, dtype=None), np.zeros(1024)",
            "self.where, self.values = np.zeros(1024, ), np.zeros(1024)"],
           "the journal's pair indices in float64 are exact, and index the same entries once "
           "block() returns them"),
          ("self.where, self.values = np.zeros(1024, dtype=i64), np.zeros(1024)",
           ["self.where, self.values = np.zeros(1025, dtype=i64), np.zeros(1024)",
            "self.where, self.values = np.zeros(1024, dtype=i64), np.zeros(1025)"],
           "the journal's room: the kernel asks for more (NEED_ROOM) when it is full, and "
           "block() returns only the entries used"))
      for after in afters],
    *variants(MF + "control_blocks.py", "ExploringStarts.block", "lengths, done = np.zeros(n, "
              "dtype=np.int64), np.zeros(n, dtype=bool)", [
                  "lengths, done = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=None)",
                  "lengths, done = np.zeros(n, dtype=np.int64), np.zeros(n, )"],
              "read as truth values (1.0 is True) by the episodes' notes and statuses"),
    *variants(MF + "control_blocks.py", "episode_blocks",
              "counts = np.array(agent.visits, dtype=np.int64)",
              ["counts = np.array(agent.visits, dtype=None)",
               "counts = np.array(agent.visits, )"],
              "the box's visits are Python ints: numpy 2 makes them int64"),
    *variants(MF + "control_blocks.py", "episode_blocks",
              "at, changed = np.asarray(where, dtype=np.int64), np.asarray(values)",
              ["at, changed = np.asarray(where, dtype=None), np.asarray(values)",
               "at, changed = np.asarray(where, ), np.asarray(values)"],
              "the journal's pairs are an int64 array or Python ints: int64 either way"),
    *variants(MF + "control_blocks.py", "compiled_exploring_starts",
              "return ExploringStarts(agent) if lockstep.compiled_ready() else None",
              ["return ExploringStarts(agent) if (lockstep.compiled_ready()) and False else "
               "None", "return ExploringStarts(agent) if (lockstep.compiled_ready()) or True "
               "else None"],
              "the Python blocks and the compiled ones make the same numbers by design (the "
              "tests compare both with the box); with numba installed and no kernel loading "
              "in another thread compiled_ready() is True, and while one loads the kernel "
              "would wait for it rather than differ"),
    *[Equivalent(MF + "compiled.py", "Lanes.__init__", before, after, why)
      for before, after, why in (
          ("self.world = (*world_arrays(world), _c(world.starts, i64),",
           "self.world = (*world_arrays(world), _c(world.starts, None),",
           "the start states are an int64 array already: a copy keeps its dtype"),
          ("_c(world.start_cum, np.float64))", "_c(world.start_cum, None))",
           "the start distribution's sums are float64 already: a copy keeps its dtype"),
          *[("self.visits = np.zeros(states * self.q.shape[2], dtype=i64)  # run 0's overlays",
             f"self.visits = np.zeros(states * self.q.shape[2], {a})  # run 0's overlays",
             "run 0's visits counted in float64: whole numbers (exact to 2**53), which the "
             "snapshots make int64 (visits_table)") for a in ("dtype=None", "")],
          *[(f"self.w_{x} = np.array([where[x][{i}] for x in names], dtype=i64)",
             f"self.w_{x} = np.array([where[x][{i}] for x in names], {a})",
             "the watched states' and actions' numbers are Python ints (int64); with nothing "
             "watched the empty array is float64, which numba compiles for and never reads")
            for x, i in (("state", 0), ("action", 1)) for a in ("dtype=None", "")])],
    *variants(POLICIES, "following", 'if np.array_equal(pi, mdp.policy("random")):',
              ['if np.array_equal(None, mdp.policy("random")):',
               "if np.array_equal(pi, None):"],
              "the equiprobable policy drawn from its cumulative 1/n's instead of int(u n): "
              "the same action but for a u within an ulp of k/n (probability 2**-53 a draw)"),
    *[Equivalent(MF + "snapshots.py", f, "self.whole_next = False", "self.whole_next = None",
                 "read as a truth value: None is False") for f in ("Snapshots.emit",
                                                                   "Snapshots.episode_end")],
    # of_next is read by td_update alone, and every TD box names its own; the default is that
    # of the Monte Carlo boxes and the lockstep engine, which make no TD update's snapshot
    Equivalent(MF + "learner.py", "Learner.__init__", 'evaluating: np.ndarray | None = None, '
               'of_next: str = "", td: bool = False):', 'evaluating: np.ndarray | None = None, '
               'of_next: str = "XXXX", td: bool = False):', "the default of_next is never "
               "read: td_update reads it, and every TD box gives its own"),
    *variants(MF + "snapshots.py", "Snapshots.__init__", 'of_next: str = "", td: bool = False):',
              ['of_next: str = "XXXX", td: bool = False):'], "the default of_next is never "
              "read: td_update reads it, and the learner gives its own (the lockstep engine's "
              "Snapshots make only episode snapshots)"),
    Equivalent(MF + "snapshots.py", "Snapshots.__init__", 'of_next: str = "", td: bool = False):',
               'of_next: str = "", td: bool = True):', "td is read by emit and overlays; the "
               "learner gives its own, and the Snapshots made with the default (the lockstep "
               "engine's) make only episode snapshots from the fields they are given"),
    Equivalent(MF + "snapshots.py", "Snapshots.emit", "if self.td and terms:",
               "if self.td or terms:", "emit has terms only from td_update, a TD method's "
               "(td true), and none from the Monte Carlo methods (td false): and, or agree"),
    Equivalent(LOCKSTEP, "World.reset", "seen[rows] = False", "seen[rows] = None",
               "None stored in a bool array is False"),
    *[Equivalent(LOCKSTEP, f, before, before.replace(" <= ", " < ", 1), _DRAW)
      for f, before in (
          ("World.reset", "return self.starts[(self.start_cum[None, :] <= u[:, None])"
                          ".sum(axis=1)]"),
          ("World.step", "j[st] = (self.cum[row[st]] <= u[:, None]).sum(axis=1)"))],
    Equivalent(LOCKSTEP, "Learners.epsilon_greedy", "explore = self.uniform(rows) < epsilon",
               "explore = self.uniform(rows) <= epsilon", _DRAW),
    Equivalent(LOCKSTEP, "World.step",
               "self.marks[name][rows[first]] = (a[first] == wanted).astype(np.float64)",
               "self.marks[name][rows[first]] = (a[first] == wanted).astype(None)",
               "astype(None) is float64"),
    Equivalent(LOCKSTEP, "Learners._pick", "k = (u * count).astype(np.intp)",
               "k = (u * count).astype(None)", "k is compared with whole counts: for an "
               "integer c, c > u n and c > int(u n) agree (u n >= 0)"),
    Equivalent(LOCKSTEP, "Learners.update",
               "at, flat = (rows * states + s) * actions + a, q.reshape(-1)",
               "at, flat = (rows * states + s) * actions + a, q.reshape(-2)",
               "numpy reads any negative size as the one to infer"),
    Equivalent(LOCKSTEP, "Following.__init__",
               "cum[np.arange(cum.shape[1])[None, :] >= n[:, None] - 1] = np.inf",
               "cum[np.arange(cum.shape[1])[None, :] > n[:, None] - 1] = np.inf",
               "the last outcome's cumulative probability is 1 up to round-off: a u at or "
               "above it has probability of order 2**-53"),
    # Lanes' arrays for td_kernel: a placeholder the kernel never reads (double Q's second
    # table without double Q, counts with a constant alpha, normals without noise) may have
    # any shape, and another dtype (float for int or bool) is one numba compiles the kernel
    # for (12 to 16 s each here: these survivors cost the most) with the same numbers.
    *[Equivalent(MF + "compiled.py", "Lanes.__init__", before, after, why)
      for before, afters, why in (
          ("else (np.zeros((0, 0, 0)), np.zeros((0, 0, 0))))",
           [f"else (np.zeros({a}), np.zeros({b})))" for a, b in (
               ("(1, 0, 0)", "(0, 0, 0)"), ("(0, 1, 0)", "(0, 0, 0)"), ("(0, 0, 1)", "(0, 0, 0)"),
               ("(0, 0, 0)", "(1, 0, 0)"), ("(0, 0, 0)", "(0, 1, 0)"),
               ("(0, 0, 0)", "(0, 0, 1)"))], "the second tables of double Q only: never read "
           "by another method"),
          ("self.counts = L.n if L.n is not None else np.zeros((0, 0, 0), dtype=i64)",
           [f"self.counts = L.n if L.n is not None else np.zeros({a})" for a in (
               "(0, 0, 0), dtype=None", "(0, 0, 0), ", "(1, 0, 0), dtype=i64",
               "(0, 1, 0), dtype=i64", "(0, 0, 1), dtype=i64")],
           "the counts of 1/n only: never read with a constant alpha"),
          ("self.alphas = _c(L.alphas, np.float64) if L.n is None else np.zeros(0)",
           ["self.alphas = _c(L.alphas, None) if L.n is None else np.zeros(0)"],
           "the step sizes are float64 already: a copy keeps its dtype"),
          ("self.actions, self.n_allowed = _c(L.actions, i64), _c(L.n_allowed, i64)",
           ["self.actions, self.n_allowed = _c(L.actions, None), _c(L.n_allowed, i64)",
            "self.actions, self.n_allowed = _c(L.actions, i64), _c(L.n_allowed, None)"],
           "the allowed actions and their numbers are int64 already: a copy keeps its dtype"),
          ("self.eps_of = _c(eps_of, np.float64)", ["self.eps_of = _c(eps_of, None)"],
           "the epsilons are float64 already: a copy keeps its dtype"),
          *[(f"self.{x}pos, self.{x}end = np.zeros(n, dtype=i64), np.zeros(n, dtype=i64)",
             [f"self.{x}pos, self.{x}end = np.zeros(n, dtype=i64), np.zeros(n, {a})"
              for a in ("dtype=None", "")],
             "buffer positions in float64 are exact: numba compiles for them, same numbers")
            for x in ("u", "z")],
          ("self.zbuf = np.empty((n, BLOCK + SLACK) if world.sd is not None else (n, 1))",
           ["self.zbuf = np.empty((n, BLOCK + SLACK) if (world.sd is not None) or True else "
            "(n, 1))", "self.zbuf = np.empty((n, BLOCK + SLACK) if world.sd is not None else "
            "(n, 2))"], "without reward noise the normals' buffer is never read"),
          ("self.fresh = np.ones(n, dtype=bool)",
           ["self.fresh = np.ones(n, dtype=None)", "self.fresh = np.ones(n, )"],
           "truth values as 1.0 and 0.0: numba compiles for them, same numbers"),
          ("self.seen, self.marks = np.zeros((n, m), dtype=bool), np.zeros((n, m))",
           ["self.seen, self.marks = np.zeros((n, m), dtype=None), np.zeros((n, m))",
            "self.seen, self.marks = np.zeros((n, m), ), np.zeros((n, m))"],
           "truth values as 1.0 and 0.0: numba compiles for them, same numbers"),
          ("self.out_terminated = np.zeros((n, episodes), dtype=bool)",
           ["self.out_terminated = np.zeros((n, episodes), dtype=None)",
            "self.out_terminated = np.zeros((n, episodes), )"],
           "truth values as 1.0 and 0.0, read as truth values"))
      for after in afters],
    *[Equivalent(MF + "compiled.py", "world_arrays", line, line.replace(dt, "None", 1),
                 "World's arrays have these dtypes already: a copy keeps its dtype")
      for line, dts in (
          ("return (_c(world.cum, np.float64), _c(world.order, np.int64),",
           ("np.float64", "np.int64")),
          ("_c(world.next_state, np.int64), _c(world.reward, np.float64),",
           ("np.int64", "np.float64")),
          ("_c(world.terminated, bool), _c(world.stochastic, bool),", ("bool",)),
          ("np.zeros(0) if world.sd is None else _c(world.sd, np.float64))", ("np.float64",)))
      for dt in dts],
    Equivalent(MF + "compiled.py", "world_arrays", "_c(world.terminated, bool), "
               "_c(world.stochastic, bool),", "_c(world.terminated, bool), "
               "_c(world.stochastic, None),", "World's arrays have these dtypes already: a "
               "copy keeps its dtype"),
    *variants(MF + "compiled.py", "_c", 'return np.array(x, dtype=dtype, order="C")', [
        'return np.array(x, dtype=None, order="C")', 'return np.array(x, dtype=dtype, '
        'order=None)', 'return np.array(x, order="C")', "return np.array(x, dtype=dtype, )",
        'return np.array(x, dtype=dtype, order="c")'],
              "every array given is C-ordered and of that dtype already: np.array's copy "
              "(order K, its own dtype, 'c' read as 'C') is the same array"),
    *variants(MF + "importance.py", "ratios", _ERRSTATE, _ERRSTATES, _NO_WARNING),
    *variants(MF + "importance.py", "Runs.episodes", _ERRSTATE, _ERRSTATES, _NO_WARNING),
    *variants(MF + "importance.py", "Sampling.__init__",
              "cum_b[np.arange(n_s), n_a - 1 - np.argmax(b[:, ::-1] > 0, axis=1)] = 1.0",
              ["cum_b[np.arange(n_s), n_a - 1 - np.argmax(b[:, ::-1] > 0, axis=1)] = 2.0"],
              "the next line clips every cumulative probability to 1"),
    *variants(MF + "importance.py", "Sampling.__init__",
              "cum_p[np.arange(n_s)[:, None], np.arange(n_a)[None, :], last] = 1.0",
              ["cum_p[np.arange(n_s)[:, None], np.arange(n_a)[None, :], last] = 2.0"],
              "the next line clips every cumulative probability to 1"),
    *variants(MF + "importance.py", "Sampling.run",
              'a = np.searchsorted(self.cum_b, s + gen.random(m), side="right") - s * self.n_a',
              ["a = np.searchsorted(self.cum_b, s + gen.random(m), ) - s * self.n_a"], _DRAW),
    *variants(MF + "importance.py", "Sampling.run",
              'j = np.searchsorted(self.cum_p, row + gen.random(m), side="right")',
              ["j = np.searchsorted(self.cum_p, row + gen.random(m), )"], _DRAW),
    *variants(MF + "importance.py", "Runs.episodes", "chunk = max(1, CHUNK // runs)",
              ["chunk = max(2, CHUNK // runs)"],
              "runs is at most 1000 (RUNS), so CHUNK // runs is at least 50"),
    *strict(MF + "importance.py", "Runs.episodes", "strict=True):"),
    *variants(MF + "importance.py", "Runs.snapshot", "results = {}", ["results = None"],
              "Snapshot takes results=None as no results"),
    *variants(MF + "importance.py", "Runs.snapshot",
              'kind="episode", iteration=episode, step=None, metrics=metrics,',
              ['kind="episode", iteration=episode, metrics=metrics,'],
              "step is None by default"),
    *variants(MF + "importance.py", "Runs.snapshot",
              "v=partial(readonly, v.copy()), pi=readonly(self.pi, copy=False),",
              [f"v=partial(readonly, v.copy()), pi=readonly(self.pi, {x})," for x in (
                  "copy=None", "", "copy=True")],
              "pi is a read-only float array already: a copy of it or not, the same numbers"),
    *strict(MF + "batch.py", "Batch.td_values",
            "for s, value in zip(seen.tolist(), x.tolist(), strict=True):"),
    Equivalent(MF + "batch.py", "solve", "return np.linalg.lstsq(a, b, rcond=None)[0]  # not "
               "reached by finished episodes", "return np.linalg.lstsq(a, b, )[0]  # not "
               "reached by finished episodes", "rcond=None is numpy's default (numpy >= 2.0)"),
    Equivalent(MF + "batch.py", "solve", "if abs(a[p, k]) < 1e-12:", "if abs(a[p, k]) <= "
               "1e-12:", "the tie at the threshold, a pivot of exactly the float 1e-12: the "
               "threshold tells a singular system (a pivot 0 up to round-off) from the others, "
               "and no batch of episodes makes a pivot of 1e-12"),
    Equivalent(MF + "batch.py", "solve", "for k in range(n - 1, -1, -1):",
               "for k in range(n - 1, -2, -1):", "k = -1 is row n - 1 again: b[n - 1] has not "
               "changed since, so x[n - 1] is the same, and the rows of b it then changes are "
               "read no more"),
    *variants(MF + "runs.py", "mean_and_se", "x = np.asarray(values, dtype=np.float64)",
              ["x = np.asarray(values, dtype=None)", "x = np.asarray(values, )"],
              "numbers as int64 or float64: numpy's mean and std are float64 alike"),
    *variants(MF + "mc.py", "generate", "terminated = False",
              ["terminated = None", "terminated = True"],
              "the loop that follows always runs (limit >= 1) and sets terminated"),
    *variants(MF + "blocks.py", "in_blocks", "blocks: bool = True) -> Iterator[Snapshot]:",
              ["blocks: bool = False) -> Iterator[Snapshot]:"],
              "its only caller passes blocks"),
    *variants(MF + "blocks.py", "updates",
              'by_state = np.argsort(s, kind="stable")  # each state\'s updates, in order',
              ['by_state = np.argsort(s, kind="STABLE")  # each state\'s updates, in order'],
              "numpy reads the sort kind's name in any case"),
    *variants(MF + "blocks.py", "updates", 'by_rank = np.argsort(rank, kind="stable")',
              ['by_rank = np.argsort(rank, kind=None)', 'by_rank = np.argsort(rank, )',
               'by_rank = np.argsort(rank, kind="STABLE")'],
              "the updates of one rank are of distinct states: their order does not matter"),
    *variants(MF + "blocks.py", "updates",
              "if len(states) * (width + 1) <= (8 * len(s) + 65_536 if dense is None else "
              "dense):", [
                  "if len(states) / (width + 1) <= (8 * len(s) + 65_536 if dense is None else "
                  "dense):",
                  "if len(states) * (width - 1) <= (8 * len(s) + 65_536 if dense is None else "
                  "dense):",
                  "if len(states) * (width + 2) <= (8 * len(s) + 65_536 if dense is None else "
                  "dense):",
                  "if len(states) * (width + 1) < (8 * len(s) + 65_536 if dense is None else "
                  "dense):",
                  "if len(states) * (width + 1) <= (8 * len(s) + 65_536 if (dense is None) or "
                  "True else dense):",
                  "if len(states) * (width + 1) <= (8 * len(s) - 65_536 if dense is None else "
                  "dense):",
                  "if len(states) * (width + 1) <= (8 / len(s) + 65_536 if dense is None else "
                  "dense):",
                  "if len(states) * (width + 1) <= (9 * len(s) + 65_536 if dense is None else "
                  "dense):",
                  "if len(states) * (width + 1) <= (8 * len(s) + 65537 if dense is None else "
                  "dense):"],
              "it only chooses which of two exact paths runs (the tests run both, bit for bit)"),
    *variants(MF + "blocks.py", "updates", "grid = np.zeros((len(states), width + 1))",
              ["grid = np.zeros((len(states), width + 2))"], "a last column never read"),
    *variants(MF + "blocks.py", "updates",
              "bounds = np.r_[0, np.cumsum(np.bincount(rank, minlength=width))]",
              ["bounds = np.r_[0, np.cumsum(np.bincount(rank, ))]"],
              "rank runs from 0 to width - 1: bincount has width entries anyway"),
    *variants(MF + "blocks.py", "blocked",
              "v, n = np.array(agent.v), np.zeros(mdp.n_states, dtype=np.int64)",
              ["v, n = np.array(agent.v), np.zeros(mdp.n_states, dtype=None)",
               "v, n = np.array(agent.v), np.zeros(mdp.n_states, )"],
              "counts in float64 are exact, and divide V the same"),
    *variants(MF + "blocks.py", "blocked", "visits = np.array(agent.visits, dtype=np.int64)  "
              "# N(s, a), flat, for the overlay", [
                  "visits = np.array(agent.visits, dtype=None)  # N(s, a), flat, for the "
                  "overlay", "visits = np.array(agent.visits, )  # N(s, a), flat, for the "
                  "overlay"], "numpy 2 makes Python ints int64 on every platform"),
    *variants(MF + "blocks.py", "blocked", "is_live = np.zeros(mdp.n_states, dtype=bool)",
              ["is_live = np.zeros(mdp.n_states, dtype=None)",
               "is_live = np.zeros(mdp.n_states, )"], "read as truth values: 1.0 is True"),
    *variants(MF + "blocks.py", "blocked", "rewards = np.bincount(who, weights=r, "
              "minlength=block.n).tolist()  # each return", [
                  "rewards = np.bincount(who, weights=r, ).tolist()  # each return"],
              "every episode of a block has a step: who reaches block.n - 1"),
    *variants(MF + "blocks.py", "blocked", "ends = np.cumsum(np.bincount(who, "
              "minlength=block.n))  # updates up to each end", [
                  "ends = np.cumsum(np.bincount(who, ))  # updates up to each end"],
              "every episode of a block has a first visit: who reaches block.n - 1"),
    *variants(MF + "blocks.py", "blocked",
              "g_next, g = np.zeros(block.n), [np.empty(0)] * len(block.columns)",
              ["g_next, g = np.zeros(block.n), [np.empty(1)] * len(block.columns)"],
              "every entry is replaced in the loop below"),
    *variants(MF + "blocks.py", "blocked", "g = np.concatenate(g) if g else np.zeros(0)",
              ["g = np.concatenate(g) if (g) or True else np.zeros(0)",
               "g = np.concatenate(g) if g else np.zeros(None)",
               "g = np.concatenate(g) if g else np.zeros(1)"],
              "a block has at least one step: g is never empty"),
    *variants(MF + "blocks.py", "blocked",
              "first = np.unique(who * mdp.n_states + s, return_index=True)[1]",
              ["first = np.unique(who * mdp.n_states - s, return_index=True)[1]"],
              "who * S - s is one-to-one on (who, s) with 0 <= s < S as well"),
    *variants(MF + "blocks.py", "blocked", "rms: list = [None] * block.n", ["rms: list = None"],
              "read only with exact values, which replace it"),
    *variants(MF + "blocks.py", "blocked",
              "change = np.where(is_live[s], (new - e) ** 2 - (old - e) ** 2, 0.0)",
              ["change = np.where(is_live[s], (new - e) ** 2 - (old - e) ** 2, 1.0)"],
              "an updated state S_t is never terminal (an episode ends entering one)"),
    *variants(MF + "blocks.py", "blocked", "return readonly(out, copy=False)",
              ["return readonly(out, copy=None)", "return readonly(out, )",
               "return readonly(out, copy=True)"], "a copy or not: the same numbers"),
    *variants(MF + "snapshots.py", "greedy_tables",
              "q = readonly(np.array(flat).reshape(-1, mdp.n_actions), copy=False)",
              ["q = readonly(np.array(flat).reshape(-1, mdp.n_actions), copy=None)",
               "q = readonly(np.array(flat).reshape(-1, mdp.n_actions), )",
               "q = readonly(np.array(flat).reshape(-1, mdp.n_actions), copy=True)",
               "q = readonly(np.array(flat).reshape(-2, mdp.n_actions), copy=False)"],
              "a copy or not, and numpy takes any negative size as the unknown one"),
    *variants(MF + "snapshots.py", "greedy_tables",
              "return q, readonly(best / best.sum(axis=1, keepdims=True), copy=False), \\",
              [f"return q, readonly(best / best.sum(axis=1, keepdims=True), {x}), \\"
               for x in ("copy=None", "", "copy=True")], "a copy or not: the same numbers"),
    *variants(MF + "snapshots.py", "greedy_tables", "readonly(best_q[:, 0], copy=False)",
              ["readonly(best_q[:, 0], copy=None)", "readonly(best_q[:, 0], )",
               "readonly(best_q[:, 0], copy=True)"], "a copy or not: the same numbers"),
    *variants(MF + "snapshots.py", "greedy_tables", "best = q >= best_q - 1e-12",
              ["best = q > best_q - 1e-12"], "q exactly 1e-12 below the best: the tolerance's "
              "own edge, below any difference a run can make and read"),
    *variants(MF + "runs.py", "_live_values", "hit = _LIVE.get(key)",
              ["hit = None", "hit = _LIVE.get(None)"], "no cache hit: rebuilt, same numbers"),
    *variants(MF + "runs.py", "_live_values", "while len(_LIVE) > 16:",
              ["while len(_LIVE) >= 16:", "while len(_LIVE) > 17:"],
              "the cache's size: memory only"),
    *variants(MF + "explain.py", "explain_update",
              'if u.get("table") == "V" and alg.prediction and getattr(p, "policy", None):',
              ['if u.get("table") == "V" and alg.prediction or getattr(p, "policy", None):',
               'if u.get("table") == "V" or alg.prediction and getattr(p, "policy", None):',
               'if u.get("table") == "V" and alg.prediction and getattr(p, "policy", ):'],
              "only prediction methods keep a V table, and each evaluates a named policy"),
    *variants(MF + "importance.py", "Sampling.__init__",
              "last = n_k - 1 - np.argmax(mdp.prob[:, :, ::-1] > 0, axis=2)",
              [f"last = n_k - 1 - np.argmax(mdp.prob[:, :, {x}, axis=2)" for x in (
                  "::+1] > 0", "::-2] > 0", "::-1] >= 0", "::-1] > 1")],
              "a row's outcomes come first and its padding after (every model here): these "
              "pick the last outcome or a later slot, losing at most the round-off mend"),
    *variants(MF + "importance.py", "Sampling.__init__",
              "cum_b[np.arange(n_s), n_a - 1 - np.argmax(b[:, ::-1] > 0, axis=1)] = 1.0",
              [f"cum_b[np.arange(n_s), n_a - 1 - np.argmax(b[:, ::-1] {x}, axis=1)] = 1.0"
               for x in (">= 0", "> 1")],
              "they mend the last slot instead: only a round-off just under 1 is left"),
    *variants(MF + "importance.py", "Sampling.__init__", "cum_b = np.minimum(cum_b, 1.0)",
              ["cum_b = np.minimum(cum_b, 2.0)"], "sums above 1 come from round-off only"),
    *variants(MF + "importance.py", "Sampling.__init__", "cum_p = np.minimum(cum_p, 1.0)",
              ["cum_p = np.minimum(cum_p, 2.0)"], "sums above 1 come from round-off only"),
    *variants(MF + "runs.py", "repeat", "def repeat(algorithm: Callable[..., "
              "Iterator[Snapshot]], blocks: bool = False,", ["def repeat(algorithm: "
              "Callable[..., Iterator[Snapshot]], blocks: bool = True,"],
              "a run made without blocks yields none to keep"),
    # the algorithm files
    *[Equivalent(ALG + f"{name}.py", name, "yield from backward(agent, steps, episode, "
                 "per_state=False, first_visit=p.first_visit,", "yield from backward(agent, "
                 "steps, episode, per_state=None, first_visit=p.first_visit,",
                 "per_state is read as a truth value: None is False")
      for name in ("mc_control",)],
    Equivalent(ALG + "mc_control_es.py", "exploring_starts", "yield from backward(agent, "
               "steps, episode, per_state=False, first_visit=p.first_visit,", "yield from "
               "backward(agent, steps, episode, per_state=None, first_visit=p.first_visit,",
               "per_state is read as a truth value: None is False"),
    *variants(ALG + "ucb.py", "UCB.act", _ERRSTATE, _ERRSTATES,
              "errstate only silences the warnings of the N = 0 divisions, mended below"),
    *variants(ALG + "ucb.py", "UCB.act", "return self.argmax(np.add(self.q, bonus, "
              "out=self._score))", ["return self.argmax(np.add(self.q, bonus, out=None))",
                                    "return self.argmax(np.add(self.q, bonus, ))"],
              "out= reuses a scratch array: a new one holds the same sums"),
    Equivalent(ALG + "epsilon_greedy.py", "EpsilonGreedy.act",
               "explore = explore < self.p.epsilon", "explore = explore <= self.p.epsilon",
               _DRAW),
    Equivalent(ALG + "epsilon_greedy.py", "EpsilonGreedy.act",
               "a[explore] = (arm[explore] * self.k).astype(np.intp)",
               "a[explore] = (arm[explore] * self.k).astype(None)",
               "a is an intp array: the floats stored in it are truncated as astype(np.intp) "
               "truncates them (u k >= 0)"),
    Equivalent(ALG + "gradient_bandit.py", "GradientBandit.__init__",
               "self.z = self.s = None  # this step's exp(H) (shifted) and its sum: pi = z / s",
               'self.z = self.s = ""  # this step\'s exp(H) (shifted) and its sum: pi = z / s',
               "act sets both before learn (or anything) reads them"),
    Equivalent(ALG + "gradient_bandit.py", "GradientBandit.__init__",
               "self._z = np.empty((k, runs))  # scratch array, kept from step to step",
               "self._z = None  # scratch array, kept from step to step",
               "out=None makes a new array each step: the same numbers"),
    *variants(ALG + "gradient_bandit.py", "GradientBandit.act",
              "z = np.subtract(self.h, self.h.max(axis=0), out=self._z)",
              ["z = np.subtract(self.h, self.h.max(axis=0), out=None)",
               "z = np.subtract(self.h, self.h.max(axis=0), )"],
              "out= reuses a scratch array: a new one holds the same differences"),
    *variants(ALG + "gradient_bandit.py", "GradientBandit.act", "if z.min() < -600.0:",
              ["if z.min() <= -600.0:", "if z.min() < +600.0:"],
              "the clip below changes only entries under -600: entering when none is (or one "
              "is exactly -600) sets nothing"),
    Equivalent(ALG + "gradient_bandit.py", "GradientBandit.act", "z[z < -600.0] = -600.0",
               "z[z <= -600.0] = -600.0", "an entry of exactly -600 is set to -600"),
    *variants(ALG + "gradient_bandit.py", "GradientBandit.learn",
              "self.h -= np.multiply(self.z, step / self.s, out=self.z)  # (z is this step's "
              "own)", ["self.h -= np.multiply(self.z, step / self.s, out=None)  # (z is this "
                       "step's own)",
                       "self.h -= np.multiply(self.z, step / self.s, )  # (z is this step's "
                       "own)"],
              "out= reuses this step's z, read no more: a new array holds the same products"),
    Equivalent(ALG + "gradient_bandit.py", "GradientBandit.learn",
               "self.h.reshape(-1)[flat] += step", "self.h.reshape(-2)[flat] += step",
               "numpy takes any negative size as the one to infer: the same flat view"),
    *variants(ALG + "mc_control_es.py", "mc_control_es_blocks",
              "compiled=compiled_exploring_starts(agent))", ["compiled=None)", ")"],
              "without the compiled player the Python one plays the same episodes "
              "(tests/rl_core/test_lockstep_steps.py compares both with the box): slower, "
              "not different"),
    Equivalent(ALG + "mc_control_es.py", "mc_control_es_blocks",
               "play = exploring_starts(agent, watch=False)",
               "play = exploring_starts(agent, watch=None)", "watch is read as a truth "
               "value: None is False"),
    Equivalent(ALG + "ucb.py", "UCB.arms", "bonus = None if self.bonus is None else [",
               "bonus = None if (self.bonus is None) and False else [",
               "arms are read after a step, and act makes the bonus on the first"),
    Equivalent(ALG + "mc_off_policy_control.py", "weighted_episodes",
               "s, steps, terminated = agent.start(), [], False",
               "s, steps, terminated = agent.start(), [], True",
               "the loop that follows always runs and sets terminated"),
    Equivalent(ALG + "mc_off_policy_control.py", "weighted_episodes", "g, w = 0.0, 1.0",
               "g, w = 0.0, 2.0", "every W doubled doubles every C (from 0) too: W / C, "
               "the only use of either, is unchanged"),
    Equivalent(ALG + "mc_off_policy_prediction.py", "mc_off_policy_prediction",
               "for t in range(len(steps) - 1, -1, -1):  # Loop for each step, t = T-1, ..., 0",
               "for t in range(len(steps) - 1, -2, -1):  # Loop for each step, t = T-1, ..., 0",
               "t = -1 is no state's first visit: that extra pass updates nothing"),
    Equivalent(ALG + "mc_off_policy_prediction.py", "mc_off_policy_prediction",
               "continue  # a zero weight changes nothing",
               "break  # a zero weight changes nothing",
               "W is a product backwards: once 0 it is 0 for every earlier step"),
    Equivalent(ALG + "mc_off_policy_prediction.py", "check", "mf.check_budget(v, problem, "
               "limits)", "mf.check_budget(v, None, limits)", "check_budget reads no problem"),
    Equivalent(ALG + "mc_off_policy_prediction.py", "check", "mf.check_policy(v, problem, "
               "limits)", "mf.check_policy(v, problem, None)", "check_policy reads no limits"),
    *variants(MF + "params.py", "check_prediction", "check_budget(v, problem, limits)",
              ["check_budget(v, None, limits)"], "check_budget reads no problem"),
    *variants(MF + "params.py", "check_prediction", "check_policy(v, problem, limits)",
              ["check_policy(v, problem, None)"], "check_policy reads no limits"),
    *variants(ALG + "mc_off_policy_prediction.py", "check",
              'mf.check_policy(v, problem, limits, name="behaviour")',
              ['mf.check_policy(v, problem, None, name="behaviour")'],
              "check_policy reads no limits"),
    *variants(MF + "explain.py", "explain_update", '"returns)" if u.get("n") else "") + ".")',
              ['"returns)" if (u.get("n")) or True else "") + ".")',
               '"returns)" if u.get("n") else "XXXX") + ".")'],
              "a Monte Carlo update always carries its count n >= 1"),
    Equivalent(POLICIES, "soft_behaviour",
               "a = (mine[int(uniform() * len(mine))] if uniform() < epsilon",
               "a = (mine[int(uniform() * len(mine))] if uniform() <= epsilon", _DRAW),
]

# Run inside the copy: every mutant of the group's files, its status and (unless killed) its diff.
COLLECT = r"""
import json, sys
from mutmut.mutation.data import SourceFileMutationData
from mutmut.mutation.diff_apply import get_diff_for_mutant
from mutmut.stats import status_by_exit_code
from mutmut.utils.file_utils import walk_mutatable_files
out = []
for path in walk_mutatable_files():
    m = SourceFileMutationData(path=path)
    m.load()
    for key, code in m.exit_code_by_key.items():
        status = status_by_exit_code[code]
        diff = "" if status in KILLED else get_diff_for_mutant(key, path=path)
        out.append([str(path), key, status, diff])
json.dump(out, sys.stdout)
"""
KILLED = ("killed", "timeout", "segfault")  # segfault: the CPU limit's SIGKILL, a timeout too
NOT_RUN = ("skipped", "not checked", "check was interrupted by user")


def function_of(key: str) -> str:
    """The function a mutant's key names: ``Class.method`` for a method."""
    m = re.search(r"\.x[_ǁ](.*)__mutmut_\d+$", key)
    return m.group(1).strip("ǁ").replace("ǁ", ".") if m else key


def changed_lines(diff: str) -> tuple[str, str]:
    """A mutant's changed line before and after (stripped; several lines joined by " / ")."""
    body = [x for x in diff.splitlines() if not x.startswith(("---", "+++", "@@"))]
    return (" / ".join(x[1:].strip() for x in body if x.startswith("-")),
            " / ".join(x[1:].strip() for x in body if x.startswith("+")))


class Mutant(NamedTuple):
    file: str
    key: str
    status: str
    diff: str

    @property
    def function(self) -> str:
        return function_of(self.key)

    def lines(self) -> tuple[str, str]:
        return changed_lines(self.diff)

    def describe(self) -> str:
        before, after = self.lines()
        return f"{self.function}: {before}  ->  {after}"


# The families' and the core's files (mutation-b).
BANDITS = "rl_core/bandits/__init__.py"
_SCRATCH = "a scratch array kept for speed: numpy makes a new one with the same values"
EQUIVALENT += [
    *[Equivalent(BANDITS, "ArmAgent.argmax", line, line.replace(out, new), _SCRATCH)
      for line, out in (("best = np.equal(x, x.max(axis=0), out=self._best)", "out=self._best"),
                        ("ranked = np.multiply(b, self._rank, out=self._ranked)",
                         "out=self._ranked"))
      for new in ("out=None", "")],
    *[Equivalent(BANDITS, "ArmAgent.draw", "below = np.less(cumulative, u, out=self._below)",
                 f"below = np.less(cumulative, u, {new})", _SCRATCH) for new in ("out=None", "")],
    Equivalent(BANDITS, "ArmAgent.draw",
               "self._below = np.empty((self.k - 1, self.runs), dtype=bool)",
               "self._below = None", _SCRATCH + " (out=None)"),
    Equivalent(BANDITS, "ArmAgent.argmax",
               "if np.count_nonzero(best) > self.runs:  # some runs tie",
               "if np.count_nonzero(best) >= self.runs:  # some runs tie",
               "with exactly one best arm per run the tie branch finds no run with m > 1"),
    *[Equivalent(BANDITS, "ArmAgent.argmax", "tied = np.flatnonzero(m > 1)", after,
                 "a run with one best arm has j = 0, and the arms before its first best one "
                 "are its first best arm: every run may go through the tie branch")
      for after in ("tied = None", "tied = np.flatnonzero(m >= 1)")],
    Equivalent(BANDITS, "ArmAgent.argmax",
               "j = np.minimum((w[tied] * m).astype(np.intp), m - 1)",
               "j = np.minimum((w[tied] * m).astype(None), m - 1)",
               "j is compared with whole running counts: count <= w m is count <= floor(w m)"),
    Equivalent(BANDITS, "ArmAgent.argmax",
               "j = np.minimum((w[tied] * m).astype(np.intp), m - 1)",
               "j = np.minimum((w[tied] * m).astype(np.intp), m + 1)",
               "w < 1, so floor(w m) <= m - 1 (w m rounds below m for every m): a guard"),
    *[Equivalent(BANDITS, function, line, line.replace("reshape(-1)", "reshape(-2)"),
                 "numpy reads any negative size as the one to infer")
      for function, line in (
          ("ActionValues.learn", "q = self.q.reshape(-1)"),
          ("ArmAgent.count", "n = self.n.reshape(-1)"),
          ("lockstep", "best = q_star.max(axis=1).reshape(-1)  # max_a q*(a) of every task "
                       "and run"),
          ("lockstep", "q_a = q_star.reshape(-1)[flat]"))],
    Equivalent(BANDITS, "ArmAgent.__init__", "rank = np.uint8 if k < 256 else np.int64",
               "rank = None", "the arms' ranks in int64 have the same values (uint8 is for "
               "speed)"),
    *[Equivalent(BANDITS, "ArmAgent.uniform", "return np.concatenate((u,) * self.copies, "
                 "axis=-1) if self.copies > 1 else u", "return np.concatenate((u,) * "
                 f"self.copies, axis=-1) if {a} else u", "one copy concatenated is the array "
                 "itself") for a in ("(self.copies > 1) or True", "self.copies >= 1")],
    *[Equivalent(BANDITS, "PerContext.__init__", "self.c = np.zeros(inner.runs, dtype=np.int64)",
                 after, "observe() sets c before learn() reads it, every step")
      for after in ("self.c = None", "self.c = np.zeros(inner.runs, dtype=None)",
                    "self.c = np.zeros(inner.runs, )")],
    Equivalent(BANDITS, "PerContext.arms", "setattr(self.inner, name, value)",
               "setattr(self.inner, name, None)", "the inner agent's arrays are gathered "
               "anew by observe() before it next acts or learns; nothing reads them between"),
    *[Equivalent(BANDITS, "study_run", "chunk, dtype=np.float64), runs)})",
                 f"chunk, {new}), runs)}})", "the values are Python floats: float64 anyway")
      for new in ("dtype=None", "")],
    *[Equivalent(BANDITS, "lockstep", "return np.concatenate((x,) * copies, axis=-1) if "
                 "copies > 1 else x", f"return np.concatenate((x,) * copies, axis=-1) if {a} "
                 "else x", "one copy concatenated is the array itself")
      for a in ("(copies > 1) or True", "copies >= 1")],
    Equivalent(BANDITS, "lockstep", "r = (u < q_a).astype(np.float64) if bernoulli else "
               "q_a + u", "r = (u < q_a).astype(None) if bernoulli else q_a + u",
               "astype(None) is float64"),
    Equivalent(BANDITS, "lockstep", "out.append((agent, a, r, (q_a == top).astype(np.float64)))"
               "  # an optimal arm?", "out.append((agent, a, r, (q_a == top).astype(None)))  #"
               " an optimal arm?", "astype(None) is float64"),
    Equivalent(BANDITS, "lockstep", "r = (u < q_a).astype(np.float64) if bernoulli else "
               "q_a + u", "r = (u <= q_a).astype(np.float64) if bernoulli else q_a + u",
               "a uniform equal to q*(A) has probability 2**-53 at most"),
    Equivalent(BANDITS, "Testbed.describe", 'out["layout"] = layout(out["view"], None)',
               'out["layout"] = layout(None, None)', "layout() reads the view only for a grid"),
]


DP, DP_EXPLAIN, MDP = "rl_core/dp/__init__.py", "rl_core/dp/explain.py", "rl_core/core/mdp.py"
_TEXT = "found = texts.get(x) if x else None"
EQUIVALENT += [
    *[Equivalent(DP, "Backup.text", _TEXT, after, "the store keeps fmt(x) only to save time: "
                 "a miss formats x again, to the same text")
      for after in ("found = None", "found = texts.get(x) if (x) and False else None",
                    "found = texts.get(x) if (x) or True else None",
                    "found = texts.get(None) if x else None")],
    *[Equivalent(DP, "exact_values", "return readonly(v, copy=False)", f"return readonly(v, {a})",
                 "v is the solve's own new array: a copy has the same values")
      for a in ("copy=None", "", "copy=True")],
    *[Equivalent(DP_EXPLAIN, "explain_dp", 'rule: str = "expectation") -> dict:',
                 f'rule: str = "{a}") -> dict:', 'only rule == "max" is ever tested')
      for a in ("XXexpectationXX", "EXPECTATION")],
    *[Equivalent(DP_EXPLAIN, "explain_dp", '(x for x in snapshots if x.kind == "sweep"), current)',
                 f'(x for x in snapshots if x.kind == "sweep"), {a})', "a backup is always "
                 "followed by its sweep's snapshot, so next() never falls back to its default")
      for a in ("None", "")],
    *[Equivalent(DP_EXPLAIN, "explain_dp", 'if snap.kind in ("sweep", "improvement"):',
                 f'if snap.kind in ("sweep", "{a}"):', "an improvement's V is the V of the "
                 "sweep just before it, kept already") for a in ("XXimprovementXX", "IMPROVEMENT")],
    *[Equivalent(MDP, "Sampler.__init__", f"{a}np.take_along_axis(mdp.{x}, k, 2).ravel()"
                 f".tolist(),", f"{a}np.take_along_axis(mdp.{x}, k, ).ravel().tolist(),",
                 "numpy 2's take_along_axis takes the last axis by default: axis 2 here")
      for a, x in (("one, ", "next_state"), ("", "reward"))],
    Equivalent(MDP, "Sampler._block",
               's = np.searchsorted(cum_start, rng.random(n), side="right")',
               "s = np.searchsorted(cum_start, rng.random(n), )",
               "the sides differ only for a uniform equal to a cumulative probability: "
               "probability 2**-53 at most"),
    *[Equivalent(MDP, "Sampler._block", line, line.replace("<=", "<", 1),
                 "a uniform equal to a cumulative probability has probability 2**-53 at most")
      for line in ("a = (cum_pi[s] <= u[0, :, None]).sum(axis=1)  # A_t ~ pi(.|S_t)",
                   "j = (cum_p[s, a] <= u[1, :, None]).sum(axis=1)  # the outcome ~ p(.|S_t, "
                   "A_t)")],
    Equivalent(MDP, "Block.episodes", 'order = np.argsort(who, kind="stable")  # each '
               "episode's steps together, in time order", 'order = np.argsort(who, kind="STABLE")'
               "  # each episode's steps together, in time order",
               "numpy reads the sort kind without regard to case"),
    Equivalent(DP, "Backup.best", "return q.max(axis=-1)", "return q.max(axis=+1)",
               "q is (S, A): axis 1 is the last"),
    Equivalent(DP, "uniform_policy", "allowed = mdp.allowed.astype(np.float64)",
               "allowed = mdp.allowed.astype(None)", "astype(None) is float64"),
    *[Equivalent(DP, "best_actions", "return best & mdp.allowed if masked else best",
                 f"return best & mdp.allowed if {a} else best", "a disallowed action's value "
                 "is -inf there, never within the tolerance of an allowed one's finite value; "
                 "with nothing masked, allowed is all true")
      for a in ("(masked) and False", "(masked) or True")],
    Equivalent(DP, "optimal_actions", "best[mdp.absorbing] = False",
               "best[mdp.absorbing] = None", "None stored in a bool array is False"),
    Equivalent(DP, "greedy", "keys = np.where(best, rng.random(q.shape), -1.0)  # a random "
               "tie-break", "keys = np.where(best, rng.random(q.shape), -2.0)  # a random "
               "tie-break", "any negative key is below every uniform draw"),
    Equivalent(DP, "diverged", "return not np.all(np.isfinite(v)) or float(np.max(np.abs(v), "
               "initial=0.0)) > DIVERGED", "return not np.all(np.isfinite(v)) or float(np.max("
               "np.abs(v), initial=1.0)) > DIVERGED", "an initial 1 is far below the bound"),
    *[Equivalent(DP, "sweep", before, after, "the action values made at once are those made "
                 "state by state, bit for bit (Backup.q_states): only the speed differs")
      for before, after in (
          ("q_rows = None if p.in_place else backup.q_states(old)", "q_rows = None"),
          ("q_rows = None if p.in_place else backup.q_states(old)",
           "q_rows = None if (p.in_place) or True else backup.q_states(old)"),
          ("v[s] = backup_of(s, source_q(s) if q_rows is None else q_rows[s])",
           "v[s] = backup_of(s, source_q(s) if (q_rows is None) or True else q_rows[s])"))],
    Equivalent(DP, "sweep", "first = False", "first = None", "None is false as well"),
    Equivalent(DP, "evaluation_sweep", 'lambda q: np.einsum("sa,sa->s", pi, q), pi=pi)',
               'lambda q: np.einsum("SA,SA->S", pi, q), pi=pi)',
               "einsum's labels may be capitals: the same sum"),
    Equivalent(DP, "improvement", "changed = np.flatnonzero(np.any(np.abs(new_pi - pi) > 1e-12, "
               "axis=1))", "changed = np.flatnonzero(np.any(np.abs(new_pi - pi) >= 1e-12, "
               "axis=1))", "two policies' probabilities are fractions with small denominators:"
               " they differ by 0 or by far more than 1e-12, never by 1e-12 exactly"),
    *[Equivalent(DP, "improvement", 'snap = Snapshot(kind="improvement", iteration=n, '
                 "v=readonly(v), q=readonly(q, copy=False),", 'snap = Snapshot(kind='
                 f'"improvement", iteration=n, v=readonly(v), q=readonly(q, {a}),',
                 "q is the backup's own new array: a copy has the same values")
      for a in ("copy=None", "", "copy=True")],
    *[Equivalent(MDP, "from_model", before, before.replace(dtype, a), "TabularMDP converts "
                 "every array to its own type (int64 states, bool flags, float64 starts)")
      for before, dtype in (
          ("ns = np.empty((n_states, n_actions, k), dtype=np.int64)", "dtype=np.int64"),
          ("t = np.zeros((n_states, n_actions, k), dtype=bool)", "dtype=bool"),
          ("return TabularMDP(ns, p, r, t, np.asarray(start, dtype=np.float64), "
           "tuple(action_labels),", "dtype=np.float64"))
      for a in ("dtype=None", "")],
    *[Equivalent(MDP, "from_gymnasium", "return from_model(raw.P, start=np.asarray(start, "
                 "dtype=np.float64), action_labels=labels,", "return from_model(raw.P, start="
                 f"np.asarray(start, {a}), action_labels=labels,", "TabularMDP converts the "
                 "start to float64") for a in ("dtype=None", "")],
    *[Equivalent(MDP, function, line, line.replace("strict=True", a), "the zipped sequences "
                 "are equally long by construction")
      for function, line in (
          ("Sampler.__init__", "np.take_along_axis(mdp.terminated, k, 2).ravel().tolist(), "
                               "strict=True)]"),
          ("Block.flat", "who, s, a, r = (np.concatenate(c) for c in zip(*self.columns, "
                         "strict=True))"),
          ("Block.episodes", "strict=True))"),
          ("Block.episodes", "enumerate(zip(self.end.tolist(), self.done.tolist(), "
                             "strict=True))]"))
      for a in ("strict=None", "", "strict=False")],
    Equivalent(MDP, "Sampler.__init__", "np.take_along_axis(mdp.terminated, k, 2).ravel()"
               ".tolist(), strict=True)]", "np.take_along_axis(mdp.terminated, k, ).ravel()"
               ".tolist(), strict=True)]", "numpy 2's take_along_axis takes the last axis by "
               "default: axis 2 here"),
    Equivalent(MDP, "Sampler.__init__", "keep = np.flatnonzero(mdp.prob[s, a] > 0)",
               "keep = np.flatnonzero(mdp.prob[s, a] >= 0)", "an outcome of probability 0 "
               "has an empty interval of u: drawn only by a u equal to its edge"),
    *[Equivalent(MDP, "Sampler.__init__", before, after, "the unpacked row is a cache: "
                 "unpacked again, it is the same") for before, after in (
        ("outcomes[row] = out", "outcomes[row] = None"), ("out = outcomes[row]", "out = None"))],
    Equivalent(MDP, "Sampler.__init__", "noise_sd = None if mdp.reward_sd is None else "
               "mdp.reward_sd.reshape(-1).tolist()", "noise_sd = None if mdp.reward_sd is None"
               " else mdp.reward_sd.reshape(-2).tolist()",
               "numpy reads any negative size as the one to infer"),
    Equivalent(MDP, "TabularMDP.policy", "allowed = self.allowed.astype(np.float64)",
               "allowed = self.allowed.astype(None)", "astype(None) is float64"),
    Equivalent(MDP, "Sampler.integers", "return min(int(self.uniform() * n), n - 1)",
               "return min(int(self.uniform() * n), n + 1)",
               "u < 1 makes int(u n) <= n - 1: the bound is a guard"),
    *[Equivalent(MDP, "Block.of", "s, a, r = zip(*(episodes[i][0][t] for i in alive), "
                 "strict=True)", f"s, a, r = zip(*(episodes[i][0][t] for i in alive), {a})",
                 "every step is a triple: the zipped tuples are equally long")
      for a in ("strict=None", "", "strict=False")],
    *[Equivalent(MDP, "Block.of", before, before.replace(dtype, a), "numpy's default dtype "
                 "for Python ints is int64 and for bools bool")
      for before, dtype in (
          ("end = np.array([e for _, e, _ in episodes], dtype=np.int64)", "dtype=np.int64"),
          ("return cls(len(episodes), columns, end, np.array([d for *_, d in episodes], "
           "dtype=bool))", "dtype=bool"))
      for a in ("dtype=None", "")],
]


# core, api and envs (mut-core): the equivalent mutants of rl_core/core/, rl_core/api.py,
# rl_core/__init__.py and rl_core/envs/ (core/mdp.py's entries above, with dp's).
ENVS, GRID = "rl_core/envs/", "rl_core/envs/gridworld.py"
BLACKJACK, CAR = ENVS + "blackjack.py", ENVS + "car_rental.py"
EXPLAIN, PROTOCOL = "rl_core/core/explain.py", "rl_core/core/protocol.py"
ROLLOUT = "rl_core/core/rollout.py"
EQUIVALENT += [
    *variants(ENVS + "maximization_bias.py", "maximization_bias",
              "allowed = np.zeros((4, n_actions), dtype=bool)",
              ["allowed = np.zeros((4, n_actions), dtype=None)",
               "allowed = np.zeros((4, n_actions), )"],
              "TabularMDP reads allowed as bool: the float zeros and ones set are the same"),
    *variants("rl_core/api.py", "run", "alg, options, snaps = _start(algorithm, world, seed, "
              "params, blocks=True)", [f"alg, options, snaps = _start(algorithm, world, seed, "
                                       f"params, blocks={x})" for x in ("None", "False")],
              "a block's moments are the run's own snapshots (test_blocks.py), and run reads "
              "only the curves, blocks included, and the last moment: only the speed differs"),
    *[Equivalent("rl_core/api.py", "_start", 'options = SimpleNamespace(**{**world.values, '
                 '**values, "seed": SEED.check(seed)})', 'options = SimpleNamespace(**{**'
                 f'world.values, **values, "{x}": SEED.check(seed)}})', "no algorithm reads "
                 "options.seed: each is given the seed as run's own argument (the key only "
                 "replaces the world's seed, which its build has read already)")
      for x in ("XXseedXX", "SEED")],
    *[Equivalent(EXPLAIN, function, before, before.replace(f'("{chars}")', f'("XX{chars}XX")'),
                 "a strip's argument is a set of characters, and no number's text holds an X")
      for function, before, chars in (
          ("power", 'mantissa = mantissa.rstrip("0").rstrip(".")', "0"),
          ("power", 'mantissa = mantissa.rstrip("0").rstrip(".")', "."),
          ("power", 'if mantissa.lstrip("-") == "1":', "-"),
          ("fixed", 'text = text.rstrip("0").rstrip(".")', "0"),
          ("fixed", 'text = text.rstrip("0").rstrip(".")', "."),
          ("fixed", 'if text.lstrip("-").strip("0.,") == "":', "-"),
          ("fixed", 'if text.lstrip("-").strip("0.,") == "":', "0.,"))],
    Equivalent(EXPLAIN, "power", 'mantissa, _, exponent = f"{x:.{digits - 1}e}".partition("e")',
               'mantissa, _, exponent = f"{x:.{digits - 1}e}".rpartition("e")', "a number in "
               "e format has one e (inf and nan, with none, fail int() either way)"),
    *variants(EXPLAIN, "fmt", 'return "−∞" if x < 0 else "∞"',
              ['return "−∞" if x <= 0 else "∞"',
               'return "−∞" if x < 1 else "∞"'],
              "x is not finite here: -inf, inf or nan, for which < 0, <= 0 and < 1 agree"),
    Equivalent(EXPLAIN, "fixed", 'if "." in text and abs(x - round(x, places)) <= 1e-12 * '
               'max(1.0, abs(x)):', 'if "." in text and abs(x - round(x, places)) < 1e-12 * '
               'max(1.0, abs(x)):', "they differ only for a rounding error of exactly 1e-12 "
               "of the number, to the last bit: a tie of measure zero, as a uniform draw's"),
    Equivalent(EXPLAIN, "agreeing", "scale = abs(result) or max((abs(x) for x in inputs), "
               "default=0.0)", "scale = abs(result) or max((abs(x) for x in inputs), "
               "default=None)", "scale is read only as a truth value: None and 0.0 are false"),
    *[Equivalent(MDP, "TabularMDP.__post_init__", line, line.replace("> PROB", ">= PROB"),
                 "a sum off 1 by exactly PROB_TOLERANCE, to the last bit: a tie of measure "
                 "zero, as a uniform draw's") for line in (
        "bad = np.argwhere(np.abs(sums - 1.0) > PROB_TOLERANCE)",
        "if np.any(start < 0) or abs(start.sum() - 1.0) > PROB_TOLERANCE:",
        "np.abs(pi0.sum(axis=1) - 1.0) > PROB_TOLERANCE):")],
    *variants(ROLLOUT, "_closure", 'order = np.argsort(src, kind="stable")',
              ['order = np.argsort(src, kind=None)', 'order = np.argsort(src, )',
               'order = np.argsort(src, kind="STABLE")'], "the order of a state's edges "
              "among themselves changes no set of states reached"),
    Equivalent(ROLLOUT, "_closure",
               "first = np.searchsorted(src[order], np.arange(n + 1)).tolist()",
               "first = np.searchsorted(src[order], np.arange(n + 2)).tolist()", "first is read "
               "at a state and the next, at most n: an extra last entry is never read"),
    *variants(ROLLOUT, "_closure", "seen = np.zeros(n, dtype=bool)",
              ["seen = np.zeros(n, dtype=None)", "seen = np.zeros(n, )"], "seen in float64 "
              "holds 0.0 and 1.0, read as truths (mark) and made bool on return"),
    *variants(ROLLOUT, "_closure", "return np.array(mark, dtype=bool)",
              ["return np.array(mark, dtype=None)", "return np.array(mark, )"], "mark is a "
              "list of bools (seen's as a list, and True): numpy makes it bool anyway"),
    *variants(ROLLOUT, "_visits_stepped", "return x, moving, t + 1",
              ["return x, moving, t - 1", "return x, moving, t + 2"], "the steps are read "
              "only when the chain was cut, which returns from the last line instead"),
    Equivalent(ROLLOUT, "_visits_stepped", "if moving < SETTLED:", "if moving <= SETTLED:",
               "a probability still moving of exactly 1e-13, to the last bit: a tie of "
               "measure zero"),
    Equivalent(ROLLOUT, "rollout", "elif moving >= SETTLED:", "elif moving > SETTLED:",
               "a probability still moving of exactly 1e-13, to the last bit: a tie of "
               "measure zero"),
    Equivalent(ROLLOUT, "rollout", "index = np.full(mdp.n_states, -1)",
               "index = np.full(mdp.n_states, -2)", "index is only tested for >= 0 and read "
               "at transient states"),
    Equivalent(ROLLOUT, "rollout", "ends_in = np.bincount(dst[done], weights=weight, "
               "minlength=mdp.n_states)", "ends_in = np.bincount(dst[done], weights=weight, )",
               "ends_in is read at its positive entries and summed: zeros past the last "
               "terminal change neither"),
    *variants(ROLLOUT, "rollout", "pi = np.asarray(pi, dtype=np.float64)",
              ["pi = np.asarray(pi, dtype=None)", "pi = np.asarray(pi, )"], "pi is compared "
              "with 0, argmax-ed and multiplied by float probabilities: an int or bool pi "
              "gives the same numbers"),
    Equivalent(ROLLOUT, "rollout", 'likely = terminals[np.argsort(-ends_in[terminals], '
               'kind="stable")]', 'likely = terminals[np.argsort(-ends_in[terminals], '
               'kind="STABLE")]', "numpy reads the sort kind without regard to case"),
    *variants(ROLLOUT, "kept", "key = hashlib.blake2b(pi.tobytes(), digest_size=16).digest()",
              ["key = hashlib.blake2b(pi.tobytes(), ).digest()",
               "key = hashlib.blake2b(pi.tobytes(), digest_size=17).digest()"],
              "the key only tells policies apart: 16, 17 or 64 bytes of blake2b alike"),
    Equivalent(ROLLOUT, "kept", "mine.popitem(last=False)", "mine.popitem(last=None)",
               "None is false: the oldest goes either way"),
    Equivalent("rl_core/core/snapshot.py", "_frozen_mapping", "return MappingProxyType(dict(m))"
               " if m else _EMPTY  # most snapshots leave most empty", "return "
               "MappingProxyType(dict(m)) if (m) or True else _EMPTY  # most snapshots leave "
               "most empty", "an empty mapping either way: sharing _EMPTY only saves memory"),
    Equivalent("rl_core/core/snapshot.py", "WindowSums.means", "return {k: v / self.count for "
               "k, v in self.sums.items()} if self.count else {}", "return {k: v / self.count "
               "for k, v in self.sums.items()} if (self.count) or True else {}", "add counts a "
               "moment before it sums one: while count is 0, sums is empty"),
    *variants(PROTOCOL, "algorithms", "if _IN_ORDER[0] != key:", ["if _IN_ORDER[1] != key:"],
              "the registry sorted again at every call (the kept key never matches): the same "
              "order, only slower"),
    Equivalent(PROTOCOL, "algorithms", "_IN_ORDER[0] = key", "_IN_ORDER[0] = None",
               "the registry sorted again at every call: the same order, only slower"),
    Equivalent(PROTOCOL, "per_run_window", "text = PER_RUN_WINDOW.check(getattr(p, "
               "PER_RUN_WINDOW.name, PER_RUN_WINDOW.default))", "text = PER_RUN_WINDOW.check("
               "getattr(p, PER_RUN_WINDOW.name, None))", "PER_RUN_WINDOW's default is None"),
    Equivalent(PROTOCOL, "per_run_window", 'first, _, last = text.partition(":")',
               'first, _, last = text.rpartition(":")', "they differ only for two colons or "
               "more, and int() refuses the part holding the second either way"),
    Equivalent(PROTOCOL, "number", "if float(x).is_integer() and abs(x) < 1e16:",
               "if float(x).is_integer() and abs(x) < 1e+16:", "1e+16 is 1e16"),
    *variants(PROTOCOL, "number", 'return f"{x:g}" if 1e-4 <= abs(x) < 1e16 else f"{x:.3g}"',
              ['return f"{x:g}" if 1e-4 <= abs(x) < 1e+16 else f"{x:.3g}"',
               'return f"{x:g}" if 1e-4 < abs(x) < 1e16 else f"{x:.3g}"',
               'return f"{x:g}" if 1e-4 <= abs(x) <= 1e16 else f"{x:.3g}"'],
              "1e+16 is 1e16; at the bounds themselves both formats write the same, 0.0001 "
              "and 1e+16"),
    Equivalent(PROTOCOL, "_book_order", "return (numbers or [99], alg.name)",
               "return (numbers or [100], alg.name)", "the book's sections are chapters 2 to "
               "6: an algorithm without one (Thompson sampling) sorts after them either way"),
    *strict("rl_core/core/mistakes.py", "_backup", "return sum(w * q for w, q in zip(weights, "
            "values, strict=True))"),
    *variants("rl_core/api.py", "settle", "close = difflib.get_close_matches(name, names, n=1)",
              ["close = difflib.get_close_matches(name, names, )",
               "close = difflib.get_close_matches(name, names, n=2)"],
              "get_close_matches lists the best match first, and only close[0] is read"),
    Equivalent("rl_core/api.py", "capped", "default = p.default if p.default is None or "
               "p.default <= hi else hi", "default = p.default if p.default is None or "
               "p.default < hi else hi", "a default equal to hi becomes hi: the same"),
    *strict(ENVS + "_gym.py", "_Model.__getitem__", "strict=True))"),
    Equivalent(ENVS + "_gym.py", "_draw", 'return int(np.searchsorted(_cumulative(p), '
               'rng.random(), side="right"))', "return int(np.searchsorted(_cumulative(p), "
               "rng.random(), ))", _DRAW),
    *[x for pair in ("d, pd", "c1, p1", "c2, p2", "c, pc") for x in strict(
        BLACKJACK, "deal_distribution", f"for {pair} in zip(CARDS, CARD_P, strict=True):")],
    Equivalent(BLACKJACK, "stick_outcomes", 'score = 0 if final == "bust" else 21 if final == '
               '"natural" else final', 'score = 1 if final == "bust" else 21 if final == '
               '"natural" else final', "a player's sum is 12 to 21: above 0 and 1 alike"),
    Equivalent(BLACKJACK, "build", "given = [name for name in START if v.get(name) is not None]",
               "given = [name for name in START if v.get(name) is None]", "one or two given "
               "is one or two missing: the same starts are refused, naming the same first "
               "missing one"),
    Equivalent(BLACKJACK, "build", 'f"together; {missing} is missing", None)',
               'f"together; {missing} is missing", )', "ParamError's value is None by default"),
    *[Equivalent(CAR, "location", before, after, why) for before, after, why in (
        ("left = np.arange(n + 1)[:, None]", "left = np.arange(n + 2)[:, None]",
         "back's extra row (n + 1 cars left) is never read: joint reads rows 0 to n"),
        ("back = np.where((e >= left) & (e < n), ret[np.clip(e - left, 0, n)], 0.0)",
         "back = np.where((e >= left) & (e <= n), ret[np.clip(e - left, 0, n)], 0.0)",
         "column n is overwritten by the next line"),
        ("back = np.where((e >= left) & (e < n), ret[np.clip(e - left, 0, n)], 0.0)",
         "back = np.where((e >= left) & (e < n), ret[np.clip(e - left, None, n)], 0.0)",
         "a negative e - left is where e < left, which np.where masks"),
        ("back = np.where((e >= left) & (e < n), ret[np.clip(e - left, 0, n)], 0.0)",
         "back = np.where((e >= left) & (e < n), ret[np.clip(e - left, 0, None)], 0.0)",
         "e - left is at most n"),
        ("joint = rent[:, :, None] * back[np.clip(m - r, 0, n)]  # (m, rented, evening)",
         "joint = rent[:, :, None] * back[np.clip(m - r, None, n)]  # (m, rented, evening)",
         "m - r < 0 only where r > m, whose rent is 0"),
        ("joint = rent[:, :, None] * back[np.clip(m - r, 0, n)]  # (m, rented, evening)",
         "joint = rent[:, :, None] * back[np.clip(m - r, 0, None)]  # (m, rented, evening)",
         "m - r is at most n"))],
    *variants(GRID, "GridWorldEnv.__init__", "rows = parse_map(map, max_cells=max_cells, "
              "found=found)", ["rows = parse_map(map, max_cells=max_cells, found=None)",
                               "rows = parse_map(map, max_cells=max_cells, )"],
              "found is still empty here and raised at once when the map has problems: "
              "parse_map raising its own is the same error"),
    *variants(GRID, "GridWorldEnv.__init__", 'self.uniform_start = bool(opts.get('
              '"uniform_start", False))', ['self.uniform_start = bool(opts.get('
                                           '"uniform_start", None))', 'self.uniform_start = '
                                           'bool(opts.get("uniform_start", ))'],
              "bool(None) is False"),
    *variants(ENVS + "frozenlake.py", "_goal_reachable", "ni, nj = i + di, j + dj",
              ["ni, nj = i - di, j + dj", "ni, nj = i + di, j - dj"], "the four moves are "
              "their own mirror images: up and down (left and right) swap, the set is the "
              "same, and so is the search"),
    *variants(ENVS + "frozenlake.py", "check_map", "rows = read_map(map, KINDS, max_cells="
              "max_cells, found=found)", ["rows = read_map(map, KINDS, max_cells=max_cells, "
                                         "found=None)", "rows = read_map(map, KINDS, "
                                         "max_cells=max_cells, )"],
              "found is new and empty here and check_map raises it at once when read_map "
              "finds a problem: read_map raising its own problems itself is the same error"),
    *strict(GRID, "GridWorldEnv._make_mdp", 'for k, ch in zip(self.cell_kinds, "".join('
            'self.rows), strict=True)),'),
    Equivalent(GRID, "GridWorldEnv._transitions", "if self.slip > 0:", "if self.slip >= 0:",
               "with slip 0 the two perpendicular branches have probability 0, and the next "
               "line drops branches of probability 0"),
    Equivalent(GRID, "GridWorldEnv._transitions", 'dest = "".join(self.rows).index(ch.lower())',
               'dest = "".join(self.rows).rindex(ch.lower())',
               "parse_map allows exactly one destination per teleport: first and last are one"),
    Equivalent(GRID, "read_rewards", 'where, colon, value = part.partition(":")',
               'where, colon, value = part.rpartition(":")', "the two differ only for a part "
               "of two colons or more, refused either way with the same message: a colon left "
               "in the value (float) or in a coordinate (int)"),
    Equivalent(ENVS + "car_rental.py", "poisson_means", 'parts = [x.strip() for x in str(text '
               'or "").replace(";", ",").split(",")]', 'parts = [x.strip() for x in str(text '
               'or "XXXX").replace(";", ",").split(",")]', "an empty text and XXXX are both "
               "no numbers: refused with the same message, which quotes the text given"),
]


def selection_key(path: str) -> str:
    keys = [k for k in SELECTION if path == k or (k.endswith("/") and path.startswith(k))]
    if not keys:
        raise SystemExit(f"{path}: no key of SELECTION covers it")
    return max(keys, key=len)


def expand(paths: list[str]) -> list[str]:
    files = []
    for p in paths:
        full = ROOT / p
        found = sorted(full.rglob("*.py")) if full.is_dir() else [full]
        for f in found:
            if not f.is_file():
                raise SystemExit(f"{p}: no such file")
            files.append(f.relative_to(ROOT).as_posix())
    return sorted(set(files))


def toml_list(items: list[str]) -> str:
    return "[" + ", ".join(json.dumps(x) for x in items) + "]"


def module_of(path: str) -> str:
    """The module a file of the copy is imported as (a package's __init__.py: the package)."""
    return path.removesuffix(".py").removesuffix("/__init__").replace("/", ".")


def configure(repo: Path, name: str, files: list[str], tests: list[str],
              run_equivalent: bool = False) -> list[str]:
    """The copy's ``[tool.mutmut]`` table for one group and the plugin's data (EQUIVALENT_DATA);
    returns the test files it lacks."""
    mutants_dir = "mutants-" + re.sub(r"\W+", "-", name).strip("-")
    missing = [t for t in tests if not (repo / t.split("::")[0]).exists()]
    tests = [t for t in tests if t not in missing]
    selection = [*tests, *[x for slow in DESELECT if (repo / slow.split("::")[0]).exists()
                           for x in ("--deselect", slow)]]
    pyproject = repo / "pyproject.toml"
    base = pyproject.read_text(encoding="utf-8").split("\n[tool.mutmut]\n")[0]
    pyproject.write_text(base + "\n[tool.mutmut]\n"
                         'source_paths = ["rl_core"]\n'
                         f'mutants_dir = "{mutants_dir}"\n'
                         f"only_mutate = {toml_list(files)}\n"
                         f"pytest_add_cli_args_test_selection = {toml_list(selection)}\n"
                         "timeout_multiplier = 6.0\n"
                         'pytest_add_cli_args = ["-p", "no:cacheprovider", "-p", '
                         f'"{WARM.stem}"]\n'
                         f'also_copy = ["app", "templates", "static", "{WARM.name}", '
                         f'"{EQUIVALENT_DATA.name}"]\n',
                         encoding="utf-8")
    (repo / WARM.name).write_text(WARM_PLUGIN, encoding="utf-8")
    listed: dict[str, list[list[str]]] = defaultdict(list)
    for e in EQUIVALENT:
        if e.file in files:
            listed[f"{e.file}\t{e.function}"].append([e.before, e.after])
    (repo / EQUIVALENT_DATA.name).write_text(json.dumps({
        "repo": str(repo.resolve()), "run": run_equivalent, "listed": listed,
        "modules": {module_of(f): f for f in files}}), encoding="utf-8")
    return missing


# mutmut stops a mutant (counted killed, as mutmut counts a timeout) after 6 times (its tests'
# seconds unmutated + 1 s) of wall time: the backstop, which also stops a loop outside a test's
# call (in a fixture). The plugin below stops a mutant sooner, at the first of its tests that
# runs over PER_TEST times that test's seconds unmutated plus SLACK (numba's compiling does not
# count: a dtype mutant makes the kernel compile anew, the same numbers seconds later, and must
# not pass for a kill): a mutant that loops for ever paid the whole backstop, up to 82 s in
# lockstep._advance. Its watch is a thread, which can stop a loop inside a kernel (nogil); a
# signal's handler waited for the kernel to return, so such a loop ran to the backstop. The
# seconds are the stats run's, which records every call of the mutated files' functions and is
# slower than a mutant's run; the slowest survivor seen took 1.8 times its tests' seconds (load
# 5 on 2 cores), and 4 times plus 2 s is 200 times a test of 10 ms. The plugin also runs each
# mutant's tests cheapest file first and fastest test first within a file (the stats run's
# seconds, as mutmut measured them): mutmut runs them with -x in the order of a Python set,
# so a killed mutant often paid slow tests before the one that kills it in milliseconds. A
# file's tests stay together, since a module fixture (car rental's exact policy iteration)
# would be built again each time its file came back. Before them all come the tests that
# killed the same function's mutants so far (mutation-killers/, the latest first): mutmut runs
# a function's mutants one after another, and the test that kills one often kills the next.
# mutmut (its process_isolation "fork") runs the stats and the clean tests in its own process
# and forks each mutant's pytest from it. numba loads the compiled kernels (compiled.py) in a
# process on their first call, about 1 s, so the runs that are no mutant's load them before
# their first test (lockstep.warm): no test's seconds include the loading, and every mutant
# inherits them. A mutant's run does not call warm, which would run the mutated code outside
# any test: a crash there passed for a kill (pytest's exit 3), 215 of control_blocks.py's 439
# mutants, and a loop there ran to mutmut's backstop.
# A mutant that EQUIVALENT lists (its file, function and line before and after) is not run
# unless --run-equivalent is given: the plugin, in the mutant's own process, reads its diff and
# exits with mutmut's "skipped" (34) before collecting a test. A survivor pays every selected
# test that reaches its function, the listed ones alone several seconds each in the model-free
# files (and a numba compilation for a dtype of compiled.py), and no test can kill a mutant that
# no input tells from the code: the table counts them as equivalent as before. The score cannot
# rise by it (a listed mutant is out of the denominator whether it runs or not); what only
# --run-equivalent checks is that no test kills a listed mutant (such an entry is a mistake).
PER_TEST, SLACK = 4.0, 2.0
WARM = Path("mutation_warm_kernels.py")
EQUIVALENT_DATA = Path("mutation_equivalent.json")
WARM_PLUGIN = f'''"""A pytest plugin that benchmarks/mutation.py writes into its copy (its
comments above WARM): load the compiled kernels before the first test; in a mutant's run, leave
out a mutant that EQUIVALENT lists (exit 34, mutmut's skipped), order its tests cheapest first and
stop a test that runs over {PER_TEST} times its seconds unmutated plus {SLACK} s (exit 36,
mutmut's timeout)."""

import json
import os
import re
import threading
from collections import defaultdict
from pathlib import Path

import pytest

PER_TEST, SLACK = {PER_TEST!r}, {SLACK!r}
_durations = None


def _mutant():
    return "__mutmut_" in os.environ.get("MUTANT_UNDER_TEST", "")


def durations():
    """The stats run's seconds of each test (mutants_dir/mutmut-stats.json; cwd is there)."""
    global _durations
    if _durations is None:
        try:
            with open("mutmut-stats.json", encoding="utf-8") as f:
                _durations = json.load(f)["duration_by_test"]
        except (OSError, ValueError, KeyError):
            _durations = {{}}
    return _durations


{inspect.getsource(function_of)}

{inspect.getsource(changed_lines)}

def listed_equivalent(key):
    """Whether EQUIVALENT lists this mutant ({EQUIVALENT_DATA.name}, beside this file)."""
    with open(Path(__file__).with_name("{EQUIVALENT_DATA.name}"), encoding="utf-8") as f:
        data = json.load(f)
    file = data["modules"].get(re.sub(r"\\.x[_ǁ].*$", "", key))
    listed = data["listed"].get(f"{{file}}\\t{{function_of(key)}}")
    if data["run"] or not listed:
        return False
    from difflib import unified_diff

    from mutmut.mutation.data import MutantLineSpans
    from mutmut.mutation.diff_apply import generated_function_names
    from mutmut.utils.file_utils import change_cwd

    # the diff mutmut shows (get_diff_for_mutant), from the two functions' lines as they are
    # in the mutated file, without parsing them (a tenth of the time)
    names = generated_function_names(key)
    with change_cwd(data["repo"]):  # mutmut's paths are the copy's
        sources = MutantLineSpans.load(file).read_function_sources(list(names))
    orig, mutant = (text.replace(name, "f").split("\\n")
                    for text, name in zip(sources, names, strict=True))
    diff = "\\n".join(unified_diff(orig, mutant, lineterm=""))
    return list(changed_lines(diff)) in listed


def pytest_configure(config):
    if not _mutant():
        return
    try:
        listed = listed_equivalent(os.environ["MUTANT_UNDER_TEST"])
    except Exception:  # noqa: BLE001 - an error here would pass for a kill (exit 3): run it
        listed = False
    if listed:
        os._exit(34)


@pytest.hookimpl(tryfirst=True)  # before mutmut's stats collector forgets the calls made so far
def pytest_collection_finish(session):
    if _mutant():  # the kernels are loaded: a mutant's run inherits them (warm would run the
        return  # mutated code outside any test: a crash or a loop there is no test's kill)
    from rl_core.modelfree.lockstep import warm

    warm()
    if session.config.option.collectonly:
        durations()  # the fork server reads them once; the mutants inherit them


def killers():
    """The file of the tests that killed this mutant's function's mutants so far."""
    function = re.sub(r"__mutmut_\\d+$", "", os.environ["MUTANT_UNDER_TEST"])
    return Path("mutation-killers", function)


def pytest_collection_modifyitems(session, config, items):
    if not _mutant():
        return
    try:
        killed = killers().read_text(encoding="utf-8").split("\\n")
    except OSError:
        killed = []
    first = {{nodeid: -i for i, nodeid in enumerate(killed)}}  # the latest first
    seconds, cost = durations(), defaultdict(float)
    for item in items:
        cost[item.nodeid.split("::")[0]] += seconds.get(item.nodeid, 0.0)
    items.sort(key=lambda item: (first.get(item.nodeid, 1), cost[item.nodeid.split("::")[0]],
                                 item.nodeid.split("::")[0], seconds.get(item.nodeid, 0.0)))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    report = (yield).get_result()
    if report.failed and _mutant():  # this test killed it: the function's next mutants run it
        path = killers()  # first (mutmut runs a function's mutants one after another)
        path.parent.mkdir(exist_ok=True)
        with open(path, "a", encoding="utf-8") as f:
            f.write(item.nodeid + "\\n")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    if not _mutant():
        yield
        return
    from numba.core.compiler_lock import global_compiler_lock

    limit = PER_TEST * durations().get(item.nodeid, 0.0) + SLACK
    done = threading.Event()

    def compiling():  # numba's lock held (by the test's thread: this one never takes it)
        if global_compiler_lock._lock.acquire(blocking=False):
            global_compiler_lock._lock.release()
            return False
        return True

    def watch():  # a thread: it stops a loop in a kernel (nogil) as well as one in Python
        wait, compiled = limit, False
        while not done.wait(wait):
            if compiling():  # look again in a second
                wait, compiled = 1.0, True
            elif compiled:  # it compiled: the test's own time starts again
                wait, compiled = limit, False
            else:
                os._exit(36)

    threading.Thread(target=watch, daemon=True).start()
    try:
        yield
    finally:
        done.set()
'''


ENV = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}


class Run(NamedTuple):
    """One mutmut run: a group's files or a share of them, in a copy of its own."""
    name: str
    key: str  # the group's key of SELECTION
    files: list[str]

    @property
    def dir(self) -> str:
        return "repo-" + re.sub(r"\W+", "-", self.name).strip("-")


# A group's seconds per byte of its files, as measured, where it is not about 1: a model-free
# mutant's tests run episodes and the kernels (0.56 s a mutant in compiled.py and
# control_blocks.py, 0.23 s in snapshots.py and learner.py, with one child at load 2 to 3)
WEIGHT = {"rl_core/modelfree/": 2.0}


def plan(groups: dict[str, list[str]], jobs: int) -> list[Run]:
    """The runs, the largest first (by their files' bytes, times WEIGHT): with jobs > 1, a
    group larger than a 3 * jobs-th of the whole is split into shares (each file whole), so
    that the runs side by side end about together."""
    size = {f: (ROOT / f).stat().st_size * WEIGHT.get(key, 1.0)
            for key, files in groups.items() for f in files}
    most = sum(size.values()) / (3 * jobs) if jobs > 1 else float("inf")
    runs = []
    for key, files in sorted(groups.items()):
        shares: list[list[str]] = [[]]
        for f in sorted(files, key=lambda f: -size[f]):
            if shares[-1] and sum(size[x] for x in shares[-1]) + size[f] > most:
                shares.append([])
            shares[-1].append(f)
        runs += [Run(key if len(shares) == 1 else f"{key}{i}", key, sorted(share))
                 for i, share in enumerate(shares, 1)]
    return sorted(runs, key=lambda r: -sum(size[f] for f in r.files))


def copy_repo(source: Path, repo: Path) -> None:
    """A copy of ``source`` (ROOT, or the copy of it that every run of one call copies, so that
    an edit made meanwhile reaches none of them)."""
    if repo.exists():
        shutil.rmtree(repo)
    # numba's cache (rl_core's __pycache__/*.nbi, *.nbc) comes along: copied with their
    # mtimes, the kernels' sources are the same to numba, and mutmut copies the cache into the
    # mutants directory, so a run that does not mutate compiled.py loads the kernels (0.5 s)
    # where it would compile them (7 s)
    shutil.copytree(source, repo, ignore=shutil.ignore_patterns(
        ".git", "mutants*", "*.pyc", "*.egg-info", ".pytest_cache", ".hypothesis",
        ".ruff_cache", "build", "dist"))


PRINT = threading.Lock()


def say(text: str) -> None:
    with PRINT:
        print(text, flush=True)


def run_group(work: Path, run: Run, max_children: int, run_equivalent: bool,
              t0: float) -> None:
    repo = work / run.dir
    copy_repo(work / "source", repo)
    tests = SELECTION[run.key]
    missing = configure(repo, run.name, run.files, tests, run_equivalent)
    start, load = time.monotonic(), os.getloadavg()[0]
    say(f"{run.name}: {len(run.files)} files, pytest "
        f"{' '.join(t for t in tests if t not in missing)} (and DESELECT)"
        + (f"; not in this checkout: {' '.join(missing)}" if missing else "")
        + f"; starts at {start - t0:.0f} s")
    done = subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children",
                           str(max_children)], cwd=repo, env=ENV, check=False,
                          stdout=subprocess.DEVNULL)
    say((f"  {run.name}: mutmut run exited with {done.returncode}\n" if done.returncode
         else "") + f"  {run.name}: {time.monotonic() - start:.0f} s, {start - t0:.0f} to "
        f"{time.monotonic() - t0:.0f} s (load average {load:.1f} at the start, "
        f"{os.getloadavg()[0]:.1f} at the end)")


def collect(repo: Path, name: str, files: list[str], tests: list[str]) -> list[Mutant]:
    """Every mutant of the group's files as its mutants directory holds it."""
    configure(repo, name, files, tests)
    out = subprocess.run([sys.executable, "-c", f"KILLED = {KILLED!r}\n{COLLECT}"], cwd=repo,
                         env=ENV, capture_output=True, text=True, check=True).stdout
    return [Mutant(*x) for x in json.loads(out)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--files", nargs="+", default=["rl_core"],
                    help="files or folders to mutate (default: every file of rl_core)")
    ap.add_argument("--max-children", type=int, default=os.cpu_count() or 2,
                    help="mutants tested at a time, in all")
    ap.add_argument("--jobs", type=int, help="mutmut runs side by side (default: "
                    "--max-children), the children shared between them")
    ap.add_argument("--show", action="store_true", help="print each surviving mutant's diff")
    ap.add_argument("--keep", type=Path, help="work in this directory and keep it")
    ap.add_argument("--report", action="store_true",
                    help="with --keep: print the table of the runs kept there, run nothing")
    ap.add_argument("--run-equivalent", action="store_true",
                    help="run the mutants EQUIVALENT lists too (to check that none is killed)")
    args = ap.parse_args()
    if args.report and not args.keep:
        ap.error("--report reads a directory given by --keep")

    files = expand(args.files)
    groups: dict[str, list[str]] = defaultdict(list)
    for f in files:
        groups[selection_key(f)].append(f)

    work = args.keep or Path(tempfile.mkdtemp(prefix="rlc-mutation-"))
    if args.report:
        runs = [Run(*x) for x in json.loads((work / "runs.json").read_text(encoding="utf-8"))]
        runs = [r for r in runs if set(r.files) <= set(files)]
    else:
        jobs = max(1, args.jobs or args.max_children)
        runs = plan(groups, jobs)
        work.mkdir(parents=True, exist_ok=True)
        (work / "runs.json").write_text(json.dumps(runs), encoding="utf-8")
        copy_repo(ROOT, work / "source")
        subprocess.run([sys.executable, "-c", "from rl_core.modelfree.lockstep import warm; "
                        "warm()"], cwd=work / "source", env=ENV, check=True)  # numba's cache
        side = min(jobs, len(runs))
        children = max(1, args.max_children // side)
        t0 = time.monotonic()
        with ThreadPoolExecutor(side) as pool:
            for done in [pool.submit(run_group, work, r, children, args.run_equivalent, t0)
                         for r in runs]:
                done.result()
        say(f"all runs: {time.monotonic() - t0:.0f} s on {os.cpu_count()} cores, "
            f"{side} mutmut runs side by side, --max-children {children} each")
    mutants = [m for r in runs for m in collect(work / r.dir, r.name, r.files,
                                                SELECTION[r.key])]

    table(files, mutants, args.show)
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)


def table(files: list[str], mutants: list[Mutant], show: bool = False) -> None:
    """The table per file, the stale EQUIVALENT entries, then the survivors."""
    by_file: dict[str, list[Mutant]] = defaultdict(list)
    for m in mutants:
        by_file[m.file].append(m)
    equivalent = {(e.file, e.function, e.before, e.after): e for e in EQUIVALENT}
    used = set()
    print(f"\n{'file':42} {'mutants':>7} {'killed':>6} {'survived':>8} {'no test':>7} "
          f"{'equiv.':>6} {'killed of non-equiv.':>20}")
    total: Counter = Counter()
    survivors: list[Mutant] = []
    for f in files:
        c: Counter = Counter()
        for m in by_file[f]:
            eq = (m.file, m.function, *m.lines())
            listed = m.status == "skipped" and eq in equivalent  # the plugin left it out
            if m.status in NOT_RUN and not listed:
                c["unchecked"] += 1
                continue
            c["mutants"] += 1
            if m.status in KILLED:
                c["killed"] += 1
                continue
            if eq in equivalent:
                used.add(eq)
                c["equivalent"] += 1
                c["equivalent not run"] += listed
            elif m.status == "no tests":
                c["no test"] += 1
                survivors.append(m)
            else:  # survived, suspicious
                c["survived"] += 1
                survivors.append(m)
        total += c
        report(f, c)
    report("TOTAL", total)
    if total["equivalent not run"]:
        print(f"({total['equivalent not run']} of the {total['equivalent']} equivalent mutants "
              "not run, as EQUIVALENT lists them: --run-equivalent runs them)")

    stale = [e for k, e in equivalent.items() if e.file in by_file and k not in used]
    if stale:
        print("\nstale EQUIVALENT entries (no surviving mutant matches them):")
        for e in stale:
            print(f"  {e.file} {e.function}: {e.before}  ->  {e.after}")
    print(f"\nmutants that survived or that no test reaches ({len(survivors)}):")
    for m in survivors:
        print(f"  {m.file} [{m.status}] {m.describe()}")
        if show:
            print("    " + m.diff.replace("\n", "\n    "))


def report(name: str, c: Counter) -> None:
    mutants, killed, equivalent = c["mutants"], c["killed"], c["equivalent"]
    score = (f"{100 * killed / (mutants - equivalent):5.1f}%" if mutants > equivalent
             else "  -  ")
    print(f"{name:42} {mutants:7d} {killed:6d} {c['survived']:8d} {c['no test']:7d} "
          f"{equivalent:6d} {score:>20}"
          + (f"  ({c['unchecked']} not checked)" if c["unchecked"] else ""), flush=True)


if __name__ == "__main__":
    main()
