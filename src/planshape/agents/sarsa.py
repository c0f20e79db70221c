"""Tabular SARSA (Sutton & Barto, on-policy TD control).

Update rule, after taking ``a`` in ``s`` and observing ``r, s'``::

    terminated:  Q(s, a) <- Q(s, a) + alpha * (r - Q(s, a))
    otherwise:   a' = eps-greedy(s')
                 Q(s, a) <- Q(s, a) + alpha * (r + gamma * Q(s', a') - Q(s, a))

A time-limit truncation is not a terminal state, so it bootstraps from ``Q(s', a')`` like
any other step (``a'`` is drawn, then the episode ends). With reward shaping ``r`` is the
shaped reward ``r_env + F(s, s')``. Randomness follows the contract of
:mod:`planshape.agents.common`.

Options: every ``Q(s, a)`` starts at ``q_init`` (0, the paper's, by default), and greedy ties
are broken uniformly at random (``tie_break="random"``, the default) or by the lowest action
index (``"first"``, which draws nothing for the tie). The update rule is the same for all.
"""

from __future__ import annotations

from planshape.agents.common import EpsilonGreedyLearner


class Sarsa(EpsilonGreedyLearner):
    """Tabular SARSA with epsilon-greedy exploration and Q initialised to ``q_init`` (default 0).

    Args:
        n_states: number of (discrete) states.
        n_actions: number of (discrete) actions.
        alpha: learning rate.
        gamma: discount factor.
        rng: the generator for every random decision (or a seed).
        q_init: the value every Q entry starts at (keyword only); see
            :class:`~planshape.agents.EpsilonGreedyLearner`.
        tie_break: ``"random"`` (default) or ``"first"`` (keyword only), how greedy ties are broken.

    Attributes:
        q: the ``float64[n_states, n_actions]`` action-value table.
    """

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
