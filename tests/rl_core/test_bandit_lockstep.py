"""rl_core.bandits against a run-by-run reference written from the book's box.

The lockstep code advances every run with a handful of numpy operations; the reference here
takes the same draws (the generators the module documents: problems ``[seed, 0]``, noise
``[seed, 1]``, an agent's choices ``[seed, 2, i]``, the tasks ``[seed, 3]``) and plays each run
on its own with Python lists, as a student would write the box: the greedy arm the j-th of the
m tied best ones (j = floor(m w)), a random arm with probability epsilon, sample averages or a
constant step size, the soft-max drawn by its inverse CDF. Every number must agree exactly
(the same floating-point operations in the same order), so a tie broken towards the first
arm, a reward read from the wrong run or arm, or a step size off by one pull shows at once.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from rl_core import bandits
from rl_core.algorithms.epsilon_greedy import EpsilonGreedy
from rl_core.algorithms.gradient_bandit import GradientBandit
from rl_core.bandits import Testbed as Bandit  # not "Test...": pytest would collect it
from rl_core.core.protocol import ParamError, algorithms, options

ALGORITHMS = algorithms()


def params(method: str, **given) -> SimpleNamespace:
    alg = ALGORITHMS[method]
    return options(alg.params + (alg.runs,), **given)


def true_values(testbed: Bandit, runs: int, seed: int) -> tuple[np.ndarray, np.random.Generator]:
    """q* as [task][arm][run] lists drawn as the module documents, and the problems'
    generator (the non-stationary walk draws from it after every step)."""
    problems = np.random.default_rng([seed, 0])
    c, k = testbed.contexts, testbed.k
    if testbed.values is not None:
        q = np.array([[[testbed.values[i][a]] * runs for a in range(k)] for i in range(c)])
    elif testbed.kind == "bernoulli":
        q = problems.random((runs, c, k))
        q = np.array([[[q[j, i, a] for j in range(runs)] for a in range(k)] for i in range(c)])
    elif testbed.kind == "nonstationary":
        q = np.full((c, k, runs), float(testbed.mean))
    else:
        q = problems.normal(testbed.mean, 1.0, (runs, c, k) if c > 1 else (runs, k))
        q = q.reshape(runs, c, k)
        q = np.array([[[q[j, i, a] for j in range(runs)] for a in range(k)] for i in range(c)])
    return q, problems


def reference(testbed: Bandit, method: str, p: SimpleNamespace, runs: int, seed: int) -> list:
    """Per step: (arms, rewards, hits) of every run, each run played on its own."""
    k, c = testbed.k, testbed.contexts
    q_star, problems = true_values(testbed, runs, seed)
    noise = np.random.default_rng([seed, 1])
    tasks = np.random.default_rng([seed, 3])
    gen = np.random.default_rng([seed, 2, 0])
    per_task = c > 1 and testbed.show_context
    keep = c if per_task else 1
    q = [[[float(p.q0 if method == "epsilon_greedy" else 0.0)] * k for _ in range(runs)]
         for _ in range(keep)]
    n = [[[0] * k for _ in range(runs)] for _ in range(keep)]
    h = [[[0.0] * k for _ in range(runs)] for _ in range(keep)]
    r_bar = [[0.0] * runs for _ in range(keep)]
    pulls = [[0] * runs for _ in range(keep)]
    out = []
    for _ in range(testbed.steps):
        u = noise.random(runs) if testbed.kind == "bernoulli" else noise.standard_normal(runs)
        task = tasks.integers(0, c, runs) if c > 1 else np.zeros(runs, dtype=int)
        if method == "epsilon_greedy":
            w = gen.random(runs)
            explore, arm = gen.random((2, runs))
        else:
            v = gen.random(runs)
        arms, rewards, hits = [], [], []
        for j in range(runs):
            i = int(task[j])
            mine = i if per_task else 0
            if method == "epsilon_greedy":
                qj = q[mine][j]
                best = [a for a in range(k) if qj[a] == max(qj)]
                a = best[min(int(w[j] * len(best)), len(best) - 1)]
                if explore[j] < p.epsilon:
                    a = int(arm[j] * k)
            else:
                hj = h[mine][j]
                z = [math.exp(x - max(hj)) for x in hj]
                s = sum(z)
                cumulative, a = 0.0, 0
                for x in z[:-1]:  # the arms whose cumulative weight is below v s
                    cumulative += x
                    a += cumulative < v[j] * s
            q_a = float(q_star[i][a][j])
            r = float(u[j] < q_a) if testbed.kind == "bernoulli" else q_a + u[j]
            top = max(float(q_star[i][b][j]) for b in range(k))
            arms.append(a), rewards.append(r), hits.append(float(q_a == top))
            n[mine][j][a] += 1
            if method == "epsilon_greedy":
                step = 1.0 / n[mine][j][a] if p.alpha is None else p.alpha
                q[mine][j][a] += step * (r - q[mine][j][a])
            else:
                pulls[mine][j] += 1
                if p.baseline:
                    r_bar[mine][j] += (r - r_bar[mine][j]) / pulls[mine][j]
                g = p.alpha * (r - r_bar[mine][j])
                pi = [x / s for x in z]
                h[mine][j] = [x - g * pi_b for x, pi_b in zip(hj, pi, strict=True)]
                h[mine][j][a] += g
        out.append((arms, rewards, hits, q_star[:, :, 0].copy()))
        if testbed.kind == "nonstationary":
            q_star = q_star + problems.normal(0.0, testbed.walk_sd, q_star.shape)
    return out


def mean_se(x: list[float]) -> tuple[float, float]:
    m = sum(x) / len(x)
    if len(x) < 2:
        return m, 0.0
    return m, math.sqrt(sum((y - m) ** 2 for y in x) / (len(x) - 1) / len(x))


CASES = [
    ("epsilon_greedy", Bandit(k=4, steps=40), {"epsilon": 0.2}),
    ("epsilon_greedy", Bandit(k=3, steps=30, mean=1.0), {"epsilon": 0.0, "q0": 5.0}),
    ("epsilon_greedy", Bandit(kind="bernoulli", k=3, steps=40), {"epsilon": 0.1}),
    ("epsilon_greedy", Bandit(kind="nonstationary", k=3, steps=40, walk_sd=0.5),
     {"epsilon": 0.1, "alpha": 0.3}),
    ("epsilon_greedy", Bandit(kind="bernoulli", k=2, steps=40, contexts=2,
                              values=((0.1, 0.2), (0.9, 0.8))), {"epsilon": 0.1}),
    ("epsilon_greedy", Bandit(k=3, steps=30, contexts=3), {"epsilon": 0.1}),
    ("epsilon_greedy", Bandit(k=3, steps=30, contexts=2, show_context=False), {"epsilon": 0.1}),
    ("gradient_bandit", Bandit(k=4, steps=40, mean=2.0), {"alpha": 0.4}),
    ("gradient_bandit", Bandit(k=3, steps=30), {"alpha": 0.4, "baseline": False}),
    ("gradient_bandit", Bandit(k=3, steps=30, contexts=2), {"alpha": 0.4}),
]
CLASSES = {"epsilon_greedy": EpsilonGreedy, "gradient_bandit": GradientBandit}


@pytest.mark.parametrize("method, testbed, given", CASES)
def test_every_run_is_the_box_played_alone(method, testbed, given):
    """Kills: ties broken to the first arm or off by one, the reward of another run, arm or
    task, the noise or the problems from the wrong generator, a step size 1/(N+1), the walk
    or the optimal arm frozen, estimates shared between tasks, the soft-max drawn from the
    wrong cumulative weight, a curve's mean or standard error wrong."""
    runs, seed = 7, 11
    p = params(method, runs=runs, **given)
    want = reference(testbed, method, p, runs, seed)
    cls = CLASSES[method]
    steps = list(bandits.experiment(testbed, [lambda n, k, gen: cls(p, n, k, gen)], runs, seed))
    assert [s.t for s in steps] == list(range(1, testbed.steps + 1))
    for step, (arms, rewards, hits, q_run0) in zip(steps, want, strict=True):
        me = step.agents[0]
        assert step.per_run[0]["average_reward"].tolist() == rewards
        assert step.per_run[0]["optimal_action"].tolist() == hits
        mean, se = mean_se(rewards)
        assert me["average_reward"] == pytest.approx(mean, abs=1e-12)
        assert me["average_reward_se"] == pytest.approx(se, abs=1e-12)
        mean, se = mean_se(hits)
        assert me["optimal_action"] == pytest.approx(mean, abs=1e-12)
        assert me["optimal_action_se"] == pytest.approx(se, abs=1e-12)
        assert (me["action"], me["reward"]) == (arms[0], rewards[0])
        shown = np.asarray(q_run0)
        assert step.q_star.tolist() == (shown[0] if testbed.contexts == 1 else shown).tolist()
    # Not a test that cannot fail: runs differ, some tie, some explore.
    assert len({tuple(a) for a, *_ in want}) > 1


