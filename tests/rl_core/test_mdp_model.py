"""rl_core.core.mdp exactly: the model's checks and what it derives (expected rewards, terminal
and absorbing states, policies, names, the dense transition matrix, the description a page
draws), the conversions from and to Gymnasium's ``P``, and the samplers replayed from the
same uniforms (a step drawn from the wrong row or outcome, a start state never drawn, noise on
a pair without any, episodes cut a step late all show as a different number).
"""

from __future__ import annotations

import bisect

import gymnasium as gym
import numpy as np
import pytest

from rl_core.core.mdp import (
    Block,
    Sampler,
    TabularMDP,
    _cumulative,
    from_gymnasium,
    from_model,
    to_model,
)
from rl_core.core.view import GOAL, START, CellKind


def arrays(n=2, a=2, k=2):
    """A valid (S, A, K) model: slot 0 to state 0 with p 0.25, slot 1 to the last state."""
    ns = np.zeros((n, a, k), dtype=int)
    ns[..., 1] = n - 1
    prob = np.zeros((n, a, k))
    prob[..., 0], prob[..., 1] = 0.25, 0.75
    return dict(next_state=ns, prob=prob, reward=np.ones((n, a, k)),
                terminated=np.zeros((n, a, k), bool), start=np.eye(n)[0],
                action_labels=tuple("ab"[:a]))


def changed(**changes):
    out = arrays()
    out.update(changes)
    return out


def bad(what, **changes):
    out = changed(**changes)
    with pytest.raises(ValueError) as e:
        TabularMDP(**out)
    assert str(e.value) == what
    return e


def test_a_model_that_is_not_one_says_exactly_what_is_wrong():
    """Kills: a check skipped or loosened, an error naming another index or value."""
    a = arrays()
    bad("next_state, prob, reward and terminated must share one shape (S, A, K); got "
        "(2, 2, 2), (2, 2, 2), (2, 2, 3), (2, 2, 2)", reward=np.ones((2, 2, 3)))
    bad("next_state, prob, reward and terminated must share one shape (S, A, K); got "
        "(2, 2), (2, 2), (2, 2), (2, 2)", next_state=a["next_state"][..., 0],
        prob=a["prob"][..., 0] * 0 + 1, reward=a["reward"][..., 0],
        terminated=a["terminated"][..., 0])
    bad("start must have shape (2,), got (3,)", start=np.ones(3) / 3)
    bad("1 action labels for 2 actions", action_labels=("a",))
    ns = a["next_state"].copy()
    ns[1, 0, 1] = 2
    bad("next state 2 out of range 0..1 at (s=1, a=0, k=1)", next_state=ns)
    ns[1, 0, 1], ns[0, 1, 0] = 1, -1
    bad("next state -1 out of range 0..1 at (s=0, a=1, k=0)", next_state=ns)
    p = a["prob"].copy()
    p[1, 1] = [-0.5, 1.5]
    bad("negative probability -0.5 at (s=1, a=1, k=0)", prob=p)
    r = a["reward"].copy()
    r[0, 1, 1] = np.inf
    bad("non-finite reward at (s=0, a=1, k=1)", reward=r)
    p = a["prob"].copy()
    p[1, 0, 0] = 0.25 + 2e-9
    bad(f"probabilities of (s=1, a=0) sum to {p[1, 0].sum()!r}, not 1", prob=p)
    p[1, 0, 0] = 0.25 + 5e-10  # within round-off: accepted
    TabularMDP(**changed(prob=p))
    with pytest.raises(ValueError, match="^start distribution must be non-negative and sum"):
        TabularMDP(**changed(start=np.array([1.5, -0.5])))
    with pytest.raises(ValueError, match="^start distribution"):
        TabularMDP(**changed(start=np.array([0.5, 0.4])))
    TabularMDP(**changed(start=np.array([0.5, 0.5 + 5e-10])))
    bad("grid shape (1, 3) does not hold 2 states", shape=(1, 3))
    bad("1 cell kinds for 2 states", cell_kinds=("start",), declared_kinds=(START,))
    bad("cell kinds ['goal', 'wall'] are not declared (declared_kinds)",
        cell_kinds=("wall", "goal"), declared_kinds=(START,))
    bad("allowed must have shape (2, 2), got (2,)", allowed=np.ones(2, bool))
    for sd in (np.ones(2), -np.ones((2, 2)), np.full((2, 2), np.nan)):
        bad("reward_sd must be non-negative, shape (2, 2)", reward_sd=sd)
    pi_bad = "initial_policy must be (S, A) probabilities on allowed actions"
    bad(pi_bad, initial_policy=np.ones(2))
    bad(pi_bad, initial_policy=np.array([[0.5, 0.5], [0.0, 1.0]]),
        allowed=np.array([[True, True], [True, False]]))
    bad(pi_bad, initial_policy=np.array([[0.5, 0.6], [0.0, 1.0]]))
    ok = TabularMDP(**changed(initial_policy=np.array([[0.5, 0.5], [0.0, 1.0]]),
                              reward_sd=np.zeros((2, 2))))
    assert ok.initial_policy.tolist() == [[0.5, 0.5], [0.0, 1.0]]
    assert not ok.initial_policy.flags.writeable and not ok.reward_sd.flags.writeable


