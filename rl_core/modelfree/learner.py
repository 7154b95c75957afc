"""A model-free learner, assembled from its pieces: the table (table.py), the choices
(policies.py), the environment's episodes (episodes.py) and the run's snapshots
(snapshots.py). A box reads the names it needs off the learner."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from rl_core.core.mdp import TabularMDP
from rl_core.modelfree.episodes import Episodes
from rl_core.modelfree.policies import equiprobable, following, greedy_choices
from rl_core.modelfree.snapshots import Snapshots
from rl_core.modelfree.table import Table, constant_alpha


class Learner:
    """The table (``q``, or ``v`` for a prediction method; ``alpha(s, a)``, ``expected``),
    the choices in it (``argmax``, ``epsilon_greedy``, ``random_action``: the equiprobable
    policy's, ``policy_action``: the evaluated policy's), the environment (``start``,
    ``env_step``, ``limit``) and the snapshots (``emit``, ``td_update``, ``episode_end``).

    ``evaluating``: the policy a prediction method evaluates (it learns V, not Q); ``of_next``
    names what the method's TD target bootstraps from, for the explain panel. The overlays'
    tables: ``visits`` (N(s, a) of the actions taken, flat: s * A + a) and, with ``td``,
    ``td_error`` (each state's last TD error), which the box keeps and the snapshots show.
    """

    def __init__(self, mdp: TabularMDP, p: SimpleNamespace, gen: np.random.Generator,
                 evaluating: np.ndarray | None = None, of_next: str = "", td: bool = False):
        self.mdp, self.p, self.evaluating = mdp, p, evaluating
        episodes = Episodes(mdp, p, gen)
        self.sampler, self.start, self.env_step = (episodes.sampler, episodes.start,
                                                   episodes.env_step)
        self.uniform, self.limit = episodes.uniform, episodes.limit
        self.mark = None if episodes.indicators is None else episodes.indicators.mark
        table = Table(mdp, p.q0, constant_alpha(p))
        self.q, self.v, self.n, self.returns = table.q, table.v, table.n, table.returns
        self.visits, self.td_error = table.visits, table.td_error
        self.actions, self.constant_alpha = table.actions, table.constant_alpha
        self.alpha, self.expected = table.alpha, table.expected
        self.argmax, self.epsilon_greedy = greedy_choices(self.q, self.actions, self.uniform)
        self.random_action = equiprobable(self.actions, self.uniform)
        self.policy_action = None if evaluating is None else following(
            evaluating, mdp, self.actions, self.uniform)
        self.snapshots = Snapshots(mdp, table, p.episodes, evaluating, episodes.indicators,
                                   of_next, td)
        self.emit, self.td_update = self.snapshots.emit, self.snapshots.td_update
        self.episode_end = self.snapshots.episode_end
        self.episode_snapshot = self.snapshots.episode_snapshot

    @property
    def total(self) -> int:
        """Steps of the episodes finished so far."""
        return self.snapshots.total

    @total.setter
    def total(self, steps: int) -> None:
        self.snapshots.total = steps
