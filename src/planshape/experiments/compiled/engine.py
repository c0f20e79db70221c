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
random-number contract of :mod:`planshape.agents.common` (every draw is the generator's next
``random()``, and the passed generator's state advances). For a generator on NumPy's
``PCG64`` (``np.random.default_rng``'s) the kernel steps a copy of the PCG64 state itself, in
registers, and writes it back at the end; the stream is NumPy's, draw for draw. Any other bit
generator is drawn through numba's ``Generator.random``, NumPy's own code.
``Learner.q_init`` fills a fresh Q table; ``Learner.tie_break="first"`` takes the lowest
greedy action without a draw (``"random"``, the default, is the contract's uniform
tie-break). With the defaults every number is what it was before these options.

Dyna-Q's model and the old kernel
    Until issue 10 the model was three ``[s, a]`` tables (reward, next state, terminal) plus
    two ``seen`` lists of states and actions; a planning update read ``seen_state[i]``,
    ``seen_action[i]``, then the three tables at ``[x, y]``. The kernel now keeps one 16-byte
    record per seen pair (:data:`MODEL_DTYPE`: the pair's flat index into Q, the successor
    row's flat index or -1 for a terminal step, reward) in first-seen order, and an ``int32``
    index from pair to record, so an update touches one record and two rows of Q instead of
    five arrays. The semantics are the old kernel's, unchanged: the same draws
    (``i = int(rng.random() * n_seen)`` per update, after the real backup and the model write,
    before the next action), the same pairs in the same order, the same float expressions
    (``Q[x, y] += alpha * ((r if term else r + gamma * max_b Q[x', b]) - Q[x, y])``, the row
    maximum a scan in action order), so runs are bit-identical to the old kernel's (checked
    on 2000-episode runs of both learners, and by the golden numbers in the tests). Speed
    (Dyna-Q, n = 20, flag maze, CPU time): the old kernel ~350 ns per real step, this one
    ~120 ns; where it comes from is noted at each kernel. Tried and not kept: a cached row
    maximum, a pairwise row maximum, drawing a step's n indices into a buffer first.

Truncation
    ``EngineResult.truncated[e]`` is true when episode ``e`` was cut at ``max_episode_steps``
    without reaching the goal; an episode that reaches the goal on the last allowed step is
    terminated, not truncated, though its ``steps`` equal the cap.

Visit recorder (first ``record_episodes`` episodes of a call)
    ``entries[z]`` counts how often abstract state ``z`` was entered: once for the start
    state at each reset, then once per step whose ``z'`` differs from the previous ``z``.
    ``visited_states`` / ``visited_abstract`` mark the distinct low-level / abstract states
    seen (start states included).

Transition counter (``count_transitions=True``, issue 14)
    Every step from abstract ``z`` to ``z'`` adds one to ``z_steps[z]`` and, when ``z' != z``,
    to ``transitions[z, z']``: the evidence knowledge revision reads
    (:mod:`planshape.experiments.compiled.revise`); and each episode's last abstract state goes
    to ``end_z[e]`` (goal revision's evidence, with ``env_return`` and ``truncated``). It only
    writes its own arrays, so the run is the same with it on or off; off, it is one untaken
    branch per step and one per episode.

Chunks
    A run of ``E`` episodes made as several calls, each passing the previous call's ``state``,
    the same (advanced) generator and ``episode_offset`` / ``total_episodes = E`` (or the
    matching slice of the schedule as an explicit array), is bit-identical to one call.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from planshape.agents.common import (
    DEFAULT_ALPHA,
    DEFAULT_EPS_END,
    DEFAULT_EPS_START,
    DEFAULT_GAMMA,
    TieBreak,
    check_q_init,
    check_rng,
    check_tie_break,
    epsilon_array,
    linear_epsilon,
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
        q_init: the value every Q entry starts at (0 in the paper). With shaping, starting Q at
            ``c`` is like adding a constant ``c`` to every state's potential (Wiewiora 2003).
        tie_break: greedy ties: ``"random"`` (uniform, one draw when ``k > 1`` actions tie; the
            paper's reading and the default) or ``"first"`` (the lowest action index, no draw).
            See :mod:`planshape.agents.common` for the random-number contract.

    Raises:
        ConfigurationError: an unknown kind or tie-break, a negative ``planning_steps`` or a
            non-finite ``q_init``.
    """

    kind: LearnerKind = "sarsa"
    alpha: float = DEFAULT_ALPHA
    gamma: float = DEFAULT_GAMMA
    eps_start: float = DEFAULT_EPS_START
    eps_end: float = DEFAULT_EPS_END
    planning_steps: int = DEFAULT_PLANNING_STEPS
    q_init: float = 0.0
    tie_break: TieBreak = "random"

    def __post_init__(self) -> None:
        if self.kind not in ("sarsa", "dyna_q"):
            raise ConfigurationError(f"learner kind must be 'sarsa' or 'dyna_q', got {self.kind!r}")
        if self.planning_steps < 0:
            raise ConfigurationError(f"planning_steps must be >= 0, got {self.planning_steps}")
        object.__setattr__(self, "q_init", check_q_init(self.q_init))
        object.__setattr__(self, "tie_break", check_tie_break(self.tie_break))


#: One entry of Dyna-Q's compact model (16 bytes, one per seen pair, in first-seen order):
#: ``pair = s * n_actions + a`` (the pair's flat index into Q), ``next`` the flat index of the
#: successor's first Q entry, ``s' * n_actions`` (-1 when the step terminated), and ``reward``
#: the reward the agent received. Flat indices, not ``(s, a)``, so that a planning update reads
#: Q without decoding or multiplying.
MODEL_DTYPE = np.dtype([("pair", np.int32), ("next", np.int32), ("reward", np.float64)], align=True)


@dataclass
class EngineState:
    """What a learner carries between calls: Q, Fig. 1's Max table and Dyna-Q's model.

    Pass it back to :func:`run_engine` to continue a run in chunks (e.g. for progress
    reports); the rng must then also be the same, advanced generator.

    Attributes:
        q: ``float64[n_states, n_actions]``, C-contiguous, the Q table.
        max_table: ``float64[n_abstract]``, Fig. 1's ``Max``.
        model: :data:`MODEL_DTYPE` ``[n_states * n_actions]``; ``model[:n_seen]`` is Dyna-Q's model,
            entry ``i`` for the ``i``-th pair experienced (empty for SARSA).
        model_index: ``int32[n_states * n_actions]``, the model entry of pair ``s * n_actions + a``,
            -1 while the pair has not been experienced (empty for SARSA).
        n_seen: number of experienced pairs.
    """

    q: np.ndarray
    max_table: np.ndarray
    model: np.ndarray
    model_index: np.ndarray
    n_seen: int = 0

    @classmethod
    def fresh(cls, world: World, with_model: bool, q_init: float = 0.0) -> EngineState:
        """Q filled with ``q_init``, Max with 0; an empty model (allocated only if ``with_model``).

        Raises:
            ConfigurationError: ``q_init`` is not finite, or the model would not fit its int32 indices.
        """
        ns, na = world.n_states, world.n_actions
        q_init = check_q_init(q_init)
        slots = ns * na if with_model else 0
        if slots > 2**31:
            raise ConfigurationError(
                f"Dyna-Q's model indexes state-action pairs with int32; this world has {slots} "
                f"({ns} states x {na} actions), at most 2**31: use a smaller world"
            )
        return cls(
            q=np.full((ns, na), q_init, dtype=np.float64),
            max_table=np.zeros(world.n_abstract, dtype=np.float64),
            model=np.zeros(slots, dtype=MODEL_DTYPE),
            model_index=np.full(slots, -1, dtype=np.int32),
        )

    def model_arrays(self, n_actions: int) -> dict[str, np.ndarray]:
        """The model of the seen pairs as plain arrays, in first-seen order.

        Returns ``{"state", "action", "next", "reward", "terminal"}``, each of length ``n_seen``
        (``next`` is the successor state, -1 for a terminal step).
        """
        m = self.model[: self.n_seen]
        pair = m["pair"].astype(np.int64)
        nxt = m["next"].astype(np.int64)
        terminal = nxt < 0
        return {
            "state": pair // n_actions,
            "action": pair % n_actions,
            "next": np.where(terminal, -1, nxt // n_actions),
            "reward": m["reward"].copy(),
            "terminal": terminal,
        }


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
        truncated: ``bool[E]``, the episode was cut at ``world.max_episode_steps`` (planshape's
            safeguard, not the paper's) without reaching the goal. An episode that reaches the
            goal on exactly the last allowed step has ``steps == max_episode_steps`` but is not
            truncated, so count cut episodes with this array, not from ``steps``.
        state: final :class:`EngineState` (``state.q`` is the Q table).
        visits: the :class:`VisitRecord`, or ``None`` if not requested.
        transitions: with ``count_transitions``, ``int64[n_abstract, n_abstract]``: entry
            ``[z, z']`` (``z != z'``) counts the steps of this call from abstract state ``z`` to
            ``z'`` (the diagonal is 0); else ``None``.
        z_steps: with ``count_transitions``, ``int64[n_abstract]``, the time steps spent in each
            ``z`` (one per step taken from it, self-transitions included; so ``z_steps[z] -
            transitions[z].sum()`` steps stayed in ``z``); else ``None``. Both count every step
            as :func:`planshape.planning.revision.observe_info` does on the generic path.
        end_z: with ``count_transitions``, ``int64[E]``, the abstract id of each episode's last
            state (the goal's area with the flags taken, for a terminated episode; wherever the
            cap found it, for a truncated one); else ``None``.
        end_counts: with ``count_transitions``, ``int64[n_abstract]``, the terminated episodes (not
            truncated) that ended in each ``z``; else ``None``.
    """

    env_return: np.ndarray
    shaped_return: np.ndarray
    flags: np.ndarray
    steps: np.ndarray
    truncated: np.ndarray
    state: EngineState
    visits: VisitRecord | None = field(default=None)
    transitions: np.ndarray | None = field(default=None, repr=False)
    z_steps: np.ndarray | None = field(default=None, repr=False)
    end_z: np.ndarray | None = field(default=None, repr=False)
    end_counts: np.ndarray | None = field(default=None, repr=False)

    @property
    def q(self) -> np.ndarray:
        """The final Q table."""
        return self.state.q


# --------------------------------------------------------------------------------------------
# Kernels
# --------------------------------------------------------------------------------------------


# Numba adds a negative-index wrap-around to every array access with a signed index; an
# unsigned one skips it. Every index below is known to be >= 0 and is cast with _ix at the
# access (the arithmetic stays in int64: uint64 mixed with int64 would promote to float64).
# Q and next_cell are used flat (s * n_actions + a) for the same reason. In a microbenchmark of
# the planning update (CPU time, flag-maze model): 7.2 ns, 5.7 with flat indices, 5.2 unsigned.
_ix = np.uint64

# The helpers the kernel calls every step are compiled without numba's reference counting
# (_nrt=False; they allocate nothing): with it, every call increfs and decrefs each array
# argument, atomic operations that cost 24 ns of a 162 ns Dyna-Q step (n = 20) and 20 ns of
# a 43 ns SARSA step. numba rejects unknown options, so a numba without _nrt fails at import.
_hot = njit(cache=True, nogil=True, _nrt=False)

# NumPy's PCG64, inlined. numba's Generator.random() calls NumPy's C next_double through a
# pointer, with the 128-bit state in memory: ~1 ns more per draw than the same arithmetic kept
# in registers, and Dyna-Q draws 21+ times per step (138 -> 119 ns a step, n = 20). When the
# generator's bit generator is exactly np.random.PCG64 (default_rng's), run_engine copies its
# state into ``pcg`` (uint64[4]: state high, low, increment high, low), the kernel steps it as
# NumPy does, and run_engine writes the state back, so the stream and the generator's final
# state are NumPy's own (tests/experiments/compiled/test_engine.py compares them draw by
# draw). Any other bit generator gets an empty ``pcg`` and the kernel calls rng.random().
_PCG_MULT = 0x2360ED051FC65DA44385DF649FCCF645  # PCG_DEFAULT_MULTIPLIER_128 of numpy/random/src/pcg64


@intrinsic
def _pcg_step(typingctx, hi, lo, inc_hi, inc_lo):  # pragma: no cover - compiled
    # state = state * MULT + inc (mod 2**128) on the two 64-bit halves; numba has no 128-bit int.
    sig = types.UniTuple(types.uint64, 2)(types.uint64, types.uint64, types.uint64, types.uint64)

    def codegen(context, builder, signature, args):
        i128 = ir.IntType(128)
        i64 = ir.IntType(64)

        def join(high, low):
            return builder.or_(builder.shl(builder.zext(high, i128), ir.Constant(i128, 64)), builder.zext(low, i128))

        state = builder.add(builder.mul(join(args[0], args[1]), ir.Constant(i128, _PCG_MULT)), join(args[2], args[3]))
        new_hi = builder.trunc(builder.lshr(state, ir.Constant(i128, 64)), i64)
        new_lo = builder.trunc(state, i64)
        return context.make_tuple(builder, signature.return_type, (new_hi, new_lo))

    return sig, codegen


@njit(inline="always")
def _pcg_double(hi, lo, inc_hi, inc_lo):  # pragma: no cover - compiled
    # NumPy's pcg64_next_double: step, XSL-RR output of the new state, top 53 bits / 2**53.
    hi, lo = _pcg_step(hi, lo, inc_hi, inc_lo)
    x = hi ^ lo
    rot = hi >> np.uint64(58)
    out = (x >> rot) | (x << ((np.uint64(64) - rot) & np.uint64(63)))
    return np.float64(out >> np.uint64(11)) * (1.0 / 9007199254740992.0), hi, lo


@njit(inline="always")
def _random(rng, pcg):  # pragma: no cover - compiled
    # rng.random(), through the inlined PCG64 when run_engine handed over its state in pcg.
    # (Passing rng=None instead, so that numba drops the untaken branch at compile time, was
    # within +-4 %, the spread between two copies of identical code: not kept.)
    if pcg.shape[0] == 0:
        return rng.random()
    u, hi, lo = _pcg_double(pcg[0], pcg[1], pcg[2], pcg[3])
    pcg[0] = hi
    pcg[1] = lo
    return u


def _pcg_state(rng: np.random.Generator) -> np.ndarray:
    """The kernel's copy of ``rng``'s PCG64 state (see ``_PCG_MULT``), empty for other bit generators."""
    bg = rng.bit_generator
    if type(bg) is not np.random.PCG64:
        return np.empty(0, dtype=np.uint64)
    st = bg.state["state"]
    m = (1 << 64) - 1
    return np.array([st["state"] >> 64, st["state"] & m, st["inc"] >> 64, st["inc"] & m], dtype=np.uint64)


def _pcg_write_back(rng: np.random.Generator, pcg: np.ndarray) -> None:
    # Advance rng to where the kernel's draws left it (has_uint32/uinteger are untouched by doubles).
    if pcg.size:
        full = rng.bit_generator.state
        full["state"]["state"] = (int(pcg[0]) << 64) | int(pcg[1])
        rng.bit_generator.state = full


@_hot
def _select(q, b, n_actions, eps, rng, pcg, ties):  # pragma: no cover - compiled
    # Same draw order as planshape.agents.common.epsilon_greedy (tie_break="random").
    # q is the flat Q table, b = s * n_actions the row's first index.
    if _random(rng, pcg) < eps:
        return int(_random(rng, pcg) * n_actions)
    best = q[_ix(b)]
    k = 1
    ties[0] = 0
    for a in range(1, n_actions):
        v = q[_ix(b + a)]
        if v > best:
            best = v
            k = 1
            ties[0] = a
        elif v == best:
            ties[_ix(k)] = a
            k += 1
    if k == 1:
        return ties[0]
    return ties[_ix(int(_random(rng, pcg) * k))]


@_hot
def _select_first(q, b, n_actions, eps, rng, pcg):  # pragma: no cover - compiled
    # tie_break="first": the lowest greedy action, no draw for the tie. A separate function
    # rather than a flag inside _select: the flag cost that hot function ~30 ns per call.
    if _random(rng, pcg) < eps:
        return int(_random(rng, pcg) * n_actions)
    best = q[_ix(b)]
    first = 0
    for a in range(1, n_actions):
        v = q[_ix(b + a)]
        if v > best:
            best = v
            first = a
    return first


@_hot
def _potential(z, last, plan_step, plan_weight, strict, use_plan, static_phi, max_table):  # pragma: no cover
    # Fig. 1; returns (Phi, new last). max_table is updated in place.
    value = 0.0
    if use_plan:
        st = plan_step[_ix(z)]
        if st >= 0:
            last = float(st)
            value = last
        elif not strict:
            m = max_table[_ix(z)]
            if last > m:
                max_table[_ix(z)] = last
                value = last
            else:
                last = m
                value = m
    return plan_weight * value + static_phi[_ix(z)], last


@_hot
def _max_row(q, b, n_actions):  # pragma: no cover - compiled
    # max_a q[b + a], scanned in action order (the first maximal value wins, as before).
    best = q[_ix(b)]
    for a in range(1, n_actions):
        v = q[_ix(b + a)]
        best = v if v > best else best
    return best


@njit(inline="always")
def _plan_update(q, model, i, alpha, gamma, n_actions):  # pragma: no cover - compiled
    # One simulated update from model entry i, the old kernel's float expressions.
    e = model[_ix(i)]
    p = _ix(e.pair)
    x2 = e.next
    tr = e.reward if x2 < 0 else e.reward + gamma * _max_row(q, x2, n_actions)
    q[p] += alpha * (tr - q[p])


@_hot
def _planning(q, model, n_seen, rng, pcg, steps, alpha, gamma, n_actions):  # pragma: no cover - compiled
    # Dyna-Q's simulated updates, one draw each (i = int(u * n_seen)). A function of its own
    # (not inlined into the kernel): the loop's values then stay in registers. With the PCG64
    # state in locals for the whole loop, not in pcg between draws.
    if pcg.shape[0] == 0:
        for _ in range(steps):
            _plan_update(q, model, int(rng.random() * n_seen), alpha, gamma, n_actions)
        return
    hi = pcg[0]
    lo = pcg[1]
    inc_hi = pcg[2]
    inc_lo = pcg[3]
    for _ in range(steps):
        u, hi, lo = _pcg_double(hi, lo, inc_hi, inc_lo)
        _plan_update(q, model, int(u * n_seen), alpha, gamma, n_actions)
    pcg[0] = hi
    pcg[1] = lo


@_hot
def _planning8(q, model, n_seen, rng, pcg, steps, alpha, gamma):  # pragma: no cover - compiled
    # _planning for 8 actions (the flag maze): with the count a constant the row maximum is
    # unrolled. These two functions took a Dyna-Q step (n = 20) from 182 to 162 ns.
    if pcg.shape[0] == 0:
        for _ in range(steps):
            _plan_update(q, model, int(rng.random() * n_seen), alpha, gamma, 8)
        return
    hi = pcg[0]
    lo = pcg[1]
    inc_hi = pcg[2]
    inc_lo = pcg[3]
    for _ in range(steps):
        u, hi, lo = _pcg_double(hi, lo, inc_hi, inc_lo)
        _plan_update(q, model, int(u * n_seen), alpha, gamma, 8)
    pcg[0] = hi
    pcg[1] = lo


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
    tie_random,
    rng,
    pcg,
    record_episodes,
    n_actions,
    q,
    max_table,
    model,
    model_index,
    n_seen,
    env_ret,
    shaped_ret,
    flags_out,
    steps_out,
    truncated_out,
    entries,
    visited_s,
    visited_z,
    count,
    trans,
    z_steps,
    end_z,
    end_counts,
    stop_count,
    stop_steps,
    stop_ends,
):  # pragma: no cover - compiled
    # next_cell and q are flat (cell * n_actions + a, s * n_actions + a); trans is flat
    # (z * n_abstract + z'), written only when count is set, as end_z (one entry per episode) and
    # end_counts (terminated episodes per last state). With stop_count / stop_steps / stop_ends > 0
    # the call ends after the episode in which a count reached one of them (new evidence).
    n_episodes = epsilons.shape[0]
    n_z = z_steps.shape[0]
    ties = np.empty(n_actions, dtype=np.int64)
    n_masks = 1 << n_flags
    popcount = np.zeros(n_masks, dtype=np.int64)
    for m in range(1, n_masks):
        popcount[m] = popcount[m >> 1] + (m & 1)

    evidence = False
    done = n_episodes
    for ep in range(n_episodes):
        eps = epsilons[ep]
        record = ep < record_episodes
        cell = start_cell
        mask = 0
        f = flag_of_cell[_ix(cell)]
        if f >= 0:
            mask |= 1 << f
        s = (cell << n_flags) | mask
        z = (area_of_cell[_ix(cell)] << n_flags) | mask
        phi, last = _potential(z, 0.0, plan_step, plan_weight, strict, use_plan, static_phi, max_table)
        if record:
            entries[_ix(z)] += 1
            visited_s[_ix(s)] = True
            visited_z[_ix(z)] = True
        b = s * n_actions
        if tie_random:
            a = _select(q, b, n_actions, eps, rng, pcg, ties)
        else:
            a = _select_first(q, b, n_actions, eps, rng, pcg)
        g_env = 0.0
        g_shaped = 0.0
        t = 0
        terminated = False
        while True:
            cell = next_cell[_ix(cell * n_actions + a)]
            f = flag_of_cell[_ix(cell)]
            if f >= 0:
                mask |= 1 << f
            s2 = (cell << n_flags) | mask
            z2 = (area_of_cell[_ix(cell)] << n_flags) | mask
            b2 = s2 * n_actions
            t += 1
            terminated = cell == goal_cell
            r_env = FLAG_REWARD * popcount[_ix(mask)] if terminated else 0.0
            phi2, last = _potential(z2, last, plan_step, plan_weight, strict, use_plan, static_phi, max_table)
            phi_f = 0.0 if (terminated and zero_terminal) else phi2
            r = r_env + (shaping_gamma * phi_f - phi)
            g_env += r_env
            g_shaped += r
            if record:
                if z2 != z:
                    entries[_ix(z2)] += 1
                visited_s[_ix(s2)] = True
                visited_z[_ix(z2)] = True
            if count:
                z_steps[_ix(z)] += 1
                if z_steps[_ix(z)] == stop_steps:
                    evidence = True
                if z2 != z:
                    trans[_ix(z * n_z + z2)] += 1
                    if trans[_ix(z * n_z + z2)] == stop_count:
                        evidence = True
            truncated = t >= max_steps
            sa = _ix(b + a)
            if dyna:
                target = r if terminated else r + gamma * _max_row(q, b2, n_actions)
                q[sa] += alpha * (target - q[sa])
                i = model_index[sa]
                if i < 0:
                    i = n_seen
                    model_index[sa] = i
                    model[_ix(i)].pair = b + a
                    n_seen += 1
                entry = model[_ix(i)]
                entry.next = -1 if terminated else b2
                entry.reward = r
                if n_actions == 8:
                    _planning8(q, model, n_seen, rng, pcg, planning_steps, alpha, gamma)
                else:
                    _planning(q, model, n_seen, rng, pcg, planning_steps, alpha, gamma, n_actions)
                if terminated or truncated:
                    break
                if tie_random:
                    a = _select(q, b2, n_actions, eps, rng, pcg, ties)
                else:
                    a = _select_first(q, b2, n_actions, eps, rng, pcg)
            else:
                if terminated:
                    q[sa] += alpha * (r - q[sa])
                    break
                if tie_random:
                    a2 = _select(q, b2, n_actions, eps, rng, pcg, ties)
                else:
                    a2 = _select_first(q, b2, n_actions, eps, rng, pcg)
                q[sa] += alpha * (r + gamma * q[_ix(b2 + a2)] - q[sa])
                if truncated:
                    break
                a = a2
            s = s2
            b = b2
            z = z2
            phi = phi2
        env_ret[ep] = g_env
        shaped_ret[ep] = g_shaped
        flags_out[ep] = popcount[_ix(mask)]
        steps_out[ep] = t
        truncated_out[ep] = not terminated
        if count:
            # z2, not z: the loop breaks before z = z2, and z2 is the state the episode ended in.
            end_z[ep] = z2
            if terminated:
                end_counts[_ix(z2)] += 1
                if end_counts[_ix(z2)] == stop_ends:
                    evidence = True
        if evidence:
            done = ep + 1
            break
    return n_seen, done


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
    count_transitions: bool = False,
    episode_offset: int = 0,
    total_episodes: int | None = None,
    counts: tuple[np.ndarray, np.ndarray] | None = None,
    stop_at: tuple[int, int] | None = None,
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
        state: carry-over learner state from a previous call; ``None`` starts fresh (Q at
            ``learner.q_init``). A carried-over Q keeps its values; ``q_init`` only fills a fresh one.
        count_transitions: count the abstract transitions of this call into
            ``EngineResult.transitions``, ``EngineResult.z_steps`` and ``EngineResult.end_z`` (see
            :class:`EngineResult`);
            the run itself (returns, Q, draws) is the same with or without.
        episode_offset: with an int ``episodes``, the index of this call's first episode in a
            run of ``total_episodes`` episodes: the call runs episodes ``episode_offset`` to
            ``episode_offset + episodes - 1`` of that run's linear schedule, so a run made of
            chunks (each passing the previous call's ``state`` and the same generator) is the
            run made in one call. Ignored (must be 0) with an explicit schedule.
        total_episodes: the length of the whole run's schedule (default: ``episode_offset +
            episodes``, which with ``episode_offset=0`` is the call's own length, as before).
        counts: ``(transitions, z_steps, end_counts)`` arrays (``int64[n_abstract, n_abstract]``,
            ``int64[n_abstract]`` and ``int64[n_abstract]``, C-contiguous) to add this call's counts
            to, instead of fresh zeros: the counts of a whole run made in calls. Implies
            ``count_transitions``; the result's ``transitions``, ``z_steps`` and ``end_counts`` are
            these arrays.
        stop_at: ``(min_count, attempts, min_ends)``: end the call after the first episode in which
            a change ``z -> z'`` reaches ``min_count`` in the counts, the steps in some ``z`` reach
            ``attempts``, or the terminated episodes ending in some ``z`` reach ``min_ends`` (the
            moments new evidence for knowledge revision arrives; 0 turns each off). The result then
            holds the episodes run, fewer than asked; a next call with the state, the generator and
            the rest of the schedule continues the run bit-identically. Implies ``count_transitions``.

    Returns:
        An :class:`EngineResult`.
    """
    rng = check_rng(rng)
    if isinstance(episodes, int | np.integer):
        if episodes < 1:
            raise ConfigurationError(f"episodes must be >= 1, got {episodes}")
        epsilons = _schedule(int(episodes), learner, episode_offset, total_episodes)
    else:
        if episode_offset or total_episodes is not None:
            raise ConfigurationError("episode_offset and total_episodes need an int episodes, not a schedule")
        epsilons = np.ascontiguousarray(episodes, dtype=np.float64)
        if epsilons.ndim != 1 or epsilons.size < 1:
            raise ConfigurationError("an explicit epsilon schedule must be a non-empty 1-d array")
    shaping = Shaping(plan_weight=0.0) if shaping is None else shaping
    plan, static, use_plan = shaping.tables(world.n_abstract)
    dyna = learner.kind == "dyna_q"
    if state is None:
        state = EngineState.fresh(world, with_model=dyna, q_init=learner.q_init)
    elif state.q.shape != (world.n_states, world.n_actions) or state.max_table.shape != (world.n_abstract,):
        raise ConfigurationError("the carried-over EngineState does not fit this world")
    if dyna and state.model_index.shape != (world.n_states * world.n_actions,):
        raise ConfigurationError("Dyna-Q needs an EngineState with a model (EngineState.fresh(world, True))")
    if state.q.dtype != np.float64 or not state.q.flags.c_contiguous:
        # The kernel works on a flat view of Q: a copy would leave state.q unchanged.
        raise ConfigurationError(
            f"EngineState.q must be a C-contiguous float64 array, got dtype {state.q.dtype}, "
            f"C-contiguous={state.q.flags.c_contiguous}: pass np.ascontiguousarray(q, dtype=np.float64)"
        )
    n = epsilons.size
    env_ret = np.zeros(n, dtype=np.float64)
    shaped_ret = np.zeros(n, dtype=np.float64)
    flags = np.zeros(n, dtype=np.int32)
    steps = np.zeros(n, dtype=np.int64)
    truncated = np.zeros(n, dtype=np.bool_)
    rec = max(0, int(record_episodes))
    entries = np.zeros(world.n_abstract if rec else 0, dtype=np.int64)
    visited_s = np.zeros(world.n_states if rec else 0, dtype=np.bool_)
    visited_z = np.zeros(world.n_abstract if rec else 0, dtype=np.bool_)
    count = bool(count_transitions) or counts is not None or stop_at is not None
    n_z = world.n_abstract
    if counts is None:
        trans = np.zeros(n_z * n_z if count else 0, dtype=np.int64)
        z_steps = np.zeros(n_z if count else 0, dtype=np.int64)
        end_counts = np.zeros(n_z if count else 0, dtype=np.int64)
    else:
        trans, z_steps, end_counts = _check_counts(counts, n_z)
    end_z = np.zeros(n if count else 0, dtype=np.int64)
    stop_count, stop_steps, stop_ends = _check_stop(stop_at)
    pcg = _pcg_state(rng)
    n_seen, done = _run_kernel(
        dyna,
        world.next_cell.reshape(-1),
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
        learner.tie_break == "random",
        rng,
        pcg,
        np.int64(rec),
        np.int64(world.n_actions),
        state.q.reshape(-1),
        state.max_table,
        state.model,
        state.model_index,
        np.int64(state.n_seen),
        env_ret,
        shaped_ret,
        flags,
        steps,
        truncated,
        entries,
        visited_s,
        visited_z,
        count,
        trans,
        z_steps,
        end_z,
        end_counts,
        np.int64(stop_count),
        np.int64(stop_steps),
        np.int64(stop_ends),
    )
    state.n_seen = int(n_seen)
    _pcg_write_back(rng, pcg)
    n = int(done)
    visits = None
    if rec:
        visits = VisitRecord(
            episodes=min(rec, n), entries=entries, visited_states=visited_s, visited_abstract=visited_z
        )
    return EngineResult(
        env_return=env_ret[:n],
        shaped_return=shaped_ret[:n],
        flags=flags[:n],
        steps=steps[:n],
        truncated=truncated[:n],
        state=state,
        visits=visits,
        transitions=trans.reshape(n_z, n_z) if count else None,
        z_steps=z_steps if count else None,
        end_z=end_z[:n] if count else None,
        end_counts=end_counts if count else None,
    )


def _check_counts(counts: Any, n_z: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # The kernel adds to flat views: a copy (wrong dtype or layout) would leave the caller's arrays unchanged.
    try:
        trans, z_steps, end_counts = counts
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"counts must be three arrays (transitions, z_steps, end_counts), got {counts!r:.80}"
        ) from None
    for name, a, shape in (("transitions", trans, (n_z, n_z)), ("z_steps", z_steps, (n_z,)),
                           ("end_counts", end_counts, (n_z,))):
        if not isinstance(a, np.ndarray) or a.dtype != np.int64 or a.shape != shape or not a.flags.c_contiguous:
            got = f"{a.dtype} {a.shape}" if isinstance(a, np.ndarray) else type(a).__name__
            raise ConfigurationError(f"counts: {name} must be a C-contiguous int64 array of shape {shape}, got {got}")
    return trans.reshape(-1), z_steps, end_counts


def _check_stop(stop_at: Any) -> tuple[int, int, int]:
    if stop_at is None:
        return 0, 0, 0
    try:
        min_count, attempts, min_ends = stop_at
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"stop_at must be three ints (min_count, attempts, min_ends), got {stop_at!r:.80}"
        ) from None
    for v in (min_count, attempts, min_ends):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 0:
            raise ConfigurationError(f"stop_at must hold three non-negative ints, got {stop_at!r}")
    return int(min_count), int(attempts), int(min_ends)


def _schedule(episodes: int, learner: Learner, offset: int, total: int | None) -> np.ndarray:
    # Episodes offset .. offset + episodes - 1 of the linear schedule over total episodes.
    if isinstance(offset, bool) or not isinstance(offset, int | np.integer) or offset < 0:
        raise ConfigurationError(f"episode_offset must be a non-negative int, got {offset!r}")
    offset = int(offset)
    total = offset + episodes if total is None else total
    if isinstance(total, bool) or not isinstance(total, int | np.integer) or total < offset + episodes:
        raise ConfigurationError(
            f"total_episodes must be an int >= episode_offset + episodes = {offset + episodes}, got {total!r}"
        )
    if offset == 0 and total == episodes:
        return epsilon_array(episodes, learner.eps_start, learner.eps_end)
    return np.array([linear_epsilon(i, int(total), learner.eps_start, learner.eps_end)
                     for i in range(offset, offset + episodes)], dtype=np.float64)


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