def test_a_model_given_as_lists_of_ints_is_stored_in_its_types():
    """Kills: an array kept in the type it was given (terminated as 0/1 ints, whose ~ is -1 or
    -2, probabilities as ints)."""
    mdp = TabularMDP([[[1, 0]], [[1, 1]]], [[[1, 0]], [[1, 0]]], [[[2, 0]], [[0, 0]]],
                     [[[1, 0]], [[1, 1]]], [1, 0], ("go",))
    assert (mdp.next_state.dtype, mdp.prob.dtype, mdp.reward.dtype, mdp.terminated.dtype,
            mdp.start.dtype) == (np.int64, np.float64, np.float64, bool, np.float64)
    assert mdp.terminal.tolist() == [False, True] and mdp.absorbing.tolist() == [False, True]
    assert mdp.expected_reward.tolist() == [[2.0], [0.0]]


def test_what_a_model_derives_expected_rewards_terminals_and_absorbing_states():
    """Kills: a terminal inferred from a self-loop or from an outcome of probability 0, an
    absorbing state with a reward or a live outcome, the expected reward over another axis."""
    # 0: a wall (terminated self-loops, reward 0); 1 -> 2 terminated (2 is terminal); 2 -> 2
    # terminated with reward 1 (not absorbing); 3 -> 0 terminated with probability 0 and
    # reward 5 (0 is not terminal by it), else 3 -> 1 live.
    ns = np.array([[[0, 0]], [[2, 1]], [[2, 2]], [[0, 1]]])
    prob = np.array([[[1.0, 0.0]], [[0.5, 0.5]], [[1.0, 0.0]], [[0.0, 1.0]]])
    reward = np.array([[[0.0, 0.0]], [[2.0, -1.0]], [[1.0, 0.0]], [[5.0, 3.0]]])
    term = np.array([[[True, True]], [[True, False]], [[True, True]], [[True, False]]])
    mdp = TabularMDP(ns, prob, reward, term, np.eye(4)[3], ("go",))
    assert mdp.expected_reward.tolist() == [[0.0], [0.5], [1.0], [3.0]]
    assert mdp.terminal.tolist() == [False, False, True, False]
    assert mdp.absorbing.tolist() == [True, False, False, False]
    assert (mdp.n_states, mdp.n_actions, mdp.n_outcomes) == (4, 1, 2)
    for name in ("next_state", "prob", "reward", "terminated", "start", "allowed",
                 "expected_reward", "terminal", "absorbing"):
        assert not getattr(mdp, name).flags.writeable, name
    assert mdp.allowed.tolist() == [[True]] * 4 and mdp.next_state.dtype == np.int64


