"""The potential of Fig. 1 of the paper: Φ from the steps of a plan's abstract trajectory."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from planshape.atoms import AtomLike, canonical_set, restrict
from planshape.errors import ConfigurationError
from planshape.potentials.base import Potential

_LOOKUP_SIZE = 100_000

#: ``info["planshape"]["plan_step"]`` of a state that is not on the plan.
OFF_PLAN = -1


class PlanPotential(Potential):
    """Plan-based potential, exactly the pseudo-code of Fig. 1 (Grześ & Kudenko).

    Plan states (those of the trajectory ω = (z0, ..., zg)) get ``step(z)``, the index at
    which z occurs in ω (its last occurrence if it occurs more than once), and set
    ``last``. A non-plan state z gets::

        if last > Max(z):  Max(z) = last; return last
        else:              last = Max(z); return Max(z)

    so leaving the plan is neither punished nor rewarded, and a non-plan state reached from
    several levels keeps the highest. ``last`` is reset at each episode start
    (:meth:`reset`); ``Max`` persists across episodes, as the paper specifies, until
    :meth:`reset_memory`. Every value is multiplied by ``scale`` (the ω of the paper's
    successors).

    With ``strict=True`` non-plan states get 0: the variant Section III-A discusses and
    rejects, kept for comparison.

    Args:
        trajectory: the abstract states of the plan, z0 first.
        scale: the multiplier ω.
        strict: non-plan states get 0 instead of Fig. 1's last/Max rule.
        predicates: compare states on these predicates only (those the abstraction
            reports); ``None`` compares whole states.
        step_values: optional value for each step instead of its index (a cost-aware plan
            uses the accumulated cost); must rise with the step.
    """

    is_static = False
    follows_plan = True
    name = "plan"

    def __init__(
        self,
        trajectory: Sequence[Iterable[AtomLike]],
        *,
        scale: float = 1.0,
        strict: bool = False,
        predicates: Iterable[str] | None = None,
        step_values: Sequence[float] | None = None,
    ) -> None:
        if len(trajectory) == 0:
            raise ConfigurationError("a plan potential needs a trajectory of at least one state (z0)")
        if not isinstance(scale, int | float) or scale != scale:
            raise ConfigurationError(f"scale must be a number, got {scale!r}")
        self.predicates = None if predicates is None else frozenset(p.lower() for p in predicates)
        self.trajectory = tuple(restrict(canonical_set(z), self.predicates) for z in trajectory)
        if step_values is None:
            step_values = list(range(len(self.trajectory)))
        if len(step_values) != len(self.trajectory):
            raise ConfigurationError(
                f"step_values needs one value per trajectory state ({len(self.trajectory)}), got {len(step_values)}"
            )
        self.step_values = tuple(float(v) for v in step_values)
        self._step: dict[frozenset[str], int] = {}
        for i, z in enumerate(self.trajectory):
            self._step[z] = i  # later occurrences overwrite: a repeated state keeps its last step
        self.scale = float(scale)
        self.strict = bool(strict)
        self.is_static = self.strict  # the strict variant has no memory: Φ depends on z alone
        self.last = 0.0
        self.max: dict[frozenset[str], float] = {}
        self._current_step: int | None = None
        # Each observed state's view and plan step, found once (the same few states recur).
        self._lookup: dict[frozenset[str], tuple[frozenset[str], int | None]] = {}
        self._forget_lookup()

    @property
    def max_step(self) -> int:
        """The index of the last plan state (the plan's length)."""
        return len(self.trajectory) - 1

    def start_state(self) -> frozenset[str]:
        """z0, the trajectory's first state (on the potential's predicates)."""
        return self.trajectory[0]

    def step_of(self, z: Iterable[AtomLike]) -> int | None:
        """The plan step of an abstract state, or ``None`` for a non-plan state (no side effects)."""
        return self._step.get(self.view(canonical_set(z) if not isinstance(z, frozenset) else z))

    def reset(self) -> None:
        """A new episode: ``last`` = 0 (Fig. 1's initialisation)."""
        self.last = 0.0
        self._current_step = None

    def reset_memory(self) -> None:
        """Forget ``Max`` (and ``last``)."""
        self.max.clear()
        self.reset()

    def __call__(self, z: frozenset[str]) -> float:
        """Fig. 1: the potential of the abstract state just entered, updating ``last`` and ``Max``."""
        if self._lookup_of is not self._step:
            self._forget_lookup()  # the plan was replaced: what was found is stale
        try:
            z, step = self._lookup[z]
        except (KeyError, TypeError):  # a new state (or a set, not a frozenset): look it up the slow way
            z, step = self._remember(z)
        self._current_step = step
        if step is not None:
            self.last = self.step_values[step]
            return self.scale * self.last
        if self.strict:
            return 0.0
        best = self.max.get(z, 0.0)
        if self.last > best:
            self.max[z] = self.last
            return self.scale * self.last
        self.last = best
        return self.scale * best

    def _forget_lookup(self) -> None:
        self._lookup = {}
        self._lookup_of = self._step

    def _remember(self, z: frozenset[str]) -> tuple[frozenset[str], int | None]:
        v = self.view(z)
        entry = (v, self._step.get(v))
        if type(z) is frozenset:
            if len(self._lookup) >= _LOOKUP_SIZE:  # a bound on memory for abstractions that never repeat
                self._lookup.clear()
            self._lookup[z] = entry
        return entry

    def value_of_step(self, step: int) -> float:
        """Φ of the plan state at ``step`` (scale included)."""
        return self.scale * self.step_values[step]

    def info(self) -> dict:
        """The plan step of the state last evaluated (:data:`OFF_PLAN`, -1, off the plan).

        An int in every step, never ``None``: gymnasium's vector envs merge the envs' infos
        into one array per key typed by the first env's value, and a ``None`` next to an int
        fails there.
        """
        step = self._current_step
        return {"plan_step": OFF_PLAN if step is None else step}

    def __repr__(self) -> str:
        kind = "strict, " if self.strict else ""
        return f"PlanPotential({kind}{self.max_step} steps, scale={self.scale:g})"
