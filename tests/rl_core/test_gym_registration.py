"""How rl_core's envs reach Gymnasium, done at test time (what the import does is credited to
no test by mutation testing): a TabularEnv subclass with a gym_id is listed, register_all
registers each listed class under its id, and render's warning names the id the env was made
with; a grid without letters renders its state's name."""

from __future__ import annotations

from typing import ClassVar

import gymnasium as gym
import numpy as np
import pytest

from rl_core.core.mdp import from_model
from rl_core.envs import _gym
from rl_core.envs.randomwalk import RandomWalkEnv


class Unnamed(_gym.TabularEnv):
    """A model drawn on a (1, 2) grid without letters."""

    metadata: ClassVar[dict] = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, render_mode=None):
        self._setup(render_mode)

    def _make_mdp(self):
        return from_model({0: {0: [(1.0, 1, 1.0, True)]}, 1: {0: [(1.0, 1, 0.0, True)]}},
                          start=[1.0, 0.0], action_labels=("go",), shape=(1, 2),
                          state_labels=("here", "there"))


def test_a_subclass_with_an_id_is_listed_one_without_is_not():
    before = dict(_gym.GYM_ENVS)
    try:
        class Listed(_gym.TabularEnv):
            gym_id = "rl_core/TestListed-v0"

        class Sub(Listed):  # inherits the id: not listed again in its place
            pass

        assert _gym.GYM_ENVS["rl_core/TestListed-v0"] is Listed
        assert Unnamed not in _gym.GYM_ENVS.values() and Sub not in _gym.GYM_ENVS.values()
        assert set(_gym.GYM_ENVS) - set(before) == {"rl_core/TestListed-v0"}
    finally:
        _gym.GYM_ENVS.clear()
        _gym.GYM_ENVS.update(before)


def test_register_all_registers_each_listed_class_under_its_id_once():
    spec = gym.registry.pop("rl_core/RandomWalk-v0")
    try:
        _gym.register_all()
        new = gym.registry["rl_core/RandomWalk-v0"]
        assert new.entry_point == "rl_core.envs.randomwalk:RandomWalkEnv"
        assert isinstance(gym.make("rl_core/RandomWalk-v0").unwrapped, RandomWalkEnv)
        _gym.register_all()  # already there: left as it is
        assert gym.registry["rl_core/RandomWalk-v0"] is new
    finally:
        gym.registry["rl_core/RandomWalk-v0"] = spec


def test_renders_warning_names_the_id_the_env_was_made_with():
    gym.register(id="rl_core/TestWalk-v0", entry_point="rl_core.envs.randomwalk:RandomWalkEnv")
    try:
        env = gym.make("rl_core/TestWalk-v0").unwrapped
        with pytest.warns(UserWarning) as caught:
            assert env.render() is None
        assert "WARN: You are calling" in str(caught[0].message)
        assert str(caught[0].message).rstrip("\x1b[0m").endswith(
            "You are calling render method without specifying any render mode. You can "
            'specify the render_mode at initialization, e.g. gym.make("rl_core/TestWalk-v0", '
            'render_mode="ansi")')
    finally:
        del gym.registry["rl_core/TestWalk-v0"]
    bare = RandomWalkEnv()  # not made by gym.make: no spec, its own id
    with pytest.warns(UserWarning, match=r'gym\.make\("rl_core/RandomWalk-v0", '):
        bare.render()


def test_a_grid_without_letters_renders_its_states_name():
    env = Unnamed(render_mode="ansi")
    env.reset(seed=0)
    assert env.render() == "state here"
    env.step(0)
    assert env.render() == "state there"


def test_p_leaves_out_the_padding_and_a_missing_key_names_itself():
    env = gym.make("rl_core/RandomWalk-v0").unwrapped
    assert env.to_mdp().prob[0, 0].tolist() == [1.0, 0.0]  # the end's padding slot
    assert env.P[0][0] == [(1.0, 0, 0.0, True)]
    with pytest.raises(KeyError) as e:
        env.P[7]
    assert e.value.args == (7,)


def test_an_env_builds_its_model_once_and_keeps_it():
    """Without the cache every step would build the model anew (a grid's, a car rental's):
    the same numbers, hundreds of times slower."""
    built = []

    class Counted(Unnamed):
        def _make_mdp(self):
            built.append(1)
            return super()._make_mdp()

    env = Counted()
    first = env.to_mdp()
    assert env.to_mdp() is first and env._mdp is first and len(built) == 1


def test_the_model_is_built_once_and_the_mask_is_int8():
    env = gym.make("rl_core/Gambler-v0", goal=4).unwrapped
    assert env.to_mdp() is env.to_mdp()
    _, info = env.reset(seed=0)
    assert info["action_mask"].dtype == np.int8 and info["action_mask"].tolist() == [1, 1]


def test_an_envs_parameters_are_checked_within_the_default_limits():
    from rl_core.core import protocol
    from rl_core.core.protocol import Environment, Limits, Param, ParamError

    env = Environment("capped_gym_test", "Capped", "", "mdp",
                      (Param("n", "int", 5, "", lo=1, limit="max_sweeps"),),
                      lambda v, limits: from_model({0: {0: [(1.0, 0, 0.0, True)]}},
                                                   start=[1.0], action_labels=("go",)))
    protocol.register(env)

    class Capped(_gym.RegistryEnv):
        environment = "capped_gym_test"

    try:
        assert Capped(n=Limits.max_sweeps).to_mdp().n_states == 1
        with pytest.raises(ParamError) as e:
            Capped(n=Limits.max_sweeps + 1)
        assert e.value.param == "n"
    finally:
        del protocol.ENVIRONMENTS["capped_gym_test"]
