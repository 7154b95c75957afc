"""The small environments' models written out by hand (the book's examples at their smallest
sizes), their registry builds and errors, and the Gymnasium env over a model (TabularEnv): its
steps and resets replayed from its own np_random, its info, its P and its render.
"""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest

import rl_core  # noqa: F401 - registers the ids
from rl_core.bandits import Testbed as Bandit  # not "Test...": pytest would collect it
from rl_core.core.mdp import _cumulative, to_model
from rl_core.core.protocol import Limits, ParamError, environments
from rl_core.envs.gambler import gambler
from rl_core.envs.maximization_bias import maximization_bias
from rl_core.envs.one_state import one_state
from rl_core.envs.randomwalk import random_walk

ENVS = environments()


def build(name, **given):
    env = ENVS[name]
    values = {p.name: p.default for p in env.params}
    values.update(given, seed=given.get("seed", 0))
    return env.build(values, Limits())


def test_the_gamblers_model_at_goal_4():
    """Kills: a stake the capital does not allow, a win or loss moved by the wrong stake, the
    reward on reaching 0 or the goal from outside, termination at the wrong capitals, the
    start not at half the goal."""
    mdp = gambler(0.4, 4)
    stay = {1: [[(0.4, 1, 0.0, False), (0.6, 1, 0.0, False)]],
            3: [[(0.4, 3, 0.0, False), (0.6, 3, 0.0, False)]]}
    assert to_model(mdp) == {
        0: {0: [(0.4, 0, 0.0, True), (0.6, 0, 0.0, True)], 1: [(0.4, 0, 0.0, True),
                                                               (0.6, 0, 0.0, True)]},
        1: {0: [(0.4, 2, 0.0, False), (0.6, 0, 0.0, True)], 1: stay[1][0]},
        2: {0: [(0.4, 3, 0.0, False), (0.6, 1, 0.0, False)],
            1: [(0.4, 4, 1.0, True), (0.6, 0, 0.0, True)]},
        3: {0: [(0.4, 4, 1.0, True), (0.6, 2, 0.0, False)], 1: stay[3][0]},
        4: {0: [(0.4, 4, 0.0, True), (0.6, 4, 0.0, True)], 1: [(0.4, 4, 0.0, True),
                                                               (0.6, 4, 0.0, True)]},
    }
    assert mdp.allowed.tolist() == [[True, False], [True, False], [True, True],
                                    [True, False], [True, False]]
    assert mdp.start.tolist() == [0, 0, 1, 0, 0] and mdp.action_labels == ("1", "2")
    assert mdp.name == "gambler:4" and mdp.state_labels == (0, 1, 2, 3, 4)
    assert mdp.view == "line" and mdp.view_options["x_title"] == "capital"
    assert mdp.absorbing.tolist() == [True, False, False, False, True]
    assert gambler(0.5, 5).start.tolist() == [0, 0, 1, 0, 0, 0]  # half of 5, rounded down
    assert gambler(1.0, 2).prob[1, 0].tolist() == [1.0, 0.0]
    for p_h, goal, message in ((0.4, 1, "goal must be at least 2 (a capital strictly between 0 "
                                         "and the goal to bet from), got 1"),
                               (1.5, 4, "p_h is a probability, got 1.5"),
                               (-0.1, 4, "p_h is a probability, got -0.1")):
        with pytest.raises(ValueError) as e:
            gambler(p_h, goal)
        assert str(e.value) == message
    assert build("gambler", p_h=0.25, goal=6).name == "gambler:6"
    assert build("gambler", p_h=0.25, goal=6).prob[3, 2, 0] == 0.25