def test_a_tie_goes_to_the_jth_best_arm_where_j_is_floor_m_w():
    """Kills: the j-th tied arm counted from the last, j = floor(m w) rounded up or capped at
    m - 2, the uniform of another run. Three runs with ties at different places, checked
    against the uniform each run drew."""
    agent = EpsilonGreedy(params("epsilon_greedy", epsilon=0.0), 3, 5, np.random.default_rng(4))
    agent.q[:] = np.array([[0, 1, 0, 1, 1], [2, 2, 0, 0, 2], [0, 0, 0, 0, 0]], float).T
    w = np.random.default_rng(4).random(3)
    a = agent.argmax(agent.q)
    ties = [[1, 3, 4], [0, 1, 4], [0, 1, 2, 3, 4]]
    assert a.tolist() == [t[int(x * len(t))] for t, x in zip(ties, w, strict=True)]
    # No tie: the best arm, and the uniform is drawn all the same.
    agent.q[:] = np.array([[0, 3, 1, 2, 0]] * 3, float).T
    assert agent.argmax(agent.q).tolist() == [1, 1, 1]
    assert agent.rng.random() == np.random.default_rng(4).random(7)[6]


def test_a_drawn_arm_follows_its_weight_including_the_last():
    """Kills: the cumulative weight off by one arm, an arm of weight 0 drawn, the last arm
    never drawn, the uniform not scaled by the total. Weights (1, 0, 3) and (0, 2, 2), u just
    either side of the arms' edges (exactly on an edge is a draw of probability 0)."""
    agent = EpsilonGreedy(params("epsilon_greedy"), 5, 3, np.random.default_rng(0))
    agent.uniform = lambda rows=None: np.array([0.2499, 0.2501, 0.0001, 0.4999, 0.9999])
    weights = np.array([[1.0, 0.0, 3.0], [1.0, 0.0, 3.0], [0.0, 2.0, 2.0], [0.0, 2.0, 2.0],
                        [0.0, 2.0, 2.0]]).T
    # u total = 0.9996 (arm 0), 1.0004 (past the empty arm 1: arm 2), 0.0004 (past the empty
    # arm 0), 1.9996 (arm 1), 3.9996 (arm 2).
    assert agent.draw(weights, weights.sum(axis=0)).tolist() == [0, 2, 1, 1, 2]
    # The scratch arrays are kept: a second draw reads the new weights, (3, 0, 1) and (2, 2, 0):
    # arm 0 up to 3, then 2; the empty arm 2 of the last three never.
    weights = weights[::-1].copy()
    assert agent.draw(weights, weights.sum(axis=0)).tolist() == [0, 0, 0, 0, 1]


