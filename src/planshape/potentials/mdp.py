"""The abstract-MDP potentials of Section III-B (after Marthi 2007), and the path they imply.

The abstract state space is enumerated from z0 under the ground actions (bitsets, no
simulator calls). :class:`MDPPotential` (``mdp``) runs the value iteration of Eq. 4 with unit
transition costs, so that neighbouring states differ by one, and shifts it:
Φ(z) = ω·(d(z0) − d(z)), d being the abstract distance to the goal; states from which the
goal cannot be reached get the lowest potential, one below the lowest reachable-goal value.
:class:`MDPVIPotential` (``mdp-vi``) is the paper's text read literally: a reward on entering
the goal, a discount, and the value function used directly, Φ(z) = ω·R·γ^d(z).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from planshape.atoms import restrict
from planshape.errors import ConfigurationError, StateLimitError, UnsolvableError
from planshape.planning.search import BitTask, encode_task
from planshape.planning.task import Task
from planshape.potentials.base import Potential
from planshape.potentials.plan import PlanPotential

DEFAULT_STATE_LIMIT = 1_000_000


@dataclass
class AbstractSpace:
    """The abstract states reachable from z0, their transitions and goal distances.

    Attributes:
        task: the task enumerated.
        bits: the bitset of each state (index 0 is z0).
        successors: for each state, the indices of its successor states.
        actions: for each state, the ground-action names leading to those successors.
        distance: abstract distance to the goal (``inf`` where the goal is unreachable).
        predicates: the predicates :meth:`__iter__` projects states on (``None``: all fluents).
    """

    task: Task
    encoding: BitTask
    bits: list[int]
    successors: list[list[int]]
    actions: list[list[str]]
    distance: np.ndarray
    predicates: frozenset[str] | None = None

    def __len__(self) -> int:
        return len(self.bits)

    def state(self, i: int) -> frozenset[str]:
        """The fluent atoms of state ``i``."""
        return self.encoding.decode(self.bits[i])

    def __iter__(self) -> Iterator[frozenset[str]]:
        """The states, projected on :attr:`predicates`."""
        for i in range(len(self.bits)):
            yield restrict(self.state(i), self.predicates)

    def __contains__(self, z: object) -> bool:
        if not isinstance(z, frozenset):
            return False
        return any(s == z for s in self)


def enumerate_abstract_states(
    task: Task, predicates: Iterable[str] | None = None, *, max_states: int = DEFAULT_STATE_LIMIT
) -> AbstractSpace:
    """Enumerate the abstract states reachable from z0 and solve Eq. 4 on them.

    Args:
        task: the ground task.
        predicates: project the states on these predicates when iterating.
        max_states: refuse with :class:`~planshape.errors.StateLimitError` past this many states.

    Raises:
        StateLimitError: the reachable space is larger than ``max_states``.
    """
    if not isinstance(max_states, int) or max_states < 1:
        raise ConfigurationError(f"max_states must be a positive integer, got {max_states!r}")
    bt = encode_task(task)
    index = {bt.init: 0}
    bits = [bt.init]
    successors: list[list[int]] = []
    actions: list[list[str]] = []
    i = 0
    while i < len(bits):
        succ, acts = [], []
        for k, nxt in bt.successors(bits[i]):
            j = index.get(nxt)
            if j is None:
                if len(bits) >= max_states:
                    raise StateLimitError(
                        f"the abstract state space of {task.name} has more than {max_states} states; "
                        "raise max_states, use a coarser abstraction, or use a STRIPS plan potential, "
                        "which needs no enumeration"
                    )
                j = index[nxt] = len(bits)
                bits.append(nxt)
            if j != i:
                succ.append(j)
                acts.append(bt.actions[k].name)
        successors.append(succ)
        actions.append(acts)
        i += 1
    goal = np.array([bt.is_goal(b) for b in bits])
    distance = value_iteration(successors, goal)
    preds = None if predicates is None else frozenset(p.lower() for p in predicates)
    return AbstractSpace(task, bt, bits, successors, actions, distance, preds)


def value_iteration(successors: list[list[int]], goal: np.ndarray) -> np.ndarray:
    """Eq. 4, V(z) = max_z' [R + γV(z')] with R = −1 per transition, 0 at the goal, γ = 1.

    Returns the distances d(z) = −V(z) (``inf`` where no goal is reachable). Iterates
    synchronous sweeps until nothing changes, which takes as many sweeps as the longest
    shortest path.
    """
    n = len(successors)
    src = np.fromiter((i for i, s in enumerate(successors) for _ in s), dtype=np.int64)
    dst = np.fromiter((j for s in successors for j in s), dtype=np.int64)
    v = np.where(goal, 0.0, -np.inf)
    while True:
        best = np.full(n, -np.inf)
        if len(src):
            np.maximum.at(best, src, v[dst] - 1.0)
        new = np.where(goal, 0.0, best)
        if np.array_equal(new, v):
            return -v
        v = new


class _AbstractTablePotential(Potential):
    """A static potential given by one value per enumerated abstract state, times ω."""

    is_static = True
    scale: float = 1.0
    lowest: float = 0.0
    table: dict[frozenset[str], float]

    def _tabulate(self, space: AbstractSpace, values: np.ndarray, lowest: float) -> None:
        # Observed states are projections on the abstraction's predicates: several enumerated
        # states may share one, and it takes the highest of their values (optimistic).
        self.lowest = lowest
        table: dict[frozenset[str], float] = {}
        for i in range(len(space)):
            value = float(values[i]) if np.isfinite(values[i]) else lowest
            key = restrict(space.state(i), self.predicates)
            table[key] = max(table.get(key, -np.inf), value)
        self.table = table

    def __call__(self, z: frozenset[str]) -> float:
        """ω times the state's value (the lowest value for states outside the enumerated space)."""
        return self.scale * self.table.get(self.view(z), self.lowest)