def test_the_random_walks_model_of_three_states():
    """Kills: the +1 at the left end, an end not terminated, the start off the middle, the
    ends' kinds swapped, an even walk accepted."""
    mdp = random_walk(3)
    assert to_model(mdp) == {
        0: {0: [(1.0, 0, 0.0, True)]},
        1: {0: [(0.5, 0, 0.0, True), (0.5, 2, 0.0, False)]},
        2: {0: [(0.5, 1, 0.0, False), (0.5, 3, 0.0, False)]},
        3: {0: [(0.5, 2, 0.0, False), (0.5, 4, 1.0, True)]},
        4: {0: [(1.0, 4, 0.0, True)]}}
    assert mdp.start.tolist() == [0, 0, 1, 0, 0] and mdp.action_labels == ("walk",)
    assert mdp.cell_kinds == ("terminal", "empty", "start", "empty", "goal")
    assert mdp.cell_letters == ("0", "A", "B", "C", "1")
    assert mdp.state_labels == ("left end", "A", "B", "C", "right end")
    assert mdp.shape == (1, 5) and mdp.name == "randomwalk"
    assert random_walk(1).cell_kinds == ("terminal", "start", "goal")
    assert random_walk(27).cell_letters[-3:] == ("Z", "27", "1")
    for n in (0, 4):
        with pytest.raises(ValueError, match=f"^n_states must be odd .* got {n}$"):
            random_walk(n)
    with pytest.raises(ParamError) as e:
        build("randomwalk", n_states=4)
    assert (e.value.param, e.value.value) == ("n_states", 4)
    assert build("randomwalk", n_states=7).n_states == 9


def test_the_one_state_model_of_example_5_5():
    """Kills: left's loop or its +1 with the wrong probability, the target policy wrong."""
    mdp = one_state()
    assert to_model(mdp) == {0: {0: [(0.9, 0, 0.0, False), (0.1, 1, 1.0, True)],
                                 1: [(1.0, 1, 0.0, True)]},
                             1: {0: [(1.0, 1, 0.0, True)], 1: [(1.0, 1, 0.0, True)]}}
    assert mdp.policy("left").tolist() == [[1.0, 0.0], [0.5, 0.5]]
    assert mdp.state_labels == ("s", "terminal") and mdp.cell_letters == ("s", "T")
    assert build("one_state").n_states == 2 and ENVS["one_state"].defaults == {"policy": "left"}


def test_the_maximization_bias_model_of_example_6_7():
    """Kills: B's mean reward or noise on the wrong actions, A's actions swapped, the masks of
    A and B wrong, the curve's reference not epsilon / 2, the view's rows wrong."""
    mdp = maximization_bias(3, -0.25)
    model = to_model(mdp)
    assert model[2] == {0: [(1.0, 1, 0.0, False)], 1: [(1.0, 3, 0.0, True)],
                        2: [(1.0, 2, 0.0, False)]}
    assert model[1] == {a: [(1.0, 0, -0.25, True)] for a in range(3)}
    assert model[0] == {a: [(1.0, 0, 0.0, True)] for a in range(3)}
    assert model[3] == {a: [(1.0, 3, 0.0, True)] for a in range(3)}
    assert mdp.allowed.tolist() == [[True, False, False], [True, True, True],
                                    [True, True, False], [True, False, False]]
    assert mdp.reward_sd.tolist() == [[0, 0, 0], [1, 1, 1], [0, 0, 0], [0, 0, 0]]
    assert mdp.action_labels == ("left", "right", "b3") and mdp.start.tolist() == [0, 0, 1, 0]
    assert mdp.indicators == {"left_from_a": (2, 0)}
    (curve,) = mdp.curves
    assert (curve.name, curve.x, curve.percent, curve.reference) == (
        "left_from_a", "episode", True, 0.05)
    rows = mdp.view_options["rows"]
    assert rows[0] == {"state": 2, "title": "state A", "actions": [0, 1],
                       "labels": ["left", "right"], "reference": [-0.25, 0.0]}
    assert rows[1] == {"state": 1, "title": "state B: rewards ~ N(-0.25, 1)",
                       "actions": [0, 1, 2], "labels": ["b1", "b2", "b3"],
                       "reference": [-0.25] * 3}
    one = maximization_bias(1)
    assert one.n_actions == 2 and one.allowed[1].tolist() == [True, False]
    assert one.reward_sd[1].tolist() == [1.0, 0.0] and one.reward[1, 0, 0] == -0.1
    assert build("maximization_bias", n_b_actions=4, b_mean=0.5).reward[1, 3, 0] == 0.5


