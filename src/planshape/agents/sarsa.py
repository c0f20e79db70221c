"""Tabular SARSA (Sutton & Barto, on-policy TD control).

Update rule, after taking ``a`` in ``s`` and observing ``r, s'``::

    terminated:  Q(s, a) <- Q(s, a) + alpha * (r - Q(s, a))
    otherwise:   a' = eps-greedy(s')
                 Q(s, a) <- Q(s, a) + alpha * (r + gamma * Q(s', a') - Q(s, a))

A time-limit truncation is not a terminal state, so it bootstraps from ``Q(s', a')`` like
any other step (``a'`` is drawn, then the episode ends). With reward shaping ``r`` is the
shaped reward ``r_env + F(s, s')``. Randomness follows the contract of
:mod:`planshape.agents.common`.
"""

from __future__ import annotations

import numpy as np

from planshape.agents.common import DEFAULT_ALPHA, DEFAULT_GAMMA, check_rng, epsilon_greedy
from planshape.errors import ConfigurationError


class Sarsa:
    """Tabular SARSA with epsilon-greedy exploration and Q initialised to 0.

    Args:
        n_states: number of (discrete) states.
        n_actions: number of (discrete) actions.
        alpha: learning rate.
        gamma: discount factor.
        rng: the generator for every random decision (or a seed).

    Attributes:
        q: the ``float64[n_states, n_actions]`` action-value table.
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        alpha: float = DEFAULT_ALPHA,
        gamma: float = DEFAULT_GAMMA,
        rng: np.random.Generator | int | None = None,
    ) -> None:
        if n_states < 1 or n_actions < 1:
            raise ConfigurationError(f"need n_states >= 1 and n_actions >= 1, got {n_states}, {n_actions}")
        self.n_states = int(n_states)
        self.n_actions = int(n_actions)
        self.alpha = float(alpha)
        self.gamma = float(gamma)
        self.rng = check_rng(rng)
        self.q = np.zeros((self.n_states, self.n_actions), dtype=np.float64)
        self.epsilon = 0.0
        self._s = -1
        self._a = -1

    def act(self, state: int, epsilon: float | None = None) -> int:
        """Epsilon-greedy action in ``state`` (the current episode's epsilon by default)."""
        eps = self.epsilon if epsilon is None else epsilon
        return epsilon_greedy(self.q[state], eps, self.rng)

    def begin_episode(self, state: int, epsilon: float) -> int:
        """Start an episode in ``state``; return the first action."""
        self.epsilon = float(epsilon)
        self._s = int(state)
        self._a = self.act(self._s)
        return self._a

    def update(self, reward: float, next_state: int, terminated: bool, truncated: bool) -> int | None:
        """SARSA update for the last transition; the next action, or ``None`` if the episode ended."""
        q, s, a = self.q, self._s, self._a
        if terminated:
            q[s, a] += self.alpha * (reward - q[s, a])
            return None
        a2 = self.act(next_state)
        q[s, a] += self.alpha * (reward + self.gamma * q[next_state, a2] - q[s, a])
        if truncated:
            return None
        self._s, self._a = int(next_state), a2
        return a2