class MDPPotential(_AbstractTablePotential):
    """Φ(z) = ω·(d(z0) − d(z)) from the abstract MDP (static: no memory).

    An observed state that projects onto several enumerated states takes the highest of
    their potentials; a state outside the enumerated space gets the lowest potential.
    """

    name = "mdp"

    def __init__(
        self,
        task: Task,
        *,
        scale: float = 1.0,
        predicates: Iterable[str] | None = None,
        max_states: int = DEFAULT_STATE_LIMIT,
        space: AbstractSpace | None = None,
    ) -> None:
        self.predicates = None if predicates is None else frozenset(p.lower() for p in predicates)
        self.space = space if space is not None else enumerate_abstract_states(task, max_states=max_states)
        d = self.space.distance
        d0 = d[0]
        if not np.isfinite(d0):
            raise UnsolvableError(f"the abstract MDP of {task.name} has no path from z0 to the goal")
        finite = d[np.isfinite(d)]
        self.scale = float(scale)
        self.d0 = float(d0)
        self._tabulate(self.space, d0 - d, float(d0 - finite.max() - 1.0))

    def __repr__(self) -> str:
        return f"MDPPotential({len(self.space)} states, d(z0)={self.d0:g}, scale={self.scale:g})"


def goal_value_iteration(
    successors: list[list[int]], goal: np.ndarray, reward: float, gamma: float
) -> np.ndarray:
    """Eq. 4 read literally: reward ``reward`` on entering the goal, discount ``gamma``, no other reward.

    Returns V with V(z) = ``reward`` at goal states (the value on entering them: the goal
    ends the abstract episode, so what follows it does not count) and
    V(z) = max_z' γ·V(z') elsewhere, 0 where no goal is reachable. On the deterministic
    abstract model this is V(z) = reward·γ^d(z), d the abstract distance to the goal.
    Synchronous sweeps from V = 0 until nothing changes: values only rise, and the sweep
    after the longest shortest path changes nothing, so the result is exact, not a tolerance.
    """
    n = len(successors)
    src = np.fromiter((i for i, s in enumerate(successors) for _ in s), dtype=np.int64)
    dst = np.fromiter((j for s in successors for j in s), dtype=np.int64)
    v = np.where(goal, float(reward), 0.0)
    while True:
        best = np.zeros(n)
        if len(src):
            np.maximum.at(best, src, gamma * v[dst])
        new = np.where(goal, float(reward), best)
        if np.array_equal(new, v):
            return v
        v = new


def _check_vi_parameters(reward: object, gamma: object) -> tuple[float, float]:
    from numbers import Real

    if isinstance(reward, bool) or not isinstance(reward, Real) or not np.isfinite(float(reward)) or reward <= 0:
        raise ConfigurationError(
            f"vi_reward (the reward on entering the abstract goal) must be a finite number > 0, got {reward!r}; "
            "the paper's reading is 100 (one flag), with which neighbours differ by about one"
        )
    if isinstance(gamma, bool) or not isinstance(gamma, Real) or not 0.0 < float(gamma) < 1.0:
        raise ConfigurationError(
            f"vi_gamma (the abstract MDP's discount) must be in (0, 1), got {gamma!r}; with 1 every state that "
            "reaches the goal has the same value and Φ guides nowhere. The paper's reading is 0.99"
        )
    return float(reward), float(gamma)