class Clock(bandits.ArmAgent):
    """An agent that pulls arm 0 and notes the step it is asked about."""

    def __init__(self, *args):
        super().__init__(*args)
        self.seen = []

    def act(self, t: int) -> np.ndarray:
        self.seen.append(t)
        return np.zeros(self.runs, dtype=np.intp)

    def learn(self, a: np.ndarray, r: np.ndarray) -> None:
        self.count(a)


@pytest.mark.parametrize("contexts", [1, 2])
def test_an_agent_is_asked_for_its_arm_at_each_step_t(contexts):
    """Kills: the step number not passed on (to the agent, or through a task's estimates)."""
    made = []

    def make(cols, k, gen, copies):
        made.append(Clock(SimpleNamespace(), cols, k, gen, copies))
        return made[-1]

    list(bandits.lockstep(Bandit(k=2, steps=5, contexts=contexts), [make], 3, 0))
    assert made[0].seen == [1, 2, 3, 4, 5]


def test_a_step_is_one_over_the_new_count_or_alpha():
    """Kills: N(A) counted after the step, the step 1/N(A) for another arm or run, alpha
    ignored. Q(A) <- Q(A) + step [R - Q(A)] on run 0's arm 2 and run 1's arm 0."""
    agent = EpsilonGreedy(params("epsilon_greedy"), 2, 3, np.random.default_rng(0))
    agent.learn(np.array([2, 0]), np.array([4.0, -2.0]))
    agent.learn(np.array([2, 0]), np.array([1.0, 2.0]))
    assert agent.q.tolist() == [[0.0, 0.0], [0.0, 0.0], [2.5, 0.0]]
    assert agent.n.tolist() == [[0, 2], [0, 0], [2, 0]]
    assert agent.n_a.tolist() == [2, 2]
    fixed = EpsilonGreedy(params("epsilon_greedy", alpha=0.25), 2, 3, np.random.default_rng(0))
    fixed.learn(np.array([1, 1]), np.array([4.0, 8.0]))
    fixed.learn(np.array([1, 1]), np.array([4.0, 8.0]))
    assert fixed.q[1].tolist() == [1.0 + 0.25 * 3.0, 2.0 + 0.25 * 6.0]
    assert fixed.arms() == {"Q": [0.0, 1.75, 0.0], "N": [0.0, 2.0, 0.0]}


