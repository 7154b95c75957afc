"""rl_core: tabular reinforcement learning (Sutton & Barto, chapters 2-6) as step generators.

Importing it registers ``rl_core/GridWorld-v0`` with Gymnasium.
"""

import gymnasium as gym

from rl_core.gridworld import PRESETS, GridWorldEnv, make_gridworld
from rl_core.mdp import Sampler, TabularMDP, from_gymnasium, from_model, to_model

if "rl_core/GridWorld-v0" not in gym.registry:
    gym.register(id="rl_core/GridWorld-v0", entry_point="rl_core.gridworld:GridWorldEnv")

__all__ = ["PRESETS", "GridWorldEnv", "Sampler", "TabularMDP", "from_gymnasium", "from_model",
           "make_gridworld", "to_model"]