class MDPVIPotential(_AbstractTablePotential):
    """Section III-B read literally: Φ(z) = ω·V(z), V the abstract MDP's value function (static).

    The paper solves the abstract MDP by value iteration (Eq. 4, V(z) = max_z' [R_zz' + γV(z')])
    with a reward "given upon entering the abstract goal state" and a discount "chosen to
    make the difference in the value function between neighbouring states equal to one",
    and uses the value function "directly as the potential". Here R_zz' = ``vi_reward`` when z'
    is a goal state and 0 otherwise, the discount is ``vi_gamma``, and V counts the reward of
    entering a state in that state's value: V(goal) = ``vi_reward`` (the goal ends the abstract
    episode), V(z) = max_z' γ·V(z') elsewhere, so V(z) = R·γ^d(z) with d the abstract distance
    to the goal. (Eq. 4's own V, which pays R on the transition into the goal, is this V
    divided by γ on every non-goal state and 0 at the goal; the convention here keeps Φ rising
    all the way into the goal.) With the defaults R = 100 and γ = 0.99, R(1 − γ) = 1:
    neighbours on a shortest path differ by R(1 − γ)γ^k, about one (0.85 to 1 on the flag
    task, whose Φ ranges over about 85 to 100). States from which no goal is reachable get 0.

    Nothing is shifted: Φ(z0) = R·γ^d(z0), far from 0. ``relative=True`` gives
    Φ(z) = ω·(V(z) − V(z0)) instead, the same potential moved so that the start is 0 (the
    control of the level-effect experiment). An observed state that projects onto several
    enumerated states takes the highest of their values; a state outside the enumerated space
    gets the value of an unreachable one (0, or −V(z0) when relative).

    Args:
        task: the ground task.
        vi_reward: R, the reward on entering the abstract goal (finite, > 0).
        vi_gamma: γ_vi, the abstract MDP's discount, in (0, 1) (1 would make every state that
            reaches the goal worth R: no guidance).
        relative: subtract V(z0), so that Φ(z0) = 0.
        scale: ω.
        predicates: compare states on these predicates only.
        max_states: refuse to enumerate more abstract states than this.
        space: a precomputed :class:`AbstractSpace` of ``task``.

    Raises:
        ConfigurationError: a bad ``vi_reward`` or ``vi_gamma`` (the value is shown).
        UnsolvableError: z0 cannot reach the goal.
    """

    name = "mdp-vi"

    def __init__(
        self,
        task: Task,
        *,
        vi_reward: float = 100.0,
        vi_gamma: float = 0.99,
        relative: bool = False,
        scale: float = 1.0,
        predicates: Iterable[str] | None = None,
        max_states: int = DEFAULT_STATE_LIMIT,
        space: AbstractSpace | None = None,
    ) -> None:
        self.vi_reward, self.vi_gamma = _check_vi_parameters(vi_reward, vi_gamma)
        if not isinstance(relative, bool):
            raise ConfigurationError(f"relative must be True or False, got {relative!r}")
        self.relative = relative
        self.predicates = None if predicates is None else frozenset(p.lower() for p in predicates)
        self.space = space if space is not None else enumerate_abstract_states(task, max_states=max_states)
        goal = np.array([self.space.encoding.is_goal(b) for b in self.space.bits], dtype=bool)
        self.values = goal_value_iteration(self.space.successors, goal, self.vi_reward, self.vi_gamma)
        if not np.isfinite(self.space.distance[0]):
            raise UnsolvableError(f"the abstract MDP of {task.name} has no path from z0 to the goal")
        self.v0 = float(self.values[0])
        shift = self.v0 if relative else 0.0
        self.scale = float(scale)
        self._tabulate(self.space, self.values - shift, -shift)
        #: The highest unscaled Φ (R, or R − V(z0) when relative): what scale="auto" divides by.
        self.top = float(max(self.table.values()))

    def __repr__(self) -> str:
        rel = ", relative" if self.relative else ""
        return (f"MDPVIPotential({len(self.space)} states, R={self.vi_reward:g}, gamma={self.vi_gamma:g}, "
                f"V(z0)={self.v0:.2f}{rel}, scale={self.scale:g})")


def mdp_path(space: AbstractSpace) -> tuple[list[frozenset[str]], list[str]]:
    """The best path of the abstract MDP: from z0, always to a successor one step closer.

    Ties go to the first successor in ground-action name order, so the path is deterministic.
    Returns the trajectory (full fluent states) and the action names.
    """
    d = space.distance
    if not np.isfinite(d[0]):
        raise UnsolvableError("the abstract MDP has no path from z0 to the goal")
    i = 0
    states, names = [space.state(0)], []
    while d[i] > 0:
        options = sorted((a, j) for a, j in zip(space.actions[i], space.successors[i]) if d[j] == d[i] - 1)
        a, i = options[0]
        states.append(space.state(i))
        names.append(a)
    return states, names