def test_a_method_without_q0_starts_its_estimates_at_zero():
    """Kills: Q1 of a method that declares no q0 (Thompson's posterior means) not 0."""
    from rl_core.algorithms.thompson import Thompson

    agent = Thompson(params("thompson"), 2, 3, np.random.default_rng(0))
    assert agent.arms()["Q"] == [0.0, 0.0, 0.0] and agent.q.tolist() == [[0.0, 0.0]] * 3


def test_mean_and_standard_error_over_runs():
    """Kills: the variance over n for n - 1, the square root of the variance, one run's SE."""
    x = np.array([1.0, 2.0, 4.0, 9.0])
    mean, se = bandits.mean_se(x)
    assert mean == 4.0 and se == pytest.approx(np.std(x, ddof=1) / 2.0, rel=1e-14)
    assert bandits.mean_se(np.array([3.0])) == (3.0, 0.0)
    assert bandits.mean_se(np.array([1.0, 3.0])) == (2.0, 1.0)  # two runs have an SE
    assert bandits.mean_se(np.array([2.0, 2.0, 2.0])) == (2.0, 0.0)


def test_a_testbed_describes_its_arms_and_tasks():
    """Kills: a view kind with the wrong name, arms labelled from 0, k or steps misreported,
    a contextual testbed drawn as one bandit."""
    one = Bandit(kind="bernoulli", k=3, steps=7).describe()
    assert one == {"view": "arms", "view_options": {"k": 3}, "name": "testbed:bernoulli",
                   "testbed": "bernoulli", "k": 3, "steps": 7, "states": None,
                   "actions": ["1", "2", "3"],
                   "layout": {"wide": False, "shape": None, "fit": False}}
    several = Bandit(k=2, steps=5, contexts=3, show_context=False).describe()
    assert several == {**one, "view": "contexts", "name": "testbed:gaussian",
                       "testbed": "gaussian", "k": 2, "steps": 5, "actions": ["1", "2"],
                       "contexts": 3, "show_context": False,
                       "view_options": {"k": 2, "contexts": 3}}
    assert Bandit(k=2, contexts=2).describe()["view"] == "contexts"  # two tasks are several
    gen = np.random.default_rng(0)
    assert Bandit(k=3).true_values(gen, 5).shape == (3, 5)  # one task: (k, runs)
    assert Bandit(k=3, contexts=2).true_values(gen, 5).shape == (2, 3, 5)
    fixed = Bandit(k=2, values=((0, 1),)).true_values(gen, 3)  # values given as ints
    assert fixed.dtype == np.float64 and fixed.tolist() == [[[0.0] * 3, [1.0] * 3]]
    assert Bandit().reward_sd == 1.0 and Bandit(kind="nonstationary").reward_sd == 1.0
    assert Bandit(kind="bernoulli").reward_sd is None


