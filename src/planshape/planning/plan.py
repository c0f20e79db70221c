"""Plans and their abstract trajectories.

A :class:`Plan` is a sequence of ground actions that was replayed from the initial state
to the goal when it was made, so every ``Plan`` object is valid for its task. Executing it
gives the trajectory ω = (z0, z1, ..., zg) of Section III-A of the paper: each state the
set of fluent atoms (atoms that actions change) true after each step.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from planshape.atoms import AtomLike, canonical
from planshape.errors import PlanValidationError, UnknownActionError
from planshape.planning.names import closest
from planshape.planning.task import GroundAction, Task

OPTIMAL = "optimal"
SATISFICING = "satisficing"


@dataclass(frozen=True)
class Plan:
    """A validated plan.

    Attributes:
        actions: canonical action names, e.g. ``("move(halla,hallb)", ...)``.
        cost: the sum of the actions' costs (their length on unit-cost tasks).
        backend: the planner that produced it (``"file"`` for a plan file).
        status: ``"optimal"`` when the planner certified this plan optimal (in cost): a unified-planning
            engine that returned ``SOLVED_OPTIMALLY`` or that declares the optimality guarantee
            for this kind of task (UP's engine metadata), or ``tarski-bfs`` on a unit-cost task;
            else ``"satisficing"``.
        wall_time: seconds the backend took.
        states: the abstract trajectory ω, ``len(actions) + 1`` frozensets of fluent atoms.
    """

    actions: tuple[str, ...]
    cost: float
    backend: str
    status: str
    wall_time: float
    states: tuple[frozenset[str], ...] = field(repr=False)

    @property
    def length(self) -> int:
        """Number of actions."""
        return len(self.actions)

    def __len__(self) -> int:
        return len(self.actions)

    def to_ipc(self) -> str:
        """The plan in IPC plan-file format."""
        lines = []
        for name in self.actions:
            pred, _, rest = name.partition("(")
            args = rest.rstrip(")").split(",") if rest.rstrip(")") else []
            lines.append("(" + " ".join([pred, *args]) + ")")
        lines.append(f"; cost = {self.cost:g} ({'unit cost' if self.cost == len(self.actions) else 'general cost'})")
        return "\n".join(lines) + "\n"


def execute(task: Task, actions: Sequence[GroundAction], *, check_goal: bool = True) -> list[frozenset[str]]:
    """Replay ground actions from the initial state; return the full states visited.

    Raises:
        PlanValidationError: at the first inapplicable action (with its 1-based step and the
            precondition atoms that do not hold), or when the goal is not reached at the end.
    """
    state = task.init
    states = [state]
    for step, action in enumerate(actions, start=1):
        missing = action.pre - state
        if missing:
            raise PlanValidationError(
                f"step {step}: action {action.name} is not applicable; "
                f"precondition(s) not holding: {', '.join(sorted(missing))}",
                step=step,
                atoms=tuple(sorted(missing)),
            )
        state = action.apply(state)
        states.append(state)
    if check_goal:
        unmet = task.goal - state
        if unmet:
            raise PlanValidationError(
                f"the plan ends after {len(actions)} step(s) without reaching the goal; "
                f"goal atom(s) not holding: {', '.join(sorted(unmet))}",
                step=None,
                atoms=tuple(sorted(unmet)),
            )
    return states


def resolve_action(task: Task, name: AtomLike, *, step: int | None = None) -> GroundAction:
    """The ground action of a name in any accepted spelling.

    Raises:
        UnknownActionError: the task has no such ground action (names the closest one); a
            :class:`~planshape.errors.PlanValidationError`.
    """
    key = canonical(name)
    try:
        return task.actions[key]
    except KeyError:
        where = f"step {step}: " if step is not None else ""
        schema = key.partition("(")[0]
        schemas = {a.schema for a in task.actions.values()}
        if schema not in schemas:
            why = f"the task has no action {schema!r} ({closest(schema, schemas)})"
        else:
            why = f"no such ground action of {schema!r} in the task ({closest(key, task.actions)})"
        raise UnknownActionError(f"{where}{key}: {why}", step=step) from None


def make_plan(
    task: Task, actions: Iterable[AtomLike | GroundAction], *, backend: str, status: str, wall_time: float
) -> Plan:
    """Resolve, replay and package a sequence of actions into a :class:`Plan`."""
    ground = [a if isinstance(a, GroundAction) else resolve_action(task, a, step=i)
              for i, a in enumerate(actions, start=1)]
    states = execute(task, ground)
    return Plan(
        actions=tuple(a.name for a in ground),
        cost=float(sum(a.cost for a in ground)),
        backend=backend,
        status=status,
        wall_time=wall_time,
        states=tuple(task.abstract(s) for s in states),
    )


def trajectory(task: Task, plan: Plan) -> tuple[frozenset[str], ...]:
    """The abstract trajectory ω = (z0, ..., zg) of a plan: fluent atoms after each step."""
    if len(plan.states) == len(plan.actions) + 1:
        return plan.states
    states = execute(task, [task.actions[a] for a in plan.actions])
    return tuple(task.abstract(s) for s in states)
