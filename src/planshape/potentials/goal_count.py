"""Goal-count potential: the number of goal atoms true in the abstract state.

Restricted to ``taken`` on the flag task this is the paper's flags(s), the "nearest flag"
heuristic of Section V.
"""

from __future__ import annotations

from collections.abc import Iterable

from planshape.atoms import predicate_of
from planshape.errors import ConfigurationError
from planshape.planning.task import Task
from planshape.potentials.base import Potential


class GoalCountPotential(Potential):
    """Φ(z) = ω · |goal atoms (of the chosen predicates) true in z| (static).

    Args:
        task: the task whose goal is counted.
        scale: the multiplier ω.
        count_predicates: count only goal atoms of these predicates (``None``: every goal atom).
        predicates: the predicates the abstraction reports (for matching, like other potentials).
    """

    name = "goal-count"
    is_static = True

    def __init__(
        self,
        task: Task,
        *,
        scale: float = 1.0,
        count_predicates: Iterable[str] | None = None,
        predicates: Iterable[str] | None = None,
    ) -> None:
        goal = task.goal
        if count_predicates is not None:
            wanted = {p.lower() for p in ([count_predicates] if isinstance(count_predicates, str)
                                          else count_predicates)}
            unknown = wanted - set(task.predicates)
            if unknown:
                raise ConfigurationError(f"count_predicates names unknown predicate(s) {sorted(unknown)}; "
                                         f"the task has {sorted(task.predicates)}")
            goal = frozenset(a for a in goal if predicate_of(a) in wanted)
        if not goal:
            raise ConfigurationError(f"no goal atom to count with count_predicates={count_predicates!r}")
        self.goal_atoms = goal
        self.scale = float(scale)
        self.predicates = None if predicates is None else frozenset(p.lower() for p in predicates)

    @property
    def n_atoms(self) -> int:
        """How many goal atoms are counted."""
        return len(self.goal_atoms)

    def __call__(self, z: frozenset[str]) -> float:
        """ω times the number of counted goal atoms in z."""
        return self.scale * len(self.goal_atoms & z)

    def __repr__(self) -> str:
        return f"GoalCountPotential({self.n_atoms} atoms, scale={self.scale:g})"
