"""rl_core: tabular reinforcement learning (Sutton & Barto, chapters 2-6) as step generators.

Importing it registers ``rl_core/GridWorld-v0`` with Gymnasium. The environments and
algorithms the app can run are in the registry (``rl_core.core.protocol``), one file each under
``rl_core/envs/`` and ``rl_core/algorithms/``.
"""

import gymnasium as gym

from rl_core.core.mdp import Sampler, TabularMDP, from_gymnasium, from_model, to_model
from rl_core.envs.gridworld import PRESETS, GridWorldEnv, make_gridworld

if "rl_core/GridWorld-v0" not in gym.registry:
    gym.register(id="rl_core/GridWorld-v0", entry_point="rl_core.envs.gridworld:GridWorldEnv")

__all__ = ["PRESETS", "GridWorldEnv", "Sampler", "TabularMDP", "from_gymnasium", "from_model",
           "make_gridworld", "to_model"]