def test_policies_names_and_labels():
    """Kills: the random policy over disallowed actions, a named policy missing or listed
    twice, a state named by its row where it has a label, (row, col) swapped."""
    allowed = np.array([[True, False], [True, True]])
    mdp = TabularMDP(**changed(allowed=allowed, policies={
        "stick": np.array([[1.0, 0.0], [0.0, 1.0]]), "random": np.ones((2, 2))}))
    assert mdp.policy("random").tolist() == [[1.0, 0.0], [0.5, 0.5]]
    assert mdp.policy("stick").tolist() == [[1.0, 0.0], [0.0, 1.0]]
    ints = TabularMDP(**changed(policies={"stick": np.array([[1, 0], [0, 1]])}))
    assert ints.policy("stick").dtype == np.float64  # probabilities, whatever was given
    assert mdp.policy_names == ("random", "stick")
    with pytest.raises(KeyError):
        mdp.policy("hit")
    grid = TabularMDP(**{**arrays(n=6), "start": np.eye(6)[0]}, shape=(2, 3))
    assert [grid.state_name(s) for s in (0, 2, 4)] == ["(0, 0)", "(0, 2)", "(1, 1)"]
    assert [grid.state_label(s) for s in (0, 2, 4)] == [[0, 0], [0, 2], [1, 1]]
    labelled = TabularMDP(**arrays(), state_labels=((12, 1), "end"), shape=(1, 2))
    assert labelled.state_name(0) == "(12, 1)" and labelled.state_label(0) == (12, 1)
    assert labelled.state_name(1) == "end" and labelled.state_label(1) == "end"
    plain = TabularMDP(**arrays())
    assert plain.state_name(1) == "1" and plain.state_label(1) == 1


def test_the_transition_matrix_is_gamma_p_pi_without_terminated_transitions():
    """Kills: a terminated transition kept in gamma P_pi, duplicate outcomes not added up,
    gamma or pi left out, r_pi of another policy."""
    ns = np.array([[[1, 1, 0]], [[0, 1, 1]]])
    prob = np.array([[[0.25, 0.25, 0.5]], [[0.5, 0.25, 0.25]]])
    reward = np.array([[[1.0, 2.0, 4.0]], [[0.0, 8.0, 0.0]]])
    term = np.array([[[False, False, True]], [[False, True, False]]])
    mdp = TabularMDP(ns, prob, reward, term, np.eye(2)[0], ("go",))
    gp, r_pi = mdp.transition_matrix(np.ones((2, 1)), 0.5)
    assert gp.tolist() == [[0.0, 0.25], [0.25, 0.125]]
    assert r_pi.tolist() == [0.25 + 0.5 + 2.0, 2.0]
    two = TabularMDP(np.concatenate([ns, ns[:, :, ::-1]], axis=1),
                     np.concatenate([prob, prob], axis=1), np.concatenate([reward, reward], 1),
                     np.concatenate([term, term], 1), np.eye(2)[0], ("x", "y"))
    gp, r_pi = two.transition_matrix(np.array([[0.0, 1.0], [1.0, 0.0]]), 1.0)
    assert gp.tolist() == [[0.25, 0.25], [0.5, 0.25]]  # y: the next states reversed
    assert r_pi.tolist() == [2.75, 2.0]