def test_the_budget_is_runs_times_steps_up_to_the_limit():
    """Kills: > for >=, the message or the value of another parameter."""
    limits = SimpleNamespace(max_runs_x_steps=600)
    bandits.check_budget({"runs": 6}, Bandit(steps=100), limits)  # exactly the limit
    bandits.check_budget({"runs": 10**6}, None, limits)  # no testbed yet: nothing to check
    with pytest.raises(ParamError) as e:
        bandits.check_budget({"runs": 7}, Bandit(steps=100), limits)
    assert (e.value.param, e.value.value) == ("steps", 100)
    assert str(e.value) == ("runs x steps = 700 is over the limit of 600 "
                            "(RLC_MAX_RUNS_X_STEPS)")


def run_of(cls, testbed, p, seed):
    """The registry's run of ``cls``, made here (``bandit_run`` is what makes it)."""
    return list(bandits.bandit_run(cls)(testbed, p, seed))


def test_a_runs_snapshots_are_the_experiments_steps():
    """Kills: a snapshot's metrics, arms, note, status or outcome off by one step or taken
    from another field, the standard errors shown for one run, the reward sd of a Bernoulli
    arm, the context of a contextual step missing."""
    testbed, runs, seed = Bandit(k=3, steps=6), 5, 2
    p = params("epsilon_greedy", runs=runs, epsilon=0.3)
    snaps = run_of(EpsilonGreedy, testbed, p, seed)
    steps = list(bandits.experiment(testbed, [lambda n, k, g: EpsilonGreedy(p, n, k, g)],
                                    runs, seed))
    assert len(snaps) == 6
    for snap, step in zip(snaps, steps, strict=True):
        me = step.agents[0]
        last = step.t == 6
        assert (snap.kind, snap.iteration, snap.step) == ("step", step.t, step.t)
        assert snap.status == ("budget_exhausted" if last else None)
        assert dict(snap.results) == ({"outcome": "finished: 6 steps"} if last else {})
        assert dict(snap.metrics) == {k: me[k] for k in (
            "average_reward", "average_reward_se", "optimal_action", "optimal_action_se")}
        assert set(snap.arms) == {"q_star", "action", "reward", "label", "Q", "N", "reward_sd"}
        assert snap.arms["q_star"] == step.q_star.tolist()
        assert (snap.arms["action"], snap.arms["reward"]) == (me["action"], me["reward"])
        assert snap.arms["label"] == "ε = 0.3" and snap.arms["reward_sd"] == 1.0
        assert snap.note == (f"Step {step.t}: average reward "  # edges: U+2212 minus
                             f"{me['average_reward']:.3f}".replace("-", "\u2212") + ", "
                             f"optimal action {100 * me['optimal_action']:.0f}% (ε = 0.3)")
    assert snaps[-1].arms["N"] == np.bincount([s.arms["action"] for s in snaps],
                                              minlength=3).tolist()
    one = run_of(EpsilonGreedy, Bandit(kind="bernoulli", k=3, steps=6), params(
        "epsilon_greedy", runs=1), seed)
    assert set(one[0].metrics) == {"average_reward", "optimal_action"}
    assert "reward_sd" not in one[0].arms and "context" not in one[0].arms
    tasks = run_of(EpsilonGreedy, Bandit(k=2, steps=6, contexts=3), params(
        "epsilon_greedy", runs=4), seed)
    assert [s.arms["context"] for s in tasks] == [
        int(c) for c in np.random.default_rng([seed, 3]).integers(0, 3, (6, 4))[:, 0]]
    assert len(tasks[-1].arms["tasks"]) == 3
    assert sum(sum(t["N"]) for t in tasks[-1].arms["tasks"]) == 6


