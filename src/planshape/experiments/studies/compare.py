"""Compare planner backends on one task: their plans, and how the resulting potentials differ.

:func:`compare_planners` runs each backend (every available one but ``file`` by default)
and returns one :class:`CompareRow` per backend. A backend that fails is a row with its
status (``unsolvable``, ``no plan found``, ``time-out``, ``not installed``, ``error``), never an exception.
Two plans of the same length can still shape very differently; the rows say how:

* ``order``: for the flag domain, the flag order the plan implies (its ``take`` actions),
  e.g. ``"C E F B A D"``;
* ``new_states``: generally, the number of the plan's abstract states not on the first
  optimal plan's trajectory (0 for the same route).

:func:`add_learning` adds what learning with each plan gives (compiled engine, through
:mod:`planshape.experiments.studies.learning`): final mean return and flags with 95%
intervals, and the episodes until the smoothed return first reaches 90% of its final value.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from planshape.envs import get_pair, load_map
from planshape.envs.routes import flag_label, flag_order, flag_order_cost
from planshape.errors import (
    NoPlanFoundError,
    PlannerNotInstalledError,
    PlannerTimeoutError,
    PlanshapeError,
    UnsolvableError,
)
from planshape.experiments.studies.learning import plan_potential, resolve_env, train_potential
from planshape.planning import load_task, planners, solve
from planshape.planning.plan import Plan
from planshape.planning.task import Task

STATUS_UNSOLVABLE = "unsolvable"
STATUS_NO_PLAN = "no plan found"
STATUS_TIMEOUT = "time-out"
STATUS_NOT_INSTALLED = "not installed"
STATUS_ERROR = "error"


@dataclass
class CompareRow:
    """One backend's result.

    Attributes:
        backend: the backend name.
        status: ``optimal``, ``satisficing``, ``unsolvable`` (proved), ``no plan found`` (an incomplete
            search gave up), ``time-out``, ``not installed`` or ``error``.
        length: plan length (``None`` without a plan).
        cost: plan cost.
        time: planning wall time in seconds (the attempt's time when it failed).
        n_states: number of states on the plan's trajectory (length + 1).
        order: the flag order of the plan's ``take`` actions (flag domain), e.g. ``"C E F B A D"``.
        new_states: plan states not on the first optimal plan's trajectory.
        low_level: with an env, the fewest low-level steps of a route taking the flags in the
            plan's order (BFS over the maze), the cost the abstract plan really commits to.
        message: the error message of a failed backend.
        learning: per learner, the :func:`learning_summary` of training with this plan.
        plan: the plan itself (not serialised).
    """

    backend: str
    status: str
    length: int | None = None
    cost: float | None = None
    time: float | None = None
    n_states: int | None = None
    order: str | None = None
    new_states: int | None = None
    low_level: int | None = None
    message: str = ""
    learning: dict[str, dict[str, Any]] = field(default_factory=dict)
    plan: Plan | None = field(default=None, repr=False)

    def to_json(self) -> dict[str, Any]:
        """The row as JSON-ready data (the plan's actions instead of the plan object)."""
        d = asdict(self)
        d.pop("plan")
        d["actions"] = list(self.plan.actions) if self.plan is not None else None
        return d


def default_planners(include_file: bool = False) -> list[str]:
    """Every registered backend, ``file`` only when asked for."""
    return [p.name for p in planners() if include_file or p.name != "file"]


def plan_flag_order(plan: Plan) -> str | None:
    """The flags in the order the plan takes them, as letters (``"C E F B A D"``); ``None`` without ``take``."""
    flags = flag_order(plan)
    return " ".join(flag_label(f) for f in flags) if flags else None


def compare_planners(
    task_or_paths: Task | tuple[str | Path, str | Path],
    planners: Sequence[str] | None = None,
    *,
    timeout: float = 60.0,
    plan_file: str | Path | None = None,
    reader: str = "up",
) -> list[CompareRow]:
    """Solve one task with several backends.

    Args:
        task_or_paths: a :class:`~planshape.planning.task.Task` or ``(domain, problem)`` paths.
        planners: backend names; default every registered backend except ``file`` (which
            joins when ``plan_file`` is given).
        timeout: seconds per backend.
        plan_file: an IPC plan file, compared as backend ``file``.
        reader: PDDL reader for paths.

    Returns:
        One row per backend, in the order asked.
    """
    task = task_or_paths if isinstance(task_or_paths, Task) else load_task(*task_or_paths, reader=reader)
    names = list(planners) if planners else default_planners(include_file=plan_file is not None)
    if plan_file is not None and "file" not in names:
        names.append("file")
    rows = [run_backend(task, name, timeout, plan_file if name == "file" else None) for name in names]
    reference = next((r.plan for r in rows if r.status == "optimal"), None)
    if reference is None:
        reference = next((r.plan for r in rows if r.plan is not None), None)
    ref_states = set(reference.states) if reference is not None else set()
    for r in rows:
        if r.plan is not None:
            r.new_states = sum(1 for z in set(r.plan.states) if z not in ref_states)
    return rows


def run_backend(task: Task, name: str, timeout: float, plan_file: str | Path | None = None) -> CompareRow:
    """Solve ``task`` with one backend; a failure is a row with its status, never an exception."""
    start = time.perf_counter()
    try:
        plan = solve(task, name, timeout=timeout, plan_file=plan_file)
    except PlannerNotInstalledError as exc:
        return CompareRow(name, STATUS_NOT_INSTALLED, message=str(exc))
    except UnsolvableError as exc:
        return CompareRow(name, STATUS_UNSOLVABLE, time=time.perf_counter() - start, message=str(exc))
    except NoPlanFoundError as exc:
        return CompareRow(name, STATUS_NO_PLAN, time=time.perf_counter() - start, message=str(exc))
    except PlannerTimeoutError as exc:
        return CompareRow(name, STATUS_TIMEOUT, time=time.perf_counter() - start, message=str(exc))
    except PlanshapeError as exc:
        return CompareRow(name, STATUS_ERROR, time=time.perf_counter() - start, message=str(exc))
    except Exception as exc:  # a backend's own crash is a row, not a crash of the comparison
        return CompareRow(name, STATUS_ERROR, time=time.perf_counter() - start,
                          message=f"{type(exc).__name__}: {exc}")
    return CompareRow(
        name,
        plan.status,
        length=plan.length,
        cost=float(plan.cost),
        time=float(plan.wall_time),
        n_states=len(plan.states),
        order=plan_flag_order(plan),
        plan=plan,
    )


# ----------------------------------------------------------------------------- learning


def add_low_level_cost(rows: Iterable[CompareRow], env: str) -> None:
    """Set ``row.low_level``: the maze's shortest route taking the flags in each plan's order."""
    fmap = load_map(get_pair(resolve_env(env)).map_name)
    for row in rows:
        if row.plan is None:
            continue
        order = flag_order(row.plan)
        if sorted(order) == sorted(fmap.flag_names):
            try:
                row.low_level = flag_order_cost(fmap, order)
            except PlanshapeError:
                row.low_level = None


def add_learning(
    rows: Iterable[CompareRow],
    task: Task,
    env: str,
    *,
    learners: Sequence[str] = ("sarsa",),
    runs: int = 10,
    episodes: int = 2000,
    seed: int = 0,
) -> None:
    """Train with each row's plan (rows without a plan are skipped) and store the summaries in ``row.learning``."""
    for row in rows:
        if row.plan is None:
            continue
        pot = plan_potential(task, row.plan)
        for learner in learners:
            row.learning[learner] = train_potential(env, pot, learner=learner, runs=runs, episodes=episodes, seed=seed)


# ----------------------------------------------------------------------------- output


def _fmt(v: Any, spec: str = "") -> str:
    if v is None:
        return "-"
    return format(v, spec) if spec else str(v)


def format_table(rows: Sequence[CompareRow]) -> str:
    """The rows as an aligned text table (learning columns when present)."""
    learners = sorted({k for r in rows for k in r.learning})
    head = ["backend", "status", "length", "cost", "time [s]", "states", "new states", "flag order"]
    low = any(r.low_level is not None for r in rows)
    if low:
        head.append("low-level steps")
    for k in learners:
        head += [f"{k} return", f"{k} flags", f"{k} ep. to 90%"]
    body = []
    for r in rows:
        line = [r.backend, r.status, _fmt(r.length), _fmt(r.cost, "g"), _fmt(r.time, ".2f"), _fmt(r.n_states),
                _fmt(r.new_states), _fmt(r.order)]
        if low:
            line.append(_fmt(r.low_level))
        for k in learners:
            s = r.learning.get(k)
            if s is None:
                line += ["-", "-", "-"]
            else:
                line += [
                    f"{s['return_mean']:.1f} ± {s['return_ci95']:.1f}",
                    f"{s['flags_mean']:.2f} ± {s['flags_ci95']:.2f}",
                    _fmt(s["episodes_to_90"]),
                ]
        body.append(line)
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)]
    out = ["  ".join(h.ljust(w) for h, w in zip(head, widths)).rstrip()]
    out.append("  ".join("-" * w for w in widths))
    out += ["  ".join(c.ljust(w) for c, w in zip(b, widths)).rstrip() for b in body]
    return "\n".join(out) + "\n"


__all__ = [
    "CompareRow",
    "add_learning",
    "add_low_level_cost",
    "compare_planners",
    "default_planners",
    "format_table",
    "plan_flag_order",
    "run_backend",
]