def test_a_model_describes_what_a_page_draws():
    """Kills: a field of the description from another attribute, the allowed mask sent when
    every action is allowed (or not sent when some are not), the start or the terminal
    states' indices wrong, a view kind's options or layout lost."""
    kinds = (START, GOAL, CellKind("ice", "F"))
    ns = np.array([[[1], [0]], [[1], [1]]])
    mdp = TabularMDP(ns, np.ones((2, 2, 1)), np.zeros((2, 2, 1)),
                     np.array([[[True], [False]], [[True], [True]]]), np.array([0.5, 0.5]),
                     ("l", "r"), name="tiny", shape=(1, 2), cell_kinds=("start", "goal"),
                     declared_kinds=kinds, cell_letters=("S", "G"), column_labels=("0", "1"),
                     allowed=np.array([[True, True], [False, True]]), view="grid",
                     view_options={"wide": True, "column_title": "wind"})
    d = mdp.describe()
    assert d == {
        "view": "grid", "view_options": {"wide": True, "column_title": "wind"},
        "layout": {"wide": True, "shape": [1, 2], "fit": True},
        "states": [[0, 0], [0, 1]], "actions": ["l", "r"], "allowed": [[1, 1], [0, 1]],
        "absorbing": [1], "name": "tiny", "n_states": 2, "n_actions": 2, "shape": [1, 2],
        "action_labels": ["l", "r"], "cell_kinds": ["start", "goal"], "state_labels": None,
        "cell_letters": ["S", "G"], "column_labels": ["0", "1"], "terminal": [1],
        "start": [0, 1], "kinds": [START.describe(), GOAL.describe()],
        "cell_marks": ["S", "G"]}
    assert all(type(x) is int for row in d["allowed"] for x in row)  # JSON's 1, not 1.0
    wide = TabularMDP(**arrays(), view="line", view_options={"wide": True}).describe()
    assert wide["layout"] == {"wide": True, "shape": None, "fit": False}
    line = TabularMDP(**arrays(), view="line", state_labels=("low", "high")).describe()
    assert line["view"] == "line" and line["allowed"] is None and line["shape"] is None
    assert line["layout"] == {"wide": False, "shape": None, "fit": False}
    assert line["state_labels"] == ["low", "high"] and line["states"] == ["low", "high"]
    assert line["cell_kinds"] is line["cell_letters"] is line["column_labels"] is None
    assert "kinds" not in line and line["start"] == [0] and line["terminal"] == []


def test_a_gymnasium_model_converts_in_order_with_its_padding_and_back():
    """Kills: outcomes reordered or duplicates merged, padding that is not a zero-probability
    self-loop, a model with a missing state, a wrong number of actions or an empty outcome
    list accepted, to_model keeping the padding."""
    model = {0: {0: [(0.5, 1, 1.0, False), (0.5, 1, 2.0, True)], 1: [(1.0, 0, 0.0, False)]},
             1: {0: [(1.0, 1, 0.0, True)], 1: [(0.2, 0, 3.0, False), (0.3, 0, 3.0, False),
                                               (0.5, 1, -1.0, True)]}}
    mdp = from_model(model, start=[1.0, 0.0], action_labels=("x", "y"), name="m")
    assert mdp.n_outcomes == 3 and mdp.name == "m" and mdp.action_labels == ("x", "y")
    assert mdp.next_state[0, 1].tolist() == [0, 0, 0] and mdp.prob[0, 1].tolist() == [1, 0, 0]
    assert mdp.next_state[1, 0].tolist() == [1, 1, 1] and mdp.terminated[1, 0].tolist() == [
        True, False, False]
    assert mdp.reward[0, 0].tolist() == [1.0, 2.0, 0.0]
    assert to_model(mdp) == model
    for broken, message in (
            ({}, "the model has no states"),
            ({0: model[0], 2: model[1]}, "the model has no entry for state 1"),
            ({0: model[0], 1: {0: model[1][0]}}, "state 1 has 1 actions, expected 2"),
            ({0: model[0], 1: {0: [], 1: model[1][1]}}, "(s=1, a=0) has no outcomes")):
        with pytest.raises(ValueError) as e:
            from_model(broken, start=[1.0, 0.0], action_labels=("x", "y"))
        assert str(e.value) == message


class Toy(gym.Env):
    """A model-carrying env without a spec (made directly), or without P or a start."""

    def __init__(self, model=True, start=True, labels=None):
        self.action_space = gym.spaces.Discrete(2)
        self.observation_space = gym.spaces.Discrete(1)
        if model:
            self.P = {0: {0: [(1.0, 0, 1.0, True)], 1: [(1.0, 0, 0.0, True)]}}
        if start:
            self.initial_state_distrib = np.array([1.0])
        if labels:
            self.action_labels = labels


