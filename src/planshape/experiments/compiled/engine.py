"""The compiled engine: SARSA / Dyna-Q on the flag-maze family with plan-based shaping, in numba.

The paper's experiments need ~10^9 environment steps, far beyond what a gymnasium loop can
do, so this module re-implements the whole inner loop (world, Fig. 1 potential, shaping and
both learners) over plain arrays. It knows nothing about PDDL or gymnasium; the tables it
works on are built elsewhere (:class:`World`, :class:`Shaping`). The generic path
(``FlagMazeEnv`` + ``ShapeReward`` + :mod:`planshape.agents`) is the reference: for the same
seed both give bit-identical returns, step counts and Q tables (``tests/experiments/test_engine.py``).

World (arrays over cells)
    ``next_cell[c, a]`` is the cell after action ``a`` in cell ``c`` (``c`` itself when blocked),
    ``flag_of_cell[c]`` a flag index or -1, ``area_of_cell[c]`` the area index. A flag is taken
    when the agent enters or starts on its cell. Entering ``goal_cell`` terminates the episode
    with reward ``100 * flags_taken`` (flags on the goal cell count); every other reward is 0.
    After ``max_episode_steps`` steps the episode is truncated (not terminal).
    Low-level state ``s = cell * 2**n_flags + flagmask``; abstract state
    ``z = area_of_cell[cell] * 2**n_flags + flagmask`` (robot-in(area) + taken flags).

Potential (tables over abstract ids), evaluated whenever the agent enters a state, including
the start state at reset (Fig. 1 of the paper)::

    if plan_step[z] >= 0:  last = step(z); value = step(z)
    elif strict:           value = 0
    elif last > Max[z]:    Max[z] = last; value = last
    else:                  last = Max[z]; value = Max[z]
    Phi(s) = plan_weight * value + static_phi[z]

``last`` restarts at 0 every episode; ``Max`` (float64, init 0) persists over the run.
The plan term is skipped (``value = 0``) when ``plan_weight == 0`` or no state has a step.
The agent receives ``r = r_env + (gamma_shaping * Phi(s') - Phi(s))`` (this exact float
expression); when the step terminates and ``zero_terminal`` is set, ``Phi(s')`` is 0 in that
expression, though Fig. 1's bookkeeping for ``s'`` is done first. On truncation the real
``Phi(s')`` is used.

Learners follow :mod:`planshape.agents.sarsa` and :mod:`planshape.agents.dyna_q`, with the
random-number contract of :mod:`planshape.agents.common` (all draws via ``rng.random()``;
numba's ``Generator.random`` gives the same stream as NumPy's and advances the passed
generator's state).

Visit recorder (first ``record_episodes`` episodes of a call)
    ``entries[z]`` counts how often abstract state ``z`` was entered: once for the start
    state at each reset, then once per step whose ``z'`` differs from the previous ``z``.
    ``visited_states`` / ``visited_abstract`` mark the distinct low-level / abstract states
    seen (start states included).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numba import njit

from planshape.agents.common import (
    DEFAULT_ALPHA,
    DEFAULT_EPS_END,
    DEFAULT_EPS_START,
    DEFAULT_GAMMA,
    check_rng,
    epsilon_array,
)
from planshape.agents.dyna_q import DEFAULT_PLANNING_STEPS
from planshape.envs.maze_map import FLAG_REWARD, MAX_EPISODE_STEPS
from planshape.errors import ConfigurationError

#: Steps after which an episode is truncated: planshape's safeguard (the paper names no limit),
#: the same cap as gymnasium's TimeLimit on the registered ids.
DEFAULT_MAX_EPISODE_STEPS = MAX_EPISODE_STEPS

LearnerKind = Literal["sarsa", "dyna_q"]


# --------------------------------------------------------------------------------------------
# Configuration (plain Python, validated once; the kernels only see arrays and scalars)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class World:
    """A flag-maze world as arrays (see the module docstring for the dynamics).

    Args:
        next_cell: ``int32[n_cells, n_actions]``.
        flag_of_cell: ``int32[n_cells]``, flag index in ``[0, n_flags)`` or -1.
        area_of_cell: ``int32[n_cells]``, area index in ``[0, n_areas)``.
        start_cell: the start cell.
        goal_cell: the goal cell.
        n_flags: number of flags (state space is ``n_cells * 2**n_flags``).
        max_episode_steps: truncation limit.
        n_areas: number of areas; defaults to ``area_of_cell.max() + 1``.
    """

    next_cell: np.ndarray
    flag_of_cell: np.ndarray
    area_of_cell: np.ndarray
    start_cell: int
    goal_cell: int
    n_flags: int
    max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS
    n_areas: int = -1

    def __post_init__(self) -> None:
        # Private read-only copies: the caller's arrays (e.g. the env's) stay untouched and writable.
        nc = np.array(self.next_cell, dtype=np.int32, order="C", copy=True)
        fc = np.array(self.flag_of_cell, dtype=np.int32, order="C", copy=True)
        ac = np.array(self.area_of_cell, dtype=np.int32, order="C", copy=True)
        if nc.ndim != 2 or nc.shape[0] < 1 or nc.shape[1] < 1:
            raise ConfigurationError(f"next_cell must be int[n_cells, n_actions], got shape {nc.shape}")
        n_cells = nc.shape[0]
        if fc.shape != (n_cells,) or ac.shape != (n_cells,):
            raise ConfigurationError(
                f"flag_of_cell and area_of_cell must have shape ({n_cells},), got {fc.shape} and {ac.shape}"
            )
        if nc.min() < 0 or nc.max() >= n_cells:
            raise ConfigurationError("next_cell holds a cell index out of range")
        if not 0 <= self.n_flags <= 30:
            raise ConfigurationError(f"n_flags must be in [0, 30], got {self.n_flags}")
        if fc.min() < -1 or fc.max() >= self.n_flags:
            raise ConfigurationError(f"flag_of_cell must hold -1 or a flag index < {self.n_flags}")
        if ac.min() < 0:
            raise ConfigurationError("area_of_cell must hold non-negative area indices")
        n_areas = int(ac.max()) + 1 if self.n_areas < 0 else int(self.n_areas)
        if ac.max() >= n_areas:
            raise ConfigurationError(f"area_of_cell holds an area >= n_areas={n_areas}")
        for name in ("start_cell", "goal_cell"):
            v = int(getattr(self, name))
            if not 0 <= v < n_cells:
                raise ConfigurationError(f"{name}={v} is not a cell index in [0, {n_cells})")
        if self.max_episode_steps < 1:
            raise ConfigurationError(f"max_episode_steps must be >= 1, got {self.max_episode_steps}")
        for name, value in (("next_cell", nc), ("flag_of_cell", fc), ("area_of_cell", ac)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "start_cell", int(self.start_cell))
        object.__setattr__(self, "goal_cell", int(self.goal_cell))
        object.__setattr__(self, "n_flags", int(self.n_flags))
        object.__setattr__(self, "max_episode_steps", int(self.max_episode_steps))
        object.__setattr__(self, "n_areas", n_areas)

    @property
    def n_cells(self) -> int:
        """Number of cells."""
        return int(self.next_cell.shape[0])

    @property
    def n_actions(self) -> int:
        """Number of actions (8 in the flag maze)."""
        return int(self.next_cell.shape[1])

    @property
    def n_states(self) -> int:
        """Number of low-level states, ``n_cells * 2**n_flags``."""
        return self.n_cells << self.n_flags

    @property
    def n_abstract(self) -> int:
        """Number of abstract ids, ``n_areas * 2**n_flags``."""
        return self.n_areas << self.n_flags

    @classmethod
    def from_env(cls, env: Any, max_episode_steps: int | None = None) -> World:
        """Read the arrays from a flag-maze env (``env.unwrapped`` exposes them).

        ``max_episode_steps`` defaults to the env's ``max_episode_steps`` attribute or spec,
        else :data:`DEFAULT_MAX_EPISODE_STEPS`.
        """
        base = getattr(env, "unwrapped", env)
        if max_episode_steps is None:
            max_episode_steps = getattr(base, "max_episode_steps", None)
            spec = getattr(env, "spec", None)
            if max_episode_steps is None and spec is not None:
                max_episode_steps = spec.max_episode_steps
        n_areas = getattr(base, "n_areas", None)
        if n_areas is None and getattr(base, "area_names", None) is not None:
            n_areas = len(base.area_names)
        return cls(
            next_cell=base.next_cell,
            flag_of_cell=base.flag_of_cell,
            area_of_cell=base.area_of_cell,
            start_cell=base.start_cell,
            goal_cell=base.goal_cell,
            n_flags=base.n_flags,
            max_episode_steps=DEFAULT_MAX_EPISODE_STEPS if max_episode_steps is None else int(max_episode_steps),
            n_areas=-1 if n_areas is None else int(n_areas),
        )

    def state_index(self, cell: int, flagmask: int) -> int:
        """Low-level state id of ``(cell, flagmask)``."""
        return (int(cell) << self.n_flags) | int(flagmask)

    def abstract_index(self, cell: int, flagmask: int) -> int:
        """Abstract id of ``(cell, flagmask)``."""
        return (int(self.area_of_cell[cell]) << self.n_flags) | int(flagmask)


@dataclass(frozen=True)
class Shaping:
    """A shaping potential as tables over abstract ids (see the module docstring).

    Args:
        plan_step: ``int32[n_abstract]``, the Fig. 1 step of plan states, -1 elsewhere; ``None``
            means no plan term.
        plan_weight: scale of the Fig. 1 value.
        strict: non-plan states get 0 instead of Fig. 1's last/Max logic.
        static_phi: ``float64[n_abstract]``, the (already scaled) sum of static potentials;
            ``None`` means zeros.
        gamma: the discount in ``F = gamma * Phi(s') - Phi(s)``.
        zero_terminal: ``Phi`` of a terminal ``s'`` is 0 in ``F``.
    """

    plan_step: np.ndarray | None = None
    plan_weight: float = 1.0
    strict: bool = False
    static_phi: np.ndarray | None = None
    gamma: float = DEFAULT_GAMMA
    zero_terminal: bool = True

    def tables(self, n_abstract: int) -> tuple[np.ndarray, np.ndarray, bool]:
        """``(plan_step, static_phi, use_plan)`` as contiguous arrays of length ``n_abstract``."""
        if self.plan_step is None:
            plan = np.full(n_abstract, -1, dtype=np.int32)
        else:
            plan = np.ascontiguousarray(self.plan_step, dtype=np.int32)
        if self.static_phi is None:
            static = np.zeros(n_abstract, dtype=np.float64)
        else:
            static = np.ascontiguousarray(self.static_phi, dtype=np.float64)
        if plan.shape != (n_abstract,) or static.shape != (n_abstract,):
            raise ConfigurationError(
                f"plan_step and static_phi must have shape ({n_abstract},), got {plan.shape} and {static.shape}"
            )
        if not np.all(np.isfinite(static)):
            raise ConfigurationError("static_phi must be finite")
        use_plan = bool(self.plan_weight != 0.0 and np.any(plan >= 0))
        return plan, static, use_plan


@dataclass(frozen=True)
class Learner:
    """Learner parameters (the paper's defaults).

    Args:
        kind: ``"sarsa"`` or ``"dyna_q"``.
        alpha: learning rate.
        gamma: discount factor of the learner.
        eps_start: exploration rate of the first episode.
        eps_end: exploration rate of the last episode.
        planning_steps: Dyna-Q's simulated updates per real step (ignored by SARSA).
    """

    kind: LearnerKind = "sarsa"
    alpha: float = DEFAULT_ALPHA
    gamma: float = DEFAULT_GAMMA
    eps_start: float = DEFAULT_EPS_START
    eps_end: float = DEFAULT_EPS_END
    planning_steps: int = DEFAULT_PLANNING_STEPS

    def __post_init__(self) -> None:
        if self.kind not in ("sarsa", "dyna_q"):
            raise ConfigurationError(f"learner kind must be 'sarsa' or 'dyna_q', got {self.kind!r}")
        if self.planning_steps < 0:
            raise ConfigurationError(f"planning_steps must be >= 0, got {self.planning_steps}")


@dataclass
class EngineState:
    """What a learner carries between calls: Q, Fig. 1's Max table and Dyna-Q's model.

    Pass it back to :func:`run_engine` to continue a run in chunks (e.g. for progress
    reports); the rng must then also be the same, advanced generator.
    """

    q: np.ndarray
    max_table: np.ndarray
    model_reward: np.ndarray
    model_next: np.ndarray
    model_terminal: np.ndarray
    seen_state: np.ndarray
    seen_action: np.ndarray
    n_seen: int = 0

    @classmethod
    def fresh(cls, world: World, with_model: bool) -> EngineState:
        """Zero Q and Max; an empty model (allocated only if ``with_model``)."""
        ns, na = world.n_states, world.n_actions
        m = (ns, na) if with_model else (0, 0)
        return cls(
            q=np.zeros((ns, na), dtype=np.float64),
            max_table=np.zeros(world.n_abstract, dtype=np.float64),
            model_reward=np.zeros(m, dtype=np.float64),
            model_next=np.full(m, -1, dtype=np.int64),
            model_terminal=np.zeros(m, dtype=np.bool_),
            seen_state=np.zeros(m[0] * m[1], dtype=np.int64),
            seen_action=np.zeros(m[0] * m[1], dtype=np.int64),
        )


@dataclass(frozen=True)
class VisitRecord:
    """Visits during the first ``episodes`` episodes (see the module docstring).

    Attributes:
        episodes: how many episodes were recorded.
        entries: ``int64[n_abstract]`` entry counts per abstract id.
        visited_states: ``bool[n_states]``.
        visited_abstract: ``bool[n_abstract]``.
    """

    episodes: int
    entries: np.ndarray
    visited_states: np.ndarray
    visited_abstract: np.ndarray

    @property
    def n_states_visited(self) -> int:
        """Number of distinct low-level states visited."""
        return int(self.visited_states.sum())

    @property
    def n_abstract_visited(self) -> int:
        """Number of distinct abstract states visited."""
        return int(self.visited_abstract.sum())


@dataclass(frozen=True)
class EngineResult:
    """Per-episode outputs of :func:`run_engine` plus the learner's final state.

    Attributes:
        env_return: ``float64[E]``, the environment's own (unshaped) return.
        shaped_return: ``float64[E]``, the return the agent received.
        flags: ``int32[E]``, flags taken at episode end.
        steps: ``int64[E]``, steps per episode.
        state: final :class:`EngineState` (``state.q`` is the Q table).
        visits: the :class:`VisitRecord`, or ``None`` if not requested.
    """

    env_return: np.ndarray
    shaped_return: np.ndarray
    flags: np.ndarray
    steps: np.ndarray
    state: EngineState
    visits: VisitRecord | None = field(default=None)

    @property
    def q(self) -> np.ndarray:
        """The final Q table."""
        return self.state.q


# --------------------------------------------------------------------------------------------
# Kernels
# --------------------------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def _select(q, s, eps, rng, ties):  # pragma: no cover - compiled
    # Same draw order as planshape.agents.common.epsilon_greedy.
    n_actions = q.shape[1]
    if rng.random() < eps:
        return int(rng.random() * n_actions)
    best = q[s, 0]
    k = 1
    ties[0] = 0
    for a in range(1, n_actions):
        v = q[s, a]
        if v > best:
            best = v
            k = 1
            ties[0] = a
        elif v == best:
            ties[k] = a
            k += 1
    if k == 1:
        return ties[0]
    return ties[int(rng.random() * k)]


@njit(cache=True, nogil=True)
def _potential(z, last, plan_step, plan_weight, strict, use_plan, static_phi, max_table):  # pragma: no cover
    # Fig. 1; returns (Phi, new last). max_table is updated in place.
    value = 0.0
    if use_plan:
        st = plan_step[z]
        if st >= 0:
            last = float(st)
            value = last
        elif not strict:
            m = max_table[z]
            if last > m:
                max_table[z] = last
                value = last
            else:
                last = m
                value = m
    return plan_weight * value + static_phi[z], last


@njit(cache=True, nogil=True)
def _max_row(q, s):  # pragma: no cover - compiled
    best = q[s, 0]
    for a in range(1, q.shape[1]):
        if q[s, a] > best:
            best = q[s, a]
    return best


@njit(cache=True, nogil=True)
def _run_kernel(
    dyna,
    next_cell,
    flag_of_cell,
    area_of_cell,
    start_cell,
    goal_cell,
    n_flags,
    max_steps,
    plan_step,
    plan_weight,
    strict,
    use_plan,
    static_phi,
    shaping_gamma,
    zero_terminal,
    alpha,
    gamma,
    epsilons,
    planning_steps,
    rng,
    record_episodes,
    q,
    max_table,
    model_r,
    model_next,
    model_term,
    seen_s,
    seen_a,
    n_seen,
    env_ret,
    shaped_ret,
    flags_out,
    steps_out,
    entries,
    visited_s,
    visited_z,
):  # pragma: no cover - compiled
    n_episodes = epsilons.shape[0]
    n_actions = q.shape[1]
    ties = np.empty(n_actions, dtype=np.int64)
    n_masks = 1 << n_flags
    popcount = np.zeros(n_masks, dtype=np.int64)
    for m in range(1, n_masks):
        popcount[m] = popcount[m >> 1] + (m & 1)

    for ep in range(n_episodes):
        eps = epsilons[ep]
        record = ep < record_episodes
        cell = start_cell
        mask = 0
        f = flag_of_cell[cell]
        if f >= 0:
            mask |= 1 << f
        s = (cell << n_flags) | mask
        z = (area_of_cell[cell] << n_flags) | mask
        phi, last = _potential(z, 0.0, plan_step, plan_weight, strict, use_plan, static_phi, max_table)
        if record:
            entries[z] += 1
            visited_s[s] = True
            visited_z[z] = True
        a = _select(q, s, eps, rng, ties)
        g_env = 0.0
        g_shaped = 0.0
        t = 0
        while True:
            cell = next_cell[cell, a]
            f = flag_of_cell[cell]
            if f >= 0:
                mask |= 1 << f
            s2 = (cell << n_flags) | mask
            z2 = (area_of_cell[cell] << n_flags) | mask
            t += 1
            terminated = cell == goal_cell
            r_env = FLAG_REWARD * popcount[mask] if terminated else 0.0
            phi2, last = _potential(z2, last, plan_step, plan_weight, strict, use_plan, static_phi, max_table)
            phi_f = 0.0 if (terminated and zero_terminal) else phi2
            r = r_env + (shaping_gamma * phi_f - phi)
            g_env += r_env
            g_shaped += r
            if record:
                if z2 != z:
                    entries[z2] += 1
                visited_s[s2] = True
                visited_z[z2] = True
            truncated = t >= max_steps
            if dyna:
                target = r if terminated else r + gamma * _max_row(q, s2)
                q[s, a] += alpha * (target - q[s, a])
                if model_next[s, a] < 0:
                    seen_s[n_seen] = s
                    seen_a[n_seen] = a
                    n_seen += 1
                model_r[s, a] = r
                model_next[s, a] = s2
                model_term[s, a] = terminated
                for _ in range(planning_steps):
                    i = int(rng.random() * n_seen)
                    x = seen_s[i]
                    y = seen_a[i]
                    x2 = model_next[x, y]
                    tr = model_r[x, y] if model_term[x, y] else model_r[x, y] + gamma * _max_row(q, x2)
                    q[x, y] += alpha * (tr - q[x, y])
                if terminated or truncated:
                    break
                a = _select(q, s2, eps, rng, ties)
            else:
                if terminated:
                    q[s, a] += alpha * (r - q[s, a])
                    break
                a2 = _select(q, s2, eps, rng, ties)
                q[s, a] += alpha * (r + gamma * q[s2, a2] - q[s, a])
                if truncated:
                    break
                a = a2
            s = s2
            z = z2
            phi = phi2
        env_ret[ep] = g_env
        shaped_ret[ep] = g_shaped
        flags_out[ep] = popcount[mask]
        steps_out[ep] = t
    return n_seen


# --------------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------------


def run_engine(
    world: World,
    shaping: Shaping | None,
    learner: Learner,
    episodes: int | np.ndarray,
    rng: np.random.Generator | int,
    *,
    record_episodes: int = 0,
    state: EngineState | None = None,
) -> EngineResult:
    """Run one learning run (or a chunk of one) in compiled code.

    Args:
        world: the maze arrays.
        shaping: the potential tables; ``None`` for no shaping.
        learner: SARSA or Dyna-Q parameters.
        episodes: the number of episodes (epsilon linear from ``learner.eps_start`` to
            ``learner.eps_end``, as :func:`planshape.agents.epsilon_array`), or an explicit
            ``float64`` array of per-episode epsilons (e.g. a slice of the full schedule when
            running a run in chunks).
        rng: a :class:`numpy.random.Generator` (its state advances, as in the generic path)
            or a seed.
        record_episodes: record visits during the first this-many episodes of this call.
        state: carry-over learner state from a previous call; ``None`` starts fresh.

    Returns:
        An :class:`EngineResult`.
    """
    rng = check_rng(rng)
    if isinstance(episodes, int | np.integer):
        if episodes < 1:
            raise ConfigurationError(f"episodes must be >= 1, got {episodes}")
        epsilons = epsilon_array(int(episodes), learner.eps_start, learner.eps_end)
    else:
        epsilons = np.ascontiguousarray(episodes, dtype=np.float64)
        if epsilons.ndim != 1 or epsilons.size < 1:
            raise ConfigurationError("an explicit epsilon schedule must be a non-empty 1-d array")
    shaping = Shaping(plan_weight=0.0) if shaping is None else shaping
    plan, static, use_plan = shaping.tables(world.n_abstract)
    dyna = learner.kind == "dyna_q"
    if state is None:
        state = EngineState.fresh(world, with_model=dyna)
    elif state.q.shape != (world.n_states, world.n_actions) or state.max_table.shape != (world.n_abstract,):
        raise ConfigurationError("the carried-over EngineState does not fit this world")
    if dyna and state.model_next.shape != state.q.shape:
        raise ConfigurationError("Dyna-Q needs an EngineState with a model (EngineState.fresh(world, True))")
    n = epsilons.size
    env_ret = np.zeros(n, dtype=np.float64)
    shaped_ret = np.zeros(n, dtype=np.float64)
    flags = np.zeros(n, dtype=np.int32)
    steps = np.zeros(n, dtype=np.int64)
    rec = max(0, int(record_episodes))
    entries = np.zeros(world.n_abstract if rec else 0, dtype=np.int64)
    visited_s = np.zeros(world.n_states if rec else 0, dtype=np.bool_)
    visited_z = np.zeros(world.n_abstract if rec else 0, dtype=np.bool_)
    state.n_seen = int(
        _run_kernel(
            dyna,
            world.next_cell,
            world.flag_of_cell,
            world.area_of_cell,
            np.int64(world.start_cell),
            np.int64(world.goal_cell),
            np.int64(world.n_flags),
            np.int64(world.max_episode_steps),
            plan,
            float(shaping.plan_weight),
            bool(shaping.strict),
            use_plan,
            static,
            float(shaping.gamma),
            bool(shaping.zero_terminal),
            float(learner.alpha),
            float(learner.gamma),
            epsilons,
            np.int64(learner.planning_steps if dyna else 0),
            rng,
            np.int64(rec),
            state.q,
            state.max_table,
            state.model_reward,
            state.model_next,
            state.model_terminal,
            state.seen_state,
            state.seen_action,
            np.int64(state.n_seen),
            env_ret,
            shaped_ret,
            flags,
            steps,
            entries,
            visited_s,
            visited_z,
        )
    )
    visits = None
    if rec:
        visits = VisitRecord(
            episodes=min(rec, n), entries=entries, visited_states=visited_s, visited_abstract=visited_z
        )
    return EngineResult(
        env_return=env_ret, shaped_return=shaped_ret, flags=flags, steps=steps, state=state, visits=visits
    )


def bench_engine(
    world: World,
    shaping: Shaping | None = None,
    *,
    kinds: tuple[LearnerKind, ...] = ("sarsa", "dyna_q"),
    episodes: int = 200,
    planning_steps: int = DEFAULT_PLANNING_STEPS,
    seed: int = 0,
    repeats: int = 3,
) -> dict[str, float]:
    """Steps per second of the compiled engine, compile time excluded.

    Each learner is warmed up on a 2-episode run (compiles or loads the cache), then timed
    on ``repeats`` fresh runs of ``episodes`` episodes; the best run counts.

    Args:
        world: the maze to run on.
        shaping: the potential (``None``: no shaping).
        kinds: learners to measure.
        episodes: episodes per timed run (epsilon follows the paper's schedule over them).
        planning_steps: Dyna-Q's ``n``.
        seed: rng seed of each timed run.
        repeats: timed runs per learner.

    Returns:
        ``{kind: real environment steps per second}``.
    """
    out: dict[str, float] = {}
    for kind in kinds:
        learner = Learner(kind=kind, planning_steps=planning_steps)
        run_engine(world, shaping, learner, 2, np.random.default_rng(seed))
        best = 0.0
        for _ in range(max(1, repeats)):
            t0 = time.perf_counter()
            res = run_engine(world, shaping, learner, episodes, np.random.default_rng(seed))
            dt = time.perf_counter() - t0
            best = max(best, float(res.steps.sum()) / dt)
        out[kind] = best
    return out
