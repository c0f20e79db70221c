"""Tabular Dyna-Q (Sutton & Barto) with a deterministic learned model.

Per real step, after taking ``a`` in ``s`` and observing ``r, s', terminated``::

    Q(s, a) <- Q(s, a) + alpha * (r + gamma * (0 if terminated else max_b Q(s', b)) - Q(s, a))
    model(s, a) <- (r, s', terminated)               # the last experience of (s, a)
    repeat n times:
        (x, y) <- seen[int(rng.random() * n_seen)]    # uniform over seen pairs
        (r, x', term) <- model(x, y)
        Q(x, y) <- Q(x, y) + alpha * (r + gamma * (0 if term else max_b Q(x', b)) - Q(x, y))

``seen`` lists the state-action pairs in first-seen order. A time-limit truncation
bootstraps like any other step. The model stores the reward the agent received, i.e. the
shaped reward when shaping is on. Actions are epsilon-greedy and the next action is chosen
after planning (no action is drawn when the episode ends). Randomness follows the contract
of :mod:`planshape.agents.common`.

Options: every ``Q(s, a)`` starts at ``q_init`` (0 by default); ``tie_break`` changes only
how the acting step breaks greedy ties (``"random"``: uniform, one draw; ``"first"``: the
lowest action index, no draw). The backups and the planning draws are the same for all.
"""

from __future__ import annotations

import numpy as np

from planshape.agents.common import DEFAULT_ALPHA, DEFAULT_GAMMA, EpsilonGreedyLearner, TieBreak
from planshape.errors import ConfigurationError

#: Simulated updates per real step, calibrated against the paper's no-shaping Dyna-Q result (5.4 flags).
#: No n reproduces 5.4 exactly; n = 20 came closest (5.2 flags over 10 runs, 5.0 over 20), n = 10 gave 4.5
#: and 4.55, within the run-to-run noise. Table: docs/reproduction.md.
DEFAULT_PLANNING_STEPS = 20


class DynaQ(EpsilonGreedyLearner):
    """Tabular Dyna-Q with Q-learning backups for real and simulated experience.

    Args:
        n_states: number of (discrete) states.
        n_actions: number of (discrete) actions.
        alpha: learning rate.
        gamma: discount factor.
        planning_steps: simulated updates per real step (``n``).
        rng: the generator for every random decision (or a seed).
        q_init: the value every Q entry starts at (default 0); see
            :class:`~planshape.agents.EpsilonGreedyLearner`.
        tie_break: ``"random"`` (default) or ``"first"``, how greedy ties are broken; see
            :class:`~planshape.agents.EpsilonGreedyLearner`. Planning draws are unaffected.

    Attributes:
        q: the ``float64[n_states, n_actions]`` action-value table.
        model_reward, model_next, model_terminal: the learned model, indexed ``[s, a]``.
        n_seen: how many distinct pairs have been experienced; ``seen[:n_seen]`` lists them.
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        alpha: float = DEFAULT_ALPHA,
        gamma: float = DEFAULT_GAMMA,
        planning_steps: int = DEFAULT_PLANNING_STEPS,
        rng: np.random.Generator | int | None = None,
        *,
        q_init: float = 0.0,
        tie_break: TieBreak = "random",
    ) -> None:
        if planning_steps < 0:
            raise ConfigurationError(f"planning_steps must be >= 0, got {planning_steps}")
        super().__init__(n_states, n_actions, alpha=alpha, gamma=gamma, rng=rng, q_init=q_init, tie_break=tie_break)
        self.planning_steps = int(planning_steps)
        self.model_reward = np.zeros((self.n_states, self.n_actions), dtype=np.float64)
        self.model_next = np.full((self.n_states, self.n_actions), -1, dtype=np.int64)
        self.model_terminal = np.zeros((self.n_states, self.n_actions), dtype=bool)
        self.seen = np.zeros((self.n_states * self.n_actions, 2), dtype=np.int64)
        self.n_seen = 0

    def _backup(self, s: int, a: int, r: float, s2: int, terminal: bool) -> None:
        q = self.q
        target = r if terminal else r + self.gamma * q[s2].max()
        q[s, a] += self.alpha * (target - q[s, a])

    def update(self, reward: float, next_state: int, terminated: bool, truncated: bool) -> int | None:
        """Real backup, model update and planning; the next action, or ``None`` if the episode ended."""
        s, a, s2 = self._s, self._a, int(next_state)
        self._backup(s, a, reward, s2, terminated)
        if self.model_next[s, a] < 0:
            self.seen[self.n_seen] = (s, a)
            self.n_seen += 1
        self.model_reward[s, a] = reward
        self.model_next[s, a] = s2
        self.model_terminal[s, a] = terminated
        for _ in range(self.planning_steps):
            x, y = self.seen[int(self.rng.random() * self.n_seen)]
            self._backup(x, y, self.model_reward[x, y], self.model_next[x, y], self.model_terminal[x, y])
        if terminated or truncated:
            return None
        self._s = s2
        self._a = self.act(s2)
        return self._a
