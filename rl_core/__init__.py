"""rl_core: tabular reinforcement learning (Sutton & Barto, chapters 2-6) as step generators.

Importing it registers every environment with a sampler with Gymnasium, as
``rl_core/<Name>-v0`` (``gymnasium.make("rl_core/Gambler-v0")``). The environments and
algorithms the app can run are in the registry (``rl_core.core.protocol``), one file each under
``rl_core/envs/`` and ``rl_core/algorithms/``.
"""

from rl_core.core.mdp import Sampler, TabularMDP, from_gymnasium, from_model, to_model
from rl_core.envs._gym import register_all
from rl_core.envs.gridworld import PRESETS, GridWorldEnv, make_gridworld

register_all()

__all__ = ["PRESETS", "GridWorldEnv", "Sampler", "TabularMDP", "from_gymnasium", "from_model",
           "make_gridworld", "to_model"]