def test_a_runs_window_means_are_each_runs_mean_over_the_window():
    """Kills: the window's ends off by one, the window ignored, per-run means over the whole
    run, a sweep of a parameter the method cannot take side by side not run alone."""
    testbed, runs, seed = Bandit(k=3, steps=12), 4, 5
    p = params("gradient_bandit", runs=runs)
    p.per_run_window = "3:8"
    p.per_value = ("baseline", (True, False))  # not one of the method's columns: a plain run
    snaps = run_of(GradientBandit, testbed, p, seed)
    want = reference(testbed, "gradient_bandit", p, runs, seed)
    assert len(snaps) == 12 and "per_value" not in snaps[-1].results
    per_run = snaps[-1].results["per_run"]
    for key, i in (("average_reward", 1), ("optimal_action", 2)):
        window = np.array([w[i] for w in want[2:8]])
        np.testing.assert_allclose(per_run[key], window.mean(axis=0), rtol=1e-13)
    assert all("per_run" not in s.results for s in snaps[:-1])
    q = params("epsilon_greedy", runs=runs)
    q.per_value = ("epsilon", (0.0, 0.5))  # no window: a plain run as well
    assert "per_value" not in run_of(EpsilonGreedy, testbed, q, seed)[-1].results


def test_a_study_says_where_it_is_and_ends_once():
    """Kills: the study's notes, outcome, status or step counts wrong, an empty window's
    means, the values of one group told as another's."""
    testbed = Bandit(k=3, steps=4)
    p = params("epsilon_greedy", runs=3)
    p.per_run_window, p.per_value = "5:", ("epsilon", (0.0, 0.25, 0.5))
    snaps = run_of(EpsilonGreedy, testbed, p, 1)  # the window starts after the last step
    # the first value alone (its point at once), then the others side by side (compute)
    assert [(s.kind, s.iteration, s.step) for s in snaps] == [("step", t, t) for t in
                                                              range(1, 5)] * 2
    assert [s.note for s in snaps] == [f"Step {t} at epsilon = 0" for t in range(1, 5)] + [
        f"Step {t} at epsilon = 0.25, 0.5" for t in range(1, 5)]
    assert [s.status for s in snaps] == [None] * 7 + ["budget_exhausted"]
    assert all(dict(s.results) == {} for i, s in enumerate(snaps[:-1]) if i != 3)
    assert dict(snaps[3].results) == {"per_value": [{}]}  # the values finished so far
    assert dict(snaps[-1].results) == {"outcome": "finished: 4 steps at each of 3 values",
                                       "per_value": [{}, {}, {}]}