def test_the_bandits_builds_are_the_testbeds_asked_for():
    """Kills: a parameter of the testbed passed to the wrong field, the contextual presets
    swapped or their tasks' values wrong."""
    assert build("bandit", testbed="bernoulli", k=4, steps=30, mean=2.0, walk_sd=0.5) == \
        Bandit("bernoulli", 4, 30, 2.0, 0.5)
    assert build("contextual_bandit", steps=9, show_context=False) == Bandit(
        "bernoulli", 2, 9, contexts=2, show_context=False, values=((0.1, 0.2), (0.9, 0.8)))
    assert build("contextual_bandit", preset="testbed", k=3, contexts=4, steps=7) == Bandit(
        "gaussian", 3, 7, contexts=4, show_context=True)


def test_frozenlake_builds_name_their_kind_and_their_faulty_parameter():
    """Kills: a map without a start accepted, a random map over the cell limit, the wrong
    parameter named in an error, a custom or random map given Gymnasium's time limit."""
    custom = build("frozenlake", map="SF/HG")
    assert custom.name == "frozenlake:custom" and custom.time_limit is None
    assert custom.cell_kinds == ("start", "empty", "hole", "goal")
    assert custom.cell_letters == ("S", "F", "H", "G") and custom.shape == (2, 2)
    random = build("frozenlake", random_size=3, seed=4)
    assert random.name == "frozenlake:random" and random.time_limit is None
    assert random.n_states == 9
    assert build("frozenlake", preset="8x8").time_limit == 200
    for given, param in (({"map": "FF/HG"}, "map"), ({"random_size": 101}, "random_size"),
                         ({"map": "SX/FG"}, "map")):
        env = ENVS["frozenlake"]
        values = {p.name: p.default for p in env.params} | given | {"seed": 0}
        with pytest.raises(ParamError) as e:
            env.build(values, Limits(max_cells=100))
        assert e.value.param == param
    with pytest.raises(ParamError) as e:
        ENVS["frozenlake"].build({p.name: p.default for p in ENVS["frozenlake"].params}
                                 | {"random_size": 11, "seed": 0}, Limits(max_cells=100))
    assert str(e.value) == ("random_size 11 makes 121 cells, over the limit of 100 "
                            "(RLC_MAX_CELLS)")


def replay(env_id, seed, actions, **kwargs):
    """The env's reset and steps against draws replayed from a generator seeded alike."""
    env = gym.make(env_id, **kwargs).unwrapped
    mdp = env.to_mdp()
    s, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)  # Gymnasium's np_random for an int seed
    want = int(np.searchsorted(_cumulative(mdp.start), rng.random(), side="right"))
    assert s == want and info["prob"] == 1.0
    for a in actions:
        j = int(np.searchsorted(_cumulative(mdp.prob[s, a]), rng.random(), side="right"))
        r = float(mdp.reward[s, a, j])
        if mdp.reward_sd is not None and mdp.reward_sd[s, a] > 0:
            r += float(mdp.reward_sd[s, a]) * float(rng.standard_normal())
        s_next, reward, terminated, truncated, info = env.step(a)
        assert (s_next, terminated, truncated) == (int(mdp.next_state[s, a, j]),
                                                   bool(mdp.terminated[s, a, j]), False)
        assert reward == pytest.approx(r, abs=1e-12) and info["prob"] == mdp.prob[s, a, j]
        if not mdp.allowed.all():
            assert info["action_mask"].tolist() == mdp.allowed[s_next].astype(int).tolist()
        else:
            assert "action_mask" not in info
        s = s_next
        if terminated:
            s, _ = env.reset()
            want = int(np.searchsorted(_cumulative(mdp.start), rng.random(), side="right"))
            assert s == want
    return env


