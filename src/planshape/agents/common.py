"""Helpers shared by the tabular learners: epsilon schedules, action selection, training loop.

Random-number contract
----------------------
Every random decision is drawn with ``rng.random()`` (one float in [0, 1) per draw) from an
explicit :class:`numpy.random.Generator`, and always in this order. The compiled engine
(:mod:`planshape.experiments.compiled.engine`) follows the same contract, so both paths give
bit-identical runs for the same seed.

Epsilon-greedy selection in state ``s`` with exploration rate ``eps``:

1. ``u = rng.random()``; if ``u < eps`` the action is random: ``int(rng.random() * n_actions)``
   (a second draw).
2. Otherwise the action is greedy. The ``k`` actions whose ``Q[s, a]`` equals the row maximum
   are listed in increasing action order; if ``k > 1`` one is picked with
   ``ties[int(rng.random() * k)]``, if ``k == 1`` nothing is drawn. With ``tie_break="first"``
   the lowest tied action (``ties[0]``) is taken and nothing is drawn for the tie.

Dyna-Q's planning draws ``int(rng.random() * n_seen)`` per simulated update (see
:mod:`planshape.agents.dyna_q`). Nothing else consumes randomness.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np

from planshape.errors import ConfigurationError
from planshape.wrappers.shape_reward import find_shape_reward

#: The paper's parameters (Section V).
DEFAULT_ALPHA = 0.1
DEFAULT_GAMMA = 0.99
DEFAULT_EPS_START = 0.3
DEFAULT_EPS_END = 0.01

EpsilonSchedule = Callable[[int, int], float] | Sequence[float] | np.ndarray

#: How greedy ties are broken: ``"random"`` (uniform, the default) or ``"first"`` (lowest index).
TieBreak = Literal["random", "first"]
TIE_BREAKS: tuple[str, ...] = ("random", "first")


def check_tie_break(tie_break: Any) -> TieBreak:
    """Return ``tie_break`` if it is one of :data:`TIE_BREAKS`.

    Raises:
        ConfigurationError: any other value.
    """
    if not isinstance(tie_break, str) or tie_break not in TIE_BREAKS:
        raise ConfigurationError(f"tie_break must be 'random' or 'first', got {tie_break!r}")
    return tie_break  # type: ignore[return-value]


def check_q_init(q_init: Any) -> float:
    """Return ``q_init`` as a float if it is a finite real number.

    Raises:
        ConfigurationError: a bool, a non-number, NaN or an infinity.
    """
    if isinstance(q_init, bool) or not isinstance(q_init, int | float | np.integer | np.floating):
        raise ConfigurationError(f"q_init must be a finite number, got {q_init!r}")
    value = float(q_init)
    if not np.isfinite(value):
        raise ConfigurationError(f"q_init must be a finite number, got {q_init!r}")
    return value


def linear_epsilon(
    episode: int, n_episodes: int, start: float = DEFAULT_EPS_START, end: float = DEFAULT_EPS_END
) -> float:
    """Exploration rate of ``episode`` (0-based) of ``n_episodes``, linear from ``start`` to ``end``.

    The first episode uses ``start`` and the last ``end``; a one-episode run uses ``start``.
    The float expression is ``start + (end - start) * episode / (n_episodes - 1)``, evaluated
    left to right; :func:`epsilon_array` evaluates the very same expression so the engine and
    the generic path see identical values.
    """
    if n_episodes <= 1:
        return float(start)
    return float(start + (end - start) * episode / (n_episodes - 1))


def epsilon_array(n_episodes: int, start: float = DEFAULT_EPS_START, end: float = DEFAULT_EPS_END) -> np.ndarray:
    """The whole linear schedule as ``float64[n_episodes]`` (see :func:`linear_epsilon`)."""
    return np.array([linear_epsilon(i, n_episodes, start, end) for i in range(n_episodes)], dtype=np.float64)


def resolve_schedule(schedule: EpsilonSchedule | None, n_episodes: int) -> np.ndarray:
    """Turn a schedule (``None`` = the paper's, a callable ``f(i, n)``, or a sequence) into an array."""
    if schedule is None:
        return epsilon_array(n_episodes)
    if callable(schedule):
        return np.array([float(schedule(i, n_episodes)) for i in range(n_episodes)], dtype=np.float64)
    eps = np.asarray(schedule, dtype=np.float64)
    if eps.shape != (n_episodes,):
        raise ConfigurationError(f"epsilon schedule has shape {eps.shape}, expected ({n_episodes},)")
    return eps


def greedy_action(q_row: np.ndarray, rng: np.random.Generator, tie_break: TieBreak = "random") -> int:
    """Greedy action for one row of Q.

    Ties are broken uniformly with one draw (``tie_break="random"``; nothing is drawn without
    a tie) or by the lowest action index without a draw (``"first"``).
    """
    ties = np.flatnonzero(q_row == q_row.max())
    k = len(ties)
    if k == 1 or tie_break == "first":
        return int(ties[0])
    return int(ties[int(rng.random() * k)])


def epsilon_greedy(q_row: np.ndarray, eps: float, rng: np.random.Generator, tie_break: TieBreak = "random") -> int:
    """Epsilon-greedy action for one row of Q, following the module's random-number contract."""
    if rng.random() < eps:
        return int(rng.random() * len(q_row))
    return greedy_action(q_row, rng, tie_break)


def check_rng(rng: np.random.Generator | int | None) -> np.random.Generator:
    """Accept a Generator (used as is, so its state advances) or a seed."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or isinstance(rng, int | np.integer):
        return np.random.default_rng(rng)
    raise ConfigurationError(f"rng must be a numpy Generator or an int seed, got {rng!r}")


class TabularAgent(Protocol):
    """What :func:`train` needs from a learner."""

    q: np.ndarray

    def begin_episode(self, state: int, epsilon: float) -> int:
        """Start an episode in ``state`` with exploration ``epsilon``; return the first action."""
        ...

    def update(self, reward: float, next_state: int, terminated: bool, truncated: bool) -> int | None:
        """Learn from the last transition; return the next action, or ``None`` when the episode ended."""
        ...


class EpsilonGreedyLearner:
    """What SARSA and Dyna-Q share: the Q table and epsilon-greedy acting.

    Subclasses implement :meth:`update`, their own learning rule.

    Args:
        n_states: number of (discrete) states.
        n_actions: number of (discrete) actions.
        alpha: learning rate.
        gamma: discount factor.
        rng: the generator for every random decision (or a seed).
        q_init: the value every Q entry starts at (0, the paper's, by default). Under shaping
            with potential Φ, starting Q at ``c`` acts like shaping with ``Φ + c`` from Q = 0
            (Wiewiora 2003), so this option probes how much a potential's level matters.
        tie_break: ``"random"`` (greedy ties broken uniformly with one draw; the default) or
            ``"first"`` (the lowest tied action, no draw); see the module's random-number contract.

    Attributes:
        q: the ``float64[n_states, n_actions]`` action-value table.

    Raises:
        ConfigurationError: non-positive sizes, a non-finite ``q_init`` or an unknown ``tie_break``.
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        alpha: float = DEFAULT_ALPHA,
        gamma: float = DEFAULT_GAMMA,
        rng: np.random.Generator | int | None = None,
        *,
        q_init: float = 0.0,
        tie_break: TieBreak = "random",
    ) -> None:
        if n_states < 1 or n_actions < 1:
            raise ConfigurationError(f"need n_states >= 1 and n_actions >= 1, got {n_states}, {n_actions}")
        self.n_states = int(n_states)
        self.n_actions = int(n_actions)
        self.alpha = float(alpha)
        self.gamma = float(gamma)
        self.q_init = check_q_init(q_init)
        self.tie_break: TieBreak = check_tie_break(tie_break)
        self.rng = check_rng(rng)
        self.q = np.full((self.n_states, self.n_actions), self.q_init, dtype=np.float64)
        self.epsilon = 0.0
        self._s = -1
        self._a = -1

    def act(self, state: int, epsilon: float | None = None) -> int:
        """Epsilon-greedy action in ``state`` (the current episode's epsilon by default)."""
        eps = self.epsilon if epsilon is None else epsilon
        return epsilon_greedy(self.q[state], eps, self.rng, self.tie_break)

    def begin_episode(self, state: int, epsilon: float) -> int:
        """Start an episode in ``state``; return the first action."""
        self.epsilon = float(epsilon)
        self._s = int(state)
        self._a = self.act(self._s)
        return self._a


@dataclass(frozen=True)
class TrainResult:
    """Per-episode records of a training run (arrays of length ``episodes``).

    Attributes:
        env_return: sum of the environment's own reward (``info["planshape"]["env_reward"]`` when
            a shaping wrapper provides it, else the reward the agent received).
        shaped_return: sum of the reward the agent received (shaped, when shaping is on).
        steps: number of steps of each episode.
        flags: ``len(info["flags"])`` at the episode's last step, ``nan`` without that key.
        epsilon: the exploration rate used in each episode.
    """

    env_return: np.ndarray
    shaped_return: np.ndarray
    steps: np.ndarray
    flags: np.ndarray
    epsilon: np.ndarray


def _state_index(obs: Any) -> int:
    # Discrete observations arrive as numpy ints (or 0-d arrays); the tables need a plain index.
    return int(obs)


def _warn_discount_mismatch(env: Any, agent: Any) -> None:
    shaper = find_shape_reward(env)
    gamma = getattr(agent, "gamma", None)
    if shaper is None or gamma is None or float(gamma) == shaper.gamma:
        return
    warnings.warn(
        f"the env is shaped with gamma={shaper.gamma!r} but the agent discounts with gamma={float(gamma)!r}: the "
        "shaping keeps the optimal policy only for the learner's own discount (Σ γᵗ F_t telescopes for that γ "
        "alone); give ShapeReward / shape_env the agent's gamma",
        UserWarning,
        stacklevel=3,
    )


def train(
    env: Any,
    agent: TabularAgent,
    episodes: int,
    *,
    seed: int | None = None,
    epsilon_schedule: EpsilonSchedule | None = None,
) -> TrainResult:
    """Run ``episodes`` episodes of ``agent`` on a gymnasium ``env`` with Discrete spaces.

    Args:
        env: a gymnasium environment (possibly wrapped) with Discrete observation and action spaces.
        agent: a :class:`~planshape.agents.Sarsa`, :class:`~planshape.agents.DynaQ` or compatible learner.
        episodes: number of episodes.
        seed: passed to the first ``env.reset``; later resets continue the env's own stream.
            The agent's randomness comes from its own generator.
        epsilon_schedule: ``None`` for the paper's linear 0.3 -> 0.01, a callable
            ``f(episode, episodes) -> eps`` or a sequence of ``episodes`` values.

    Returns:
        A :class:`TrainResult`.

    Warns:
        UserWarning: once per call, when ``env`` is shaped by a :class:`~planshape.wrappers.ShapeReward`
            (anywhere in its wrapper chain) whose ``gamma`` is not the agent's.
    """
    if episodes < 1:
        raise ConfigurationError(f"episodes must be >= 1, got {episodes}")
    _warn_discount_mismatch(env, agent)
    eps = resolve_schedule(epsilon_schedule, episodes)
    env_ret = np.zeros(episodes, dtype=np.float64)
    shaped_ret = np.zeros(episodes, dtype=np.float64)
    steps = np.zeros(episodes, dtype=np.int64)
    flags = np.full(episodes, np.nan, dtype=np.float64)
    for ep in range(episodes):
        obs, info = env.reset(seed=seed if ep == 0 else None)
        action = agent.begin_episode(_state_index(obs), float(eps[ep]))
        g_env = 0.0
        g_shaped = 0.0
        n = 0
        while True:
            obs, reward, terminated, truncated, info = env.step(action)
            reward = float(reward)
            g_shaped += reward
            # ShapeReward keeps its facts in info["planshape"]; flat keys are the older layout.
            g_env += float(info.get("planshape", info).get("env_reward", reward))
            n += 1
            action = agent.update(reward, _state_index(obs), bool(terminated), bool(truncated))
            if terminated or truncated:
                break
        env_ret[ep] = g_env
        shaped_ret[ep] = g_shaped
        steps[ep] = n
        if "flags" in info:
            flags[ep] = len(info["flags"])
    return TrainResult(env_return=env_ret, shaped_return=shaped_ret, steps=steps, flags=flags, epsilon=eps)
