"""Plans and their abstract trajectories.

A :class:`Plan` is a sequence of ground actions that was replayed from the initial state
to the goal when it was made, so every ``Plan`` object is valid for its task. Executing it
gives the trajectory ω = (z0, z1, ..., zg) of Section III-A of the paper: each state the
set of fluent atoms (atoms that actions change) true after each step.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from planshape.atoms import AtomLike, canonical
from planshape.errors import PlanValidationError, UnknownActionError, ValidatorDisagreementError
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
            for this kind of task (UP's engine metadata), or ``bfs`` on a unit-cost task;
            else ``"satisficing"``.
        wall_time: seconds the backend took.
        states: the abstract trajectory ω, ``len(actions) + 1`` frozensets of fluent atoms.
        timings: seconds per phase where the backend reports them, e.g. ``{"encoding": ..., "search": ...}``
            for ``bfs``, and ``"validation"`` for the validation by :func:`validate_plan`.
        validated_by: who replayed the plan to the goal: ``"planshape"`` (every plan, when it is made) and
            ``"up:<validator>"`` when unified-planning's plan validator accepted it too (see
            :func:`validate_plan`; absent where no UP validator supports the task).
    """

    actions: tuple[str, ...]
    cost: float
    backend: str
    status: str
    wall_time: float
    states: tuple[frozenset[str], ...] = field(repr=False)
    timings: Mapping[str, float] = field(default_factory=dict, compare=False)
    validated_by: tuple[str, ...] = field(default=("planshape",), compare=False)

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
        holding = getattr(action, "pre_neg", frozenset()) & state
        if holding:
            raise PlanValidationError(
                f"step {step}: action {action.name} is not applicable; "
                f"negative precondition(s) holding: {', '.join(sorted(holding))}",
                step=step,
                atoms=tuple(sorted(holding)),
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
    task: Task,
    actions: Iterable[AtomLike | GroundAction],
    *,
    backend: str,
    status: str,
    wall_time: float,
    timings: Mapping[str, float] | None = None,
) -> Plan:
    """Resolve, replay and package a sequence of actions into a :class:`Plan`.

    Raises:
        PlanValidationError: an action is unknown or inapplicable, or the goal is not reached.
    """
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
        timings=dict(timings or {}),
    )


def validate_plan(task: Task, plan: Plan, *, up_problem: Any = None) -> Plan:
    """Replay a plan with planshape and validate it with unified-planning's plan validator; the plan, marked.

    :func:`solve <planshape.planning.backends.solve>` calls this on every backend's plan, so that no plan
    reaches the user unchecked, whoever made it. planshape replays it from the initial state to the goal
    (:func:`execute`); unified-planning's validator (``sequential_plan_validator``, or the factory's choice
    for the task's kind) checks it on the UP problem (``up_problem``, else ``task.up_problem``), where there is
    one. The two must agree.

    Returns:
        the plan with ``validated_by`` naming both checks that accepted it, and ``timings["validation"]``.

    Raises:
        PlanValidationError: planshape's replay rejects the plan.
        ValidatorDisagreementError: planshape accepts the plan and UP's validator rejects it.
    """
    start = time.perf_counter()
    ground = [resolve_action(task, a, step=i) for i, a in enumerate(plan.actions, start=1)]
    states = execute(task, ground)
    validated = ["planshape"]
    problem = up_problem if up_problem is not None else task.up_problem
    if problem is not None:
        from planshape.planning.engines import up_validate

        answer = up_validate(problem, [(a.schema, a.args) for a in ground])
        if answer.valid is False:
            raise ValidatorDisagreementError(
                f"planshape replays the {len(ground)}-step plan of {plan.backend} to the goal of {task.name}, "
                f"but unified-planning's {answer.validator} rejects it ({answer.reason}); one of the two is "
                "wrong, so the plan is not returned: please report it with the PDDL files"
            )
        if answer.valid:
            validated.append(f"up:{answer.validator}")
    timings = {**plan.timings, "validation": time.perf_counter() - start}
    return dataclasses.replace(plan, states=tuple(task.abstract(s) for s in states), timings=timings,
                               validated_by=tuple(validated))


def trajectory(task: Task, plan: Plan) -> tuple[frozenset[str], ...]:
    """The abstract trajectory ω = (z0, ..., zg) of a plan: fluent atoms after each step."""
    if len(plan.states) == len(plan.actions) + 1:
        return plan.states
    states = execute(task, [task.actions[a] for a in plan.actions])
    return tuple(task.abstract(s) for s in states)