@pytest.mark.parametrize("env_id, actions, kwargs", [
    ("rl_core/RandomWalk-v0", [0] * 30, {}),
    ("rl_core/Gambler-v0", [0, 1, 0, 0, 2, 0, 1] * 4, {"goal": 10}),
    ("rl_core/MaximizationBias-v0", [0, 1, 0, 2] * 6, {"n_b_actions": 3}),
    ("rl_core/GridWorld-v0", [0, 1, 2, 3, 1, 1, 2] * 4, {"preset": "maze", "slip": 0.3}),
])
def test_a_gymnasium_env_steps_its_model_with_its_own_generator(env_id, actions, kwargs):
    """Kills: a reset that ignores its seed or draws from another distribution, a step from
    the wrong row or slot, the noise drawn for a pair without any, info's probability or
    action mask of another state."""
    replay(env_id, 5, actions, **kwargs)


def test_a_step_before_a_reset_and_an_unknown_render_mode_are_refused():
    env = gym.make("rl_core/RandomWalk-v0").unwrapped
    with pytest.raises(RuntimeError, match="^call reset\\(\\) before step\\(\\)$"):
        env.step(0)
    with pytest.warns(UserWarning), pytest.raises(ValueError) as e:
        gym.make("rl_core/RandomWalk-v0", render_mode="human")
    assert "render_mode must be one of ['ansi'] or None, got 'human'" in str(e.value)


def test_the_env_starts_at_its_first_start_state_and_pickles_without_its_model():
    """Kills: the state before a reset not the model's first start, the model pickled."""
    env = gym.make("rl_core/RandomWalk-v0", n_states=7).unwrapped
    assert env.s == 4 and env.observation_space.n == 9 and env.action_space.n == 1
    env.reset(seed=1)
    env.step(0)
    state = env.__getstate__()
    assert state["_mdp"] is None and env._mdp is not None
    copy = pickle.loads(pickle.dumps(env))
    assert copy.s == env.s and copy.step(0) == env.step(0)


def test_p_is_the_models_outcomes_of_positive_probability_as_a_mapping():
    """Kills: P listing padding, a state or action out of range looked up, P's lengths."""
    env = gym.make("rl_core/Gambler-v0", goal=4).unwrapped
    assert len(env.P) == 5 and list(env.P) == [0, 1, 2, 3, 4]
    assert len(env.P[2]) == 2 and list(env.P[2]) == [0, 1]
    assert env.P[np.int64(2)][1] == [(0.4, 4, 1.0, True), (0.6, 0, 0.0, True)]
    for key in (5, -1, "2", 1.0):
        with pytest.raises(KeyError):
            env.P[key]
    with pytest.raises(KeyError):
        env.P[2][2]
    assert env.initial_state_distrib.tolist() == [0, 0, 1, 0, 0]
    assert env.action_labels == ("1", "2")
    with pytest.raises(TypeError, match="'stakes' is not a parameter of gambler"):
        gym.make("rl_core/Gambler-v0", stakes=3)


def test_ansi_draws_the_map_with_the_agent_or_names_the_state():
    env = gym.make("rl_core/RandomWalk-v0", render_mode="ansi").unwrapped
    env.reset(seed=0)
    assert env.render() == "0AB@DE1"
    bias = gym.make("rl_core/MaximizationBias-v0", render_mode="ansi").unwrapped
    bias.reset(seed=0)
    assert bias.render() == "state A"
    grid = gym.make("rl_core/GridWorld-v0", preset="sb-4x4", render_mode="ansi").unwrapped
    grid.reset(seed=0)
    rows = grid.render().split("\n")
    assert len(rows) == 4 and all(len(r) == 4 for r in rows)
    # edges: Example 4.1's corners are drawn as the book's terminal cells (T), not goals
    assert "".join(rows).count("@") == 1 and rows[0][0] in "T@" and rows[3][3] in "T@"
    silent = gym.make("rl_core/RandomWalk-v0").unwrapped
    silent.reset(seed=0)
    with pytest.warns(UserWarning, match='gym.make\\("rl_core/RandomWalk-v0", '
                                         'render_mode="ansi"\\)'):
        assert silent.render() is None
