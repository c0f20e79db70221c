"""The abstract-MDP potential of Section III-B (after Marthi 2007), and the path it implies.

The abstract state space is enumerated from z0 under the ground actions (bitsets, no
simulator calls), the value iteration of Eq. 4 is run with unit transition costs, so that
neighbouring states differ by one, and Φ(z) = ω·(d(z0) − d(z)), d being the abstract
distance to the goal. States from which the goal cannot be reached get the lowest
potential, one below the lowest reachable-goal value.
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