def test_from_gymnasium_reads_p_its_start_labels_and_name():
    """Kills: an env without P or a start accepted, labels not the env's own or the indices,
    the name not the spec's id or the class's."""
    mdp = from_gymnasium(Toy())
    assert mdp.name == "Toy" and mdp.action_labels == ("0", "1") and mdp.start.tolist() == [1]
    assert from_gymnasium(Toy(labels=("go", "stay"))).action_labels == ("go", "stay")
    assert from_gymnasium(Toy(labels=("go", "stay")), action_labels=("a", "b"),
                          name="n").action_labels == ("a", "b")
    assert from_gymnasium(gym.make("FrozenLake-v1")).name == "FrozenLake-v1"
    assert from_gymnasium(Toy(), shape=(1, 1)).shape == (1, 1)  # the rest goes to the model
    with pytest.raises(ValueError, match="^Toy has no model P"):
        from_gymnasium(Toy(model=False))
    with pytest.raises(ValueError, match="^Toy has no initial_state_distrib$"):
        from_gymnasium(Toy(start=False))


def sampler_model(noise=False) -> TabularMDP:
    """Three states: 0 -> (0.2: 1 with reward 1, 0.3: 2 terminated with 2, 0.5: 0 with 3) on
    action 0, 0 -> 2 surely on action 1; 1 and 2 loop; starts 0.25, 0.75 at 1, 2."""
    ns = np.array([[[1, 2, 0], [2, 0, 0]], [[1, 0, 0], [1, 0, 0]], [[2, 0, 0], [2, 0, 0]]])
    prob = np.array([[[0.2, 0.3, 0.5], [0.0, 1.0, 0.0]], [[1, 0, 0], [1, 0, 0]],
                     [[1, 0, 0], [1, 0, 0]]], dtype=float)
    reward = np.array([[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], [[0.0] * 3] * 2, [[0.0] * 3] * 2])
    term = np.zeros((3, 2, 3), bool)
    term[0, 0, 1] = True
    sd = np.array([[0.5, 0.0], [0.0, 2.0], [0.0, 0.0]]) if noise else None
    return TabularMDP(ns, prob, reward, term, np.array([0.0, 0.25, 0.75]), ("a", "b"),
                      reward_sd=sd)


def test_a_sampler_step_is_the_outcome_its_uniform_falls_in():
    """Kills: the outcome read from another row (s, a), the cumulative probability off by one
    outcome, a single-outcome row that draws, outcomes of probability 0 drawn, a start state
    from the wrong place in the start distribution, integers off by one."""
    mdp = sampler_model()
    sampler = Sampler(mdp, np.random.default_rng(3))
    u = iter(np.random.default_rng(3).random(Sampler.BLOCK).tolist())
    outcomes = [(1, 1.0, False), (2, 2.0, True), (0, 3.0, False)]
    for _ in range(300):
        want = outcomes[bisect.bisect_right([0.2, 0.5], next(u))]
        assert sampler.step(0, 0) == want
        assert sampler.step(0, 1) == (0, 5.0, False)  # one outcome: no draw
        assert sampler.step(1, 1) == (1, 0.0, False)
        assert sampler.reset() == (1 if next(u) < 0.25 else 2)
        assert sampler.integers(3) == min(int(next(u) * 3), 2)
    three = TabularMDP(**{**arrays(n=3), "start": np.array([0.2, 0.3, 0.5])})
    starts = Sampler(three, np.random.default_rng(8))
    u = np.random.default_rng(8).random(200).tolist()
    assert [starts.reset() for _ in range(200)] == [bisect.bisect_right([0.2, 0.5], x)
                                                    for x in u]
    sure = Sampler(TabularMDP(**arrays()), np.random.default_rng(0))
    assert sure.reset() == 0 and sure.uniform() == np.random.default_rng(0).random()


def test_a_sampler_draws_across_blocks_of_uniforms():
    """Kills: a block of uniforms repeated or skipped when the next is drawn."""
    sampler = Sampler(sampler_model(), np.random.default_rng(9))
    want = np.random.default_rng(9).random(2 * Sampler.BLOCK + 5).tolist()
    assert [sampler.uniform() for _ in range(len(want))] == want