def test_a_study_in_groups_tells_each_group_its_values(monkeypatch):
    """Kills: the group's note or final status given before the last group ends."""
    monkeypatch.setattr(bandits, "STUDY_BLOCK", 2 * 3 * 3)  # two values of 3 runs x 3 arms
    p = params("epsilon_greedy", runs=3)
    p.per_run_window, p.per_value = "1:2", ("epsilon", (0.0, 0.25, 0.5, 0.75))
    snaps = run_of(EpsilonGreedy, Bandit(k=3, steps=2), p, 1)
    # the first value alone (compute's first_alone), then groups of two
    assert [s.note for s in snaps] == ["Step 1 at epsilon = 0", "Step 2 at epsilon = 0",
                                       "Step 1 at epsilon = 0.25, 0.5",
                                       "Step 2 at epsilon = 0.25, 0.5",
                                       "Step 1 at epsilon = 0.75", "Step 2 at epsilon = 0.75"]
    assert [s.status for s in snaps] == [None] * 5 + ["budget_exhausted"]
    assert [len(s.results.get("per_value", ())) for s in snaps] == [0, 1, 0, 3, 0, 4]
    assert "outcome" not in snaps[3].results and "outcome" in snaps[-1].results
    monkeypatch.setattr(bandits, "STUDY_BLOCK", 1)  # less than one value's: one at a time
    p.per_value = ("epsilon", (0.0, 0.25))
    snaps = run_of(EpsilonGreedy, Bandit(k=3, steps=1), p, 1)
    assert [s.note for s in snaps] == ["Step 1 at epsilon = 0", "Step 1 at epsilon = 0.25"]


# -- the gradient bandit's soft-max (rl_core/algorithms/gradient_bandit.py) ----------------

def softmax(h: np.ndarray) -> np.ndarray:
    """S&B eq. 2.11 per run (column), each shifted by its own best preference, a preference
    600 or more below it counted as 600 below (its probability is under 1e-260 either way)."""
    z = np.maximum(h - h.max(axis=0), -600.0)
    return np.exp(z) / np.exp(z).sum(axis=0)


def test_the_gradient_bandit_s_policy_is_each_run_s_own_soft_max():
    """Run 0 has two arms 700 below its best (counted 600 below), run 1's preferences all sit
    near -700 (shifted by its own best, not by run 0's), run 2's worst arm is 600.5 below:
    the policy is each column's soft-max, number for number, and every draw of run 0 takes
    its best arm."""
    agent = GradientBandit(params("gradient_bandit", alpha=0.1), 3, 3,
                           np.random.default_rng(0))
    for h in (np.array([[0.0, -700.0, -1.0], [-700.0, -699.0, 0.0], [-700.0, -700.5, -600.5]]),
              np.array([[0.0, 0.0, 0.0], [-600.5, 1.0, 2.0], [-50.0, -1.0, 5.0]])):
        agent.h = h.copy()
        arms = [agent.act(1)[0] for _ in range(20)]
        assert np.array_equal(agent.z / agent.s, softmax(h))
        assert arms == [0] * 20


def test_the_gradient_bandit_shows_run_0_s_soft_max_however_large_its_preferences():
    agent = GradientBandit(params("gradient_bandit", alpha=0.1), 2, 3, np.random.default_rng(0))
    agent.h = np.array([[400.0, 0.0], [399.0, 0.0], [-5.0, 0.0]])
    pi = np.array(agent.arms()["pi"])
    assert np.allclose(pi, softmax(agent.h)[:, 0], rtol=1e-12, atol=0)
    assert agent.arms()["H"] == [400.0, 399.0, -5.0]


@pytest.mark.parametrize("method, name, values", [
    ("gradient_bandit", "alpha", [0.1, 0.4, 1.0]), ("epsilon_greedy", "epsilon", [0.0, 0.1, 0.5])])
def test_values_side_by_side_are_each_value_s_own_runs(method, name, values):
    """A study's values as copies of one agent (the same problems, noise and draws per copy;
    the first value alone, the other two side by side): each value's runs are exactly those
    of its own run with that seed."""
    alg = ALGORITHMS[method]
    testbed = Bandit(k=4, steps=30)
    p = params(method, runs=3, per_run_window="1:30")
    p.per_value = (name, values)
    last = list(alg.run(testbed, p, 7))[-1]
    for value, got in zip(values, last.results["per_value"], strict=True):
        one = params(method, runs=3, per_run_window="1:30", **{name: value})
        want = list(alg.run(testbed, one, 7))[-1].results["per_run"]
        for key in want:
            assert np.array_equal(got[key], want[key]), (value, key)