class MDPPathPotential(PlanPotential):
    """The improvement the paper proposes: the abstract MDP's best path, used with Fig. 1."""

    name = "mdp-path"

    def __init__(
        self,
        task: Task,
        *,
        scale: float = 1.0,
        strict: bool = False,
        predicates: Iterable[str] | None = None,
        max_states: int = DEFAULT_STATE_LIMIT,
        space: AbstractSpace | None = None,
    ) -> None:
        space = space if space is not None else enumerate_abstract_states(task, max_states=max_states)
        states, self.actions = mdp_path(space)
        super().__init__(states, scale=scale, strict=strict, predicates=predicates)

    def __repr__(self) -> str:
        return f"MDPPathPotential({self.max_step} steps, scale={self.scale:g})"


def return_value_iteration(
    successors: list[list[int]], end_reward: np.ndarray, gamma: float, *, tol: float = 1e-10
) -> np.ndarray:
    """Eq. 4 with the task's own reward: V(z) = max(end_reward[z], max_z' γ V(z')).

    ``end_reward[z]`` is the reward of ending the episode in z (``nan`` where it cannot end);
    moves between abstract states are free and discounted by ``gamma``.
    """
    n = len(successors)
    src = np.fromiter((i for i, s in enumerate(successors) for _ in s), dtype=np.int64)
    dst = np.fromiter((j for s in successors for j in s), dtype=np.int64)
    can_end = ~np.isnan(end_reward)
    end = np.where(can_end, end_reward, -np.inf)
    v = end.copy()
    while True:
        best = np.full(n, -np.inf)
        if len(src):
            np.maximum.at(best, src, gamma * v[dst])
        new = np.maximum(end, best)
        if np.allclose(new, v, atol=tol, rtol=0, equal_nan=False) and np.array_equal(np.isinf(new), np.isinf(v)):
            return new
        v = new


class MDPReturnPotential(_AbstractTablePotential):
    """An abstract MDP with the task's own reward, solved by Eq. 4 (a variant beyond the issue's spec).

    The paper's abstract MDP gives the reward "upon entering the abstract goal state". The
    flag maze's own reward is different: the episode may end in any state where the agent is
    in the goal area, paid per flag. This potential models that: the episode can end in any
    abstract state holding all of ``end_atoms`` with reward ``reward_per_atom`` times the number
    of counted goal atoms (``count_predicates``), moves are free and discounted by ``gamma``,
    and Φ(z) = ω·V(z). Its values rise along routes that skip flags too (roomD with flag D
    only is worth 100 right away), which is the "many rewarded paths" the paper's Fig. 4
    analysis describes. States from which no end is reachable get the lowest value.
    """

    name = "mdp-return"

    def __init__(
        self,
        task: Task,
        *,
        end_atoms: Iterable[str],
        count_predicates: Iterable[str] | None = None,
        reward_per_atom: float = 1.0,
        gamma: float = 0.99,
        scale: float = 1.0,
        predicates: Iterable[str] | None = None,
        max_states: int = DEFAULT_STATE_LIMIT,
        space: AbstractSpace | None = None,
    ) -> None:
        from planshape.atoms import canonical_set, predicate_of

        if not 0.0 < gamma <= 1.0:
            raise ConfigurationError(f"gamma must be in (0, 1], got {gamma!r}")
        self.predicates = None if predicates is None else frozenset(p.lower() for p in predicates)
        self.space = space if space is not None else enumerate_abstract_states(task, max_states=max_states)
        ends = canonical_set(end_atoms)
        unknown = ends - task.fluents - task.static
        if unknown:
            raise ConfigurationError(f"end_atoms {sorted(unknown)} are not atoms of task {task.name}")
        wanted = None if count_predicates is None else {p.lower() for p in count_predicates}
        counted = frozenset(a for a in task.goal if wanted is None or predicate_of(a) in wanted)
        states = [self.space.state(i) | task.static for i in range(len(self.space))]
        end_reward = np.array(
            [reward_per_atom * len(counted & z) if ends <= z else np.nan for z in states], dtype=np.float64
        )
        v = return_value_iteration(self.space.successors, end_reward, gamma)
        finite = v[np.isfinite(v)]
        if not finite.size:
            raise UnsolvableError(f"no abstract state of {task.name} lets the episode end (end_atoms {sorted(ends)})")
        self.v_max = float(finite.max())
        self.v0 = float(v[0])
        self.scale = float(scale)
        self._tabulate(self.space, v, float(finite.min() - 1.0))

    def __repr__(self) -> str:
        return f"MDPReturnPotential({len(self.space)} states, V(z0)={self.v0:.1f}, scale={self.scale:g})"