def test_sampled_rewards_have_the_noise_of_their_pair_only():
    """Kills: noise of another pair, noise drawn on a pair without any (shifting every later
    draw), the normal's draws from the uniforms' stream."""
    mdp = sampler_model(noise=True)
    sampler = Sampler(mdp, np.random.default_rng(4))
    gen = np.random.default_rng(4)
    u = iter(gen.random(Sampler.BLOCK).tolist())
    z = iter(gen.standard_normal(Sampler.BLOCK).tolist())
    outcomes = [(1, 1.0, False), (2, 2.0, True), (0, 3.0, False)]
    for _ in range(200):
        s_next, r, t = outcomes[bisect.bisect_right([0.2, 0.5], next(u))]
        assert sampler.step(0, 0) == (s_next, r + 0.5 * next(z), t)
        assert sampler.step(0, 1) == (0, 5.0, False)  # sd 0: exactly its reward, no draw
        assert sampler.step(1, 1) == (1, 2.0 * next(z), False)
    quiet = Sampler(TabularMDP(**changed(reward_sd=np.zeros((2, 2)))), np.random.default_rng(0))
    assert quiet.step(0, 0) in ((0, 1.0, False), (1, 1.0, False))


def reference_block(mdp, pi, n, limit, rng):
    """``n`` episodes drawn as Sampler._block documents, one by one with bisect."""
    def index(p, u):  # the entries whose cumulative probability is <= u; never a zero one
        cum = np.cumsum(p).tolist()
        last = max(i for i, x in enumerate(p) if x > 0)
        return min(bisect.bisect_right(cum, u), last)

    starts = rng.random(n)
    s = [index(mdp.start, x) for x in starts]
    episodes = [[] for _ in range(n)]
    ends, done = list(s), [False] * n
    alive = list(range(n))
    sd = mdp.reward_sd
    for _ in range(limit):
        if not alive:
            break
        u = rng.random((2, len(alive)))
        z = rng.standard_normal(len(alive)) if sd is not None and sd.any() else None
        still = []
        for i, e in enumerate(alive):
            s0 = s[e]
            a = index(pi[s0], u[0, i])
            j = index(mdp.prob[s0, a], u[1, i])
            r = float(mdp.reward[s0, a, j]) + (0.0 if z is None else sd[s0, a] * z[i])
            episodes[e].append((s0, a, r))
            s[e] = ends[e] = int(mdp.next_state[s0, a, j])
            if mdp.terminated[s0, a, j]:
                done[e] = True
            else:
                still.append(e)
        alive = still
    return [(steps, end, d) for steps, end, d in zip(episodes, ends, done, strict=True)]


@pytest.mark.parametrize("noise", [False, True, "zero"])
def test_blocks_are_episodes_drawn_from_the_start_the_policy_and_the_model(noise):
    """Kills: an action drawn from another state's policy, an outcome from another action's
    row, the start drawn from the policy, the noise of another pair, an episode that goes on
    after its end or is cut a step late, blocks that do not grow 1, 2, 4, ..."""
    mdp = sampler_model(noise)
    if noise == "zero":  # an sd of 0 everywhere: no noise drawn at all
        mdp = TabularMDP(mdp.next_state, mdp.prob, mdp.reward, mdp.terminated, mdp.start,
                         mdp.action_labels, reward_sd=np.zeros((3, 2)))
    pi = np.array([[0.7, 0.3], [0.5, 0.5], [0.0, 1.0]])
    gen = np.random.default_rng(6)
    blocks = Sampler(mdp, np.random.default_rng(6)).blocks(pi, 4)
    for size in (1, 2, 4, 8, 16):
        block = next(blocks)
        want = reference_block(mdp, pi, size, 4, gen)
        got = block.episodes()
        assert block.n == size and len(got) == size
        for (steps, end, done), (w_steps, w_end, w_done) in zip(got, want, strict=True):
            assert (end, done) == (w_end, w_done)
            assert [(s, a) for s, a, _ in steps] == [(s, a) for s, a, _ in w_steps]
            np.testing.assert_allclose([r for *_, r in steps], [r for *_, r in w_steps],
                                       rtol=0, atol=1e-12)
        assert block.lengths.tolist() == [len(w) for w, _, _ in want]
        assert block.end.dtype == np.int64 and block.done.dtype == bool
        assert block.steps == sum(len(w) for w, _, _ in want)
    ints = Sampler(mdp, np.random.default_rng(1)).blocks(np.array([[1, 0], [1, 0], [0, 1]]), 4)
    assert all(a == (s == 2) for steps, _, _ in next(ints).episodes() for s, a, _ in steps)
    eps = Sampler(mdp, np.random.default_rng(6)).episodes(pi, 4)
    first = [next(eps) for _ in range(3)]
    blocks = Sampler(mdp, np.random.default_rng(6)).blocks(pi, 4)
    assert first == next(blocks).episodes() + next(blocks).episodes()


def test_blocks_stop_growing_at_200000_steps_or_4096_episodes():
    """Kills: the growth rule's bounds changed (blocks of long episodes growing past 200,000
    steps, or past 4096 episodes). Episodes that never end, cut at 49 steps: a block of 2048
    has 100,352 steps, whose double passes 200,000; at 48 steps it has 98,304 and grows once
    more, to 4096 episodes, and no further."""
    loop = TabularMDP(np.zeros((1, 1, 1), int), np.ones((1, 1, 1)), np.zeros((1, 1, 1)),
                      np.zeros((1, 1, 1), bool), np.ones(1), ("stay",))
    # 49 steps: 2048 x 49 x 2 > 200,000; 40: 2048 x 40 x 2 <= 200,000 < 2048 x 40 x 3, so
    # 4096, and 4096 x 40 x 2 > 200,000; 24: 4096 x 24 x 2 <= 200,000, stopped by 4096 alone.
    for limit, last in ((49, 2048), (40, 4096), (24, 4096)):
        blocks = Sampler(loop, np.random.default_rng(0)).blocks(np.ones((1, 1)), limit)
        sizes = [next(blocks).n for _ in range(14)]
        doubled = [2 ** i for i in range(14) if 2 ** i <= last]
        assert sizes == doubled + [last] * (14 - len(doubled)), (limit, sizes)


def test_a_block_flattens_in_time_order_and_takes_episodes_back():
    """Kills: the steps of a block out of time order, episodes' steps mixed up, an empty
    block's arrays not empty."""
    episodes = [([(0, 1, 0.5), (2, 0, -1.0)], 3, True), ([(1, 1, 2.0)], 1, False),
                ([(4, 0, 0.0), (5, 1, 1.0), (6, 0, 7.0)], 0, True)]
    block = Block.of(episodes)
    who, t, s, a, r = block.flat()
    assert who.tolist() == [0, 1, 2, 0, 2, 2] and t.tolist() == [0, 0, 0, 1, 1, 2]
    assert s.tolist() == [0, 1, 4, 2, 5, 6] and a.tolist() == [1, 1, 0, 0, 1, 0]
    assert r.tolist() == [0.5, 2.0, 0.0, -1.0, 1.0, 7.0]
    assert block.episodes() == episodes and block.lengths.tolist() == [2, 1, 3]
    assert block.steps == 6 and block.end.tolist() == [3, 1, 0]
    assert block.done.tolist() == [True, False, True]
    whole = Block.of([([(0, 1, 2)], 5, True)])  # a reward given as an int is a float
    assert whole.flat()[4].dtype == np.float64 and whole.end.dtype == np.int64
    none = Block.of([])
    assert none.n == 0 and none.steps == 0 and none.episodes() == []
    empty = Block.of([([], 2, False)])
    assert [x.tolist() for x in empty.flat()] == [[], [], [], [], []]
    assert [x.dtype for x in empty.flat()[:4]] == [np.int64] * 4
    assert empty.episodes() == [([], 2, False)] and empty.steps == 0


def test_the_cumulative_probabilities_end_at_infinity_from_the_last_positive_entry():
    """Kills: the infinity placed one entry early or late, from the first positive entry."""
    cum = _cumulative(np.array([[0.25, 0.0, 0.75, 0.0], [0.0, 1.0, 0.0, 0.0]]))
    assert cum.tolist() == [[0.25, 0.25, np.inf, np.inf], [0.0, np.inf, np.inf, np.inf]]
    assert _cumulative(np.array([0.5, 0.5])).tolist() == [0.5, np.inf]
