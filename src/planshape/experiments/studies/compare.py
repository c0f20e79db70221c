"""Compare planner backends: on one task (their plans and potentials), and on many (a competition's table).

One task. :func:`compare_planners` runs each backend (every installed one but ``file`` by default)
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

Many tasks. :func:`compare_problems` runs every backend on every ``(domain, problem)`` pair
(:func:`problems_in` expands folders, :func:`corpus_problems` walks ``DIR/<domain>/domain.pddl``)
and returns a :class:`Comparison`: one :class:`ProblemResult` per problem and one
:class:`BackendSummary` per backend in the style of the planning competitions (coverage, total and
median time, plan cost against the best known, IPC quality score). Every plan was replayed to the
goal by planshape, so the best known cost of a problem is a cost some valid plan reaches; a plan
labelled optimal that costs more than it, and a claim of unsolvability (``unsolvable``, a proof)
on a problem where some backend found a plan, are **disagreements**: the claim is wrong, and the
row, the summary and the comparison say so (:attr:`CompareRow.disagreement`).
"""

from __future__ import annotations

import contextlib
import datetime
import math
import os
import pickle
import platform
import re
import statistics
import sys
import time
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planshape.envs import get_pair, load_map
from planshape.envs.routes import flag_label, flag_order, flag_order_cost
from planshape.errors import (
    ConfigurationError,
    NoPlanFoundError,
    PDDLError,
    PlannerNotInstalledError,
    PlannerTimeoutError,
    PlannerUnsupportedError,
    PlanshapeError,
    PlanValidationError,
    UnsolvableError,
)
from planshape.experiments.executors import LocalExecutor
from planshape.experiments.reproduction.runner import _bar, _NoBar
from planshape.experiments.studies.learning import plan_potential, resolve_env, train_potential
from planshape.planning import get_backend, load_task, planners, solve
from planshape.planning.plan import OPTIMAL, Plan
from planshape.planning.task import Task

if TYPE_CHECKING:  # imported by the caller that builds one; this module does not need it to run
    from planshape.experiments.executors import Executor

STATUS_UNSOLVABLE = "unsolvable"
STATUS_NO_PLAN = "no plan found"
STATUS_TIMEOUT = "time-out"
STATUS_NOT_INSTALLED = "not installed"
STATUS_ERROR = "error"
STATUS_UNSUPPORTED = "unsupported"
STATUS_INVALID = "invalid plan"
#: The statuses of a row with a plan.
SOLVED = ("optimal", "satisficing")


@dataclass
class CompareRow:
    """One backend's result.

    Attributes:
        backend: the backend name.
        status: ``optimal``, ``satisficing``, ``unsolvable`` (proved), ``no plan found`` (an incomplete
            search gave up), ``time-out``, ``unsupported`` (the planner does not support a feature of the
            task), ``invalid plan`` (the planner's plan failed planshape's replay or UP's validator; a
            disagreement), ``not installed`` or ``error``.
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
        disagreement: why this row's claim is wrong, empty when it is not: a plan labelled optimal
            that costs more than another backend's valid plan, ``unsolvable`` where another
            backend found a plan, or an invalid plan.
        validated_by: who checked the plan: ``planshape`` (its replay, every plan) and ``up:<validator>``
            where unified-planning's plan validator accepted it too (``Plan.validated_by``).
        deterministic: whether the backend returns the same plan from run to run (``None``: the
            registry does not say).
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
    disagreement: str = ""
    deterministic: bool | None = None
    validated_by: tuple[str, ...] = ()
    plan: Plan | None = field(default=None, repr=False)

    @property
    def solved(self) -> bool:
        """Whether the backend returned a (validated) plan."""
        return self.plan is not None

    def to_json(self) -> dict[str, Any]:
        """The row as JSON-ready data (the plan's actions instead of the plan object)."""
        d = asdict(self)
        d.pop("plan")
        d["actions"] = list(self.plan.actions) if self.plan is not None else None
        return d


def default_planners(include_file: bool = False) -> list[str]:
    """Every installed backend (``file`` only when asked for), in the registry's order."""
    return [p.name for p in planners() if p.available and (include_file or p.name != "file")]


def not_installed_planners() -> list[tuple[str, str]]:
    """The registered backends that cannot run here, each with what to install."""
    return [(p.name, p.install_hint) for p in planners() if not p.available and p.name != "file"]


def _infos() -> dict[str, Any]:
    return {info.name: info for info in planners()}


def _deterministic(name: str, infos: dict[str, Any] | None = None) -> bool | None:
    """The registry's word on whether a backend repeats its plans (``None`` when it has none)."""
    info = (infos if infos is not None else _infos()).get(name)
    value = getattr(info, "deterministic", None)
    return None if value is None else bool(value)


def _guarantee(name: str, infos: dict[str, Any] | None = None) -> str:
    """``optimal``, ``satisficing`` or ``?`` (unknown): what the registry says the backend guarantees.

    For a UP engine this is its declared guarantee for the kinds of task it supports; whether a plan is
    optimal for its task is the row's status.
    """
    info = (infos if infos is not None else _infos()).get(name)
    return {True: "optimal", False: "satisficing"}.get(getattr(info, "optimal", None), "?")


def check_planner_names(names: Iterable[str]) -> list[str]:
    """The names, each checked against the registry before any planning.

    Raises:
        UnknownPlannerError: a name no backend has (the message names the closest).
        ConfigurationError: a name given twice.
    """
    names = list(names)
    for name in names:
        get_backend(name)
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ConfigurationError(f"planner(s) {', '.join(repeated)} given more than once; give each once")
    return names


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
        planners: backend names; default every installed backend except ``file`` (which
            joins when ``plan_file`` is given).
        timeout: seconds per backend.
        plan_file: an IPC plan file, compared as backend ``file``.
        reader: PDDL reader for paths.

    Returns:
        One row per backend, in the order asked, with :func:`finish_rows` applied.

    Raises:
        UnknownPlannerError: a name no backend has, before any planning.
    """
    task = task_or_paths if isinstance(task_or_paths, Task) else load_task(*task_or_paths, reader=reader)
    names = check_planner_names(planners) if planners else default_planners(include_file=plan_file is not None)
    if plan_file is not None and "file" not in names:
        names.append("file")
    rows = [run_backend(task, name, timeout, plan_file if name == "file" else None) for name in names]
    finish_rows(rows)
    return rows


def finish_rows(rows: Sequence[CompareRow]) -> float | None:
    """Fill in what the rows of one problem say about each other; return the best known cost.

    Sets ``new_states`` (against the first optimal plan, else the first plan), ``deterministic``
    and ``disagreement`` (see :attr:`CompareRow.disagreement`).
    """
    reference = next((r.plan for r in rows if r.status == OPTIMAL and r.plan is not None), None)
    if reference is None:
        reference = next((r.plan for r in rows if r.plan is not None), None)
    ref_states = set(reference.states) if reference is not None else set()
    infos = _infos()
    for r in rows:
        if r.status != STATUS_INVALID:
            r.disagreement = ""
        r.deterministic = _deterministic(r.backend, infos)
        if r.plan is not None:
            r.new_states = sum(1 for z in set(r.plan.states) if z not in ref_states)
    solved = [r for r in rows if r.plan is not None]
    if not solved:
        return None
    best_cost = min(float(r.plan.cost) for r in solved)
    # The witness named in a disagreement: an optimal, deterministic backend's plan where one has the best cost.
    best = min((r for r in solved if _same_cost(float(r.plan.cost), best_cost)),
               key=lambda r: (r.status != OPTIMAL, r.deterministic is not True))
    for r in rows:
        if r.status == OPTIMAL and r.plan is not None and not _same_cost(float(r.plan.cost), best_cost):
            r.disagreement = (
                f"labelled optimal with cost {r.plan.cost:g}, but {best.backend}'s valid plan costs {best_cost:g}"
            )
        elif r.status == STATUS_UNSOLVABLE:
            r.disagreement = f"claims unsolvable, but {best.backend} found a valid plan of cost {best_cost:g}"
    return best_cost


def _same_cost(a: float, b: float) -> bool:
    # Costs are sums of the task's action costs, replayed by planshape: equal up to rounding.
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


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
    except PlannerUnsupportedError as exc:
        return CompareRow(name, STATUS_UNSUPPORTED, time=time.perf_counter() - start, message=str(exc))
    except PlanValidationError as exc:  # a plan that does not reach the goal is a wrong claim, not a failure
        return CompareRow(name, STATUS_INVALID, time=time.perf_counter() - start, message=str(exc),
                          disagreement=f"returned a plan that failed validation: {' '.join(str(exc).split())[:200]}")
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
        validated_by=tuple(getattr(plan, "validated_by", ("planshape",))),
        plan=plan,
    )


# ----------------------------------------------------------------------------- many problems

#: The status of a problem the reader refused: every backend counts it as unsolved.
STATUS_NOT_READ = "not read"

_DOMAIN_FILE = re.compile(r"\s*\(\s*define\s*\(\s*domain\b", re.IGNORECASE)
_COMMENT = re.compile(r";[^\n]*")


def _is_domain_file(path: Path) -> bool:
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return False
    return _DOMAIN_FILE.match(_COMMENT.sub("", text)) is not None


def problems_in(domain: str | Path, paths: Iterable[str | Path]) -> list[tuple[Path, Path]]:
    """The ``(domain, problem)`` pairs of problem files and folders of problem files.

    A folder stands for its ``*.pddl`` files (sorted by name) except domain files (the domain
    itself and any other file that opens with ``(define (domain``). Relative paths that do not
    exist here are looked up among the files shipped with planshape, as :func:`load_task` does.

    Raises:
        PDDLError: the domain or a problem path does not exist.
        ConfigurationError: no paths, a folder without problem files, or a problem given twice.
    """
    from planshape.resources import resolve

    dom = resolve(domain)
    if not dom.is_file():
        raise PDDLError("domain file not found; give the path of a PDDL domain file", path=str(domain))
    pairs: list[tuple[Path, Path]] = []
    for given in paths:
        path = resolve(given)
        if path.is_dir():
            found = [p for p in sorted(path.glob("*.pddl")) if p.is_file() and not _is_domain_file(p)]
            if not found:
                raise ConfigurationError(
                    f"folder {given} has no problem files (*.pddl other than domain files); "
                    "give a folder of PDDL problems or the problem files themselves"
                )
            pairs += [(dom, p) for p in found]
        elif path.is_file():
            pairs.append((dom, path))
        else:
            raise PDDLError("problem file or folder not found", path=str(given))
    if not pairs:
        raise ConfigurationError("no problems given; give problem files or a folder of them")
    seen: set[str] = set()
    for _, p in pairs:
        key = os.path.realpath(p)
        if key in seen:
            raise ConfigurationError(f"problem {p} is given more than once; give each once")
        seen.add(key)
    return pairs


def corpus_problems(root: str | Path) -> list[tuple[Path, Path]]:
    """Every ``(domain, problem)`` pair of a corpus laid out as ``root/<domain>/domain.pddl`` plus problems.

    Each sub-folder with a ``domain.pddl`` (sorted by name; ``root`` itself too when it has one)
    contributes its other ``*.pddl`` files as in :func:`problems_in`. Sub-folders without a
    ``domain.pddl`` are skipped.

    Raises:
        ConfigurationError: ``root`` is not a folder, or holds no domain with problems.
    """
    base = Path(root)
    if not base.is_dir():
        raise ConfigurationError(
            f"corpus {root} is not a folder; give a folder of <domain>/domain.pddl plus problem files"
        )
    folders = ([base] if (base / "domain.pddl").is_file() else []) + sorted(
        d for d in base.iterdir() if d.is_dir() and (d / "domain.pddl").is_file()
    )
    pairs: list[tuple[Path, Path]] = []
    for folder in folders:
        problems = [p for p in sorted(folder.glob("*.pddl")) if p.is_file() and not _is_domain_file(p)]
        pairs += [(folder / "domain.pddl", p) for p in problems]
    if not pairs:
        raise ConfigurationError(
            f"corpus {root} has no <domain>/domain.pddl with problem files beside it; "
            "give a folder laid out as DIR/<domain>/domain.pddl, DIR/<domain>/<problem>.pddl"
        )
    return pairs


def problem_label(domain: str | Path, problem: str | Path) -> str:
    """How a problem is named in the tables: ``<folder of the domain>/<problem file's stem>``."""
    return f"{Path(domain).parent.name or '.'}/{Path(problem).stem}"


@dataclass
class ProblemResult:
    """One problem of a :class:`Comparison`.

    Attributes:
        label: ``<domain folder>/<problem stem>``, e.g. ``blocks/task01``.
        domain: the domain file.
        problem: the problem file.
        rows: one row per backend (empty when the reader refused the problem).
        read_error: the reader's message when it refused the problem, else empty.
        best_cost: the lowest cost of a valid plan any backend found (``None``: none found).
        uses_costs: whether the task has action costs (else cost is the number of steps).
    """

    label: str
    domain: str
    problem: str
    rows: list[CompareRow] = field(default_factory=list)
    read_error: str = ""
    best_cost: float | None = None
    uses_costs: bool | None = None

    def row(self, backend: str) -> CompareRow | None:
        """The row of one backend (``None`` when it did not run: a problem not read)."""
        return next((r for r in self.rows if r.backend == backend), None)

    @property
    def disagreements(self) -> list[str]:
        """One line per wrong claim on this problem."""
        return [f"{self.label}: {r.backend} {r.disagreement}" for r in self.rows if r.disagreement]

    def to_json(self) -> dict[str, Any]:
        """The problem as JSON-ready data."""
        return {
            "label": self.label,
            "domain": self.domain,
            "problem": self.problem,
            "read_error": self.read_error,
            "best_cost": self.best_cost,
            "uses_costs": self.uses_costs,
            "rows": [r.to_json() for r in self.rows],
        }


@dataclass
class BackendSummary:
    """One backend over every problem of a :class:`Comparison`, as a planning competition scores it.

    Attributes:
        backend: the backend name.
        guarantee: ``optimal`` or ``satisficing``, as registered (a plan is labelled optimal only
            when the engine guarantees it for that task: see the rows' status).
        deterministic: whether it repeats its plans (``None``: not known).
        problems: number of problems, those the reader refused included.
        solved: coverage, the problems it returned a valid plan for.
        optimal_plans: of those, the plans labelled optimal.
        up_validated: of those, the plans unified-planning's plan validator accepted too (every plan
            was replayed to the goal by planshape; UP's validator runs where one supports the task).
        quality: the IPC quality score, the sum over problems of best known cost / its cost
            (1 when both are 0, 0 where unsolved): at most ``problems``.
        at_best: solved problems where its cost is the best known.
        cost_ratio: the mean of its cost / the best known over its solved problems (``None``: none
            solved; problems of best cost 0 count 1 when its cost is 0 too).
        total_time: seconds over all its runs, failed ones included.
        median_time: median seconds over its solved problems (``None``: none solved).
        unsolvable: problems it claimed (proved) unsolvable.
        no_plan: problems its incomplete search gave up on.
        timeouts: runs that hit the time-out.
        unsupported: problems with a feature it does not support.
        invalid: plans that failed validation (each is also a disagreement).
        errors: runs that failed otherwise (``not installed`` and ``error``; problems not read are not counted).
        disagreements: its wrong claims (see :attr:`CompareRow.disagreement`).
    """

    backend: str
    guarantee: str
    deterministic: bool | None
    problems: int
    solved: int = 0
    optimal_plans: int = 0
    up_validated: int = 0
    quality: float = 0.0
    at_best: int = 0
    cost_ratio: float | None = None
    total_time: float = 0.0
    median_time: float | None = None
    unsolvable: int = 0
    no_plan: int = 0
    timeouts: int = 0
    unsupported: int = 0
    invalid: int = 0
    errors: int = 0
    disagreements: int = 0

    def to_json(self) -> dict[str, Any]:
        """The summary as JSON-ready data."""
        return asdict(self)


def _quality(best: float, cost: float) -> float:
    if _same_cost(cost, best):
        return 1.0
    return best / cost


def summarise(results: Sequence[ProblemResult], names: Sequence[str]) -> list[BackendSummary]:
    """One :class:`BackendSummary` per backend over ``results`` (see its attributes for each number)."""
    out = []
    infos = _infos()
    for name in names:
        s = BackendSummary(name, _guarantee(name, infos), _deterministic(name, infos), problems=len(results))
        ratios, times = [], []
        for pr in results:
            r = pr.row(name)
            if r is None:
                continue
            s.total_time += r.time or 0.0
            if r.disagreement:
                s.disagreements += 1
            if r.plan is not None:
                cost = float(r.plan.cost)
                s.solved += 1
                s.optimal_plans += r.status == OPTIMAL
                s.up_validated += _up_validated(r)
                s.quality += _quality(pr.best_cost, cost)
                s.at_best += _same_cost(cost, pr.best_cost)
                ratios.append(1.0 if _same_cost(cost, pr.best_cost) else cost / pr.best_cost)
                times.append(r.time or 0.0)
            elif r.status == STATUS_UNSOLVABLE:
                s.unsolvable += 1
            elif r.status == STATUS_NO_PLAN:
                s.no_plan += 1
            elif r.status == STATUS_TIMEOUT:
                s.timeouts += 1
            elif r.status == STATUS_UNSUPPORTED:
                s.unsupported += 1
            elif r.status == STATUS_INVALID:
                s.invalid += 1
            else:
                s.errors += 1
        s.cost_ratio = sum(ratios) / len(ratios) if ratios else None
        s.median_time = statistics.median(times) if times else None
        out.append(s)
    return out


@dataclass
class Comparison:
    """Every backend on every problem: what :func:`compare_problems` returns.

    Attributes:
        planners: the backends, in the order of the tables.
        problems: one :class:`ProblemResult` per problem, in the order given.
        summary: one :class:`BackendSummary` per backend.
        timeout: seconds per planner run.
        jobs: planner runs at once.
        reader: the PDDL reader.
        wall_time: seconds the whole comparison took.
        started: when it started (UTC, ISO 8601).
    """

    planners: list[str]
    problems: list[ProblemResult]
    summary: list[BackendSummary]
    timeout: float
    jobs: int
    reader: str
    wall_time: float
    started: str

    @property
    def disagreements(self) -> list[str]:
        """Every wrong claim, one line each (empty when the backends agree)."""
        return [line for pr in self.problems for line in pr.disagreements]

    def optimal_agreement(self) -> tuple[int, int]:
        """How often the optimal plans agree: ``(agree, compared)``.

        ``compared``: the problems with two or more plans labelled optimal; ``agree``: those of them
        whose optimal plans all have one cost.
        """
        compared = agree = 0
        for pr in self.problems:
            costs = [float(r.plan.cost) for r in pr.rows if r.status == OPTIMAL and r.plan is not None]
            if len(costs) >= 2:
                compared += 1
                agree += all(_same_cost(c, costs[0]) for c in costs)
        return agree, compared

    def to_json(self) -> dict[str, Any]:
        """Everything as JSON-ready data: settings, machine, backends, problems with rows, summary."""
        infos = _infos()
        return {
            "started": self.started,
            "wall_time": self.wall_time,
            "timeout": self.timeout,
            "jobs": self.jobs,
            "reader": self.reader,
            "machine": machine_info(),
            "planners": [
                {
                    "name": n,
                    "guarantee": _guarantee(n, infos),
                    "deterministic": _deterministic(n, infos),
                    "description": infos[n].description if n in infos else "",
                }
                for n in self.planners
            ],
            "problems": [pr.to_json() for pr in self.problems],
            "summary": [s.to_json() for s in self.summary],
            "disagreements": self.disagreements,
            "optimal_agreement": dict(zip(("agree", "compared"), self.optimal_agreement(), strict=True)),
        }


def machine_info() -> dict[str, Any]:
    """What ran the comparison: processor count, platform, Python and the planning packages' versions."""
    from importlib import metadata

    versions = {}
    for dist in metadata.distributions():
        name = (dist.metadata["Name"] or "").lower().replace("_", "-")
        if name in ("planshape", "unified-planning", "tarski") or name.startswith("up-"):
            versions[name] = dist.version
    return {
        "cpus": os.cpu_count(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "python": platform.python_version(),
        "packages": dict(sorted(versions.items())),
    }


# A worker process keeps the last few tasks it read: the runs of one problem arrive close together.
_TASK_CACHE: OrderedDict[tuple[str, str, str], Task | str] = OrderedDict()
_TASK_CACHE_SIZE = 4


def _read(domain: str, problem: str, reader: str) -> Task | str:
    """The task, or the reader's message when it refuses the files (one problem, not the comparison, fails)."""
    key = (domain, problem, reader)
    if key in _TASK_CACHE:
        _TASK_CACHE.move_to_end(key)
        return _TASK_CACHE[key]
    try:
        value: Task | str = load_task(domain, problem, reader=reader)
    except PlanshapeError as exc:
        value = f"{type(exc).__name__}: {exc}"
    _TASK_CACHE[key] = value
    while len(_TASK_CACHE) > _TASK_CACHE_SIZE:
        _TASK_CACHE.popitem(last=False)
    return value


def _job(
    domain: str, problem: str, reader: str, name: str, timeout: float
) -> tuple[CompareRow | None, str, bool | None]:
    """One planner run in a worker: (the row or ``None`` when not read, the read error, uses costs)."""
    task = _read(domain, problem, reader)
    if isinstance(task, str):
        return None, task, None
    return run_backend(task, name, timeout), "", task.uses_costs


def _worker_backends(names: Sequence[str]) -> list[tuple[Any, ...]]:
    """What a fresh worker process must register to know every backend in ``names``.

    A worker starts from a fresh interpreter, which knows planshape's backends and UP's engines but not
    the backends registered in this process (``register_backend``, ``register_up_engine``); those are
    sent to it.

    Raises:
        ConfigurationError: such a backend cannot be sent (its solver is not picklable, e.g. a lambda or
            a nested function).
    """
    specs: list[tuple[Any, ...]] = []
    for name in names:
        backend = get_backend(name)
        if getattr(backend, "source", "user") != "user":
            continue
        if backend.up_engine is not None:
            specs.append(("up", backend.name, backend.up_engine, backend.description, backend.deterministic))
            continue
        try:
            pickle.dumps(backend)
        except Exception as exc:
            raise ConfigurationError(
                f"backend {name!r} was registered in this process and cannot be sent to the worker processes of "
                f"jobs > 1 ({type(exc).__name__}: {exc}); define its solver at module level, or use jobs=1"
            ) from None
        specs.append(("backend", backend))
    return specs


def _init_worker(specs: Sequence[tuple[Any, ...]]) -> None:
    from planshape.planning.backends import register_backend, register_up_engine

    for spec in specs:
        if spec[0] == "up":
            register_up_engine(spec[1], spec[2], description=spec[3], deterministic=spec[4], replace=True)
        else:
            register_backend(spec[1], replace=True)


def compare_problems(
    pairs: Sequence[tuple[str | Path, str | Path]],
    planners: Sequence[str] | None = None,
    *,
    timeout: float = 60.0,
    jobs: int = 1,
    reader: str = "up",
    labels: Sequence[str] | None = None,
    progress: bool = False,
    on_result: Callable[[ProblemResult], None] | None = None,
) -> Comparison:
    """Run every backend on every problem and score them as a planning competition does.

    Args:
        pairs: ``(domain, problem)`` files (:func:`problems_in`, :func:`corpus_problems`).
        planners: backend names; default every installed backend but ``file``.
        timeout: seconds per planner run.
        jobs: planner runs at once. With more than one, the runs go to that many worker
            processes (started fresh, not forked, so that the backends that fork a child of their
            own do so from a process without threads); each reads the task itself, and backends
            registered in this process are registered there too. A planner run's time is then
            measured while others run: on a machine with fewer free cores than ``jobs`` times grow.
        reader: PDDL reader.
        labels: the problems' names in the tables; default :func:`problem_label`.
        progress: show a tqdm progress bar on stderr.
        on_result: called with each problem's result as soon as all its runs are done
            (in the order of ``pairs``), e.g. to print its table while the rest runs.

    Returns:
        The :class:`Comparison`. A problem the reader refuses is a :class:`ProblemResult` with
        ``read_error`` and no rows (every backend counts it unsolved); a backend's failure is a
        row with its status. Nothing here raises for one problem or one backend.

    Raises:
        UnknownPlannerError: a name no backend has, before any planning.
        ConfigurationError: no problems, ``jobs`` < 1, the ``file`` backend (it needs one plan
            file per problem: use :func:`compare_planners`), or with ``jobs`` > 1 a backend registered
            here whose solver cannot be sent to a worker process.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigurationError(f"jobs must be a whole number >= 1, got {jobs!r}")
    if not pairs:
        raise ConfigurationError("no problems to compare; give at least one (domain, problem) pair")
    names = check_planner_names(planners) if planners else default_planners()
    if "file" in names:
        raise ConfigurationError(
            "the 'file' backend reads one plan file for one problem; compare it with compare_planners(..., "
            "plan_file=...) on that problem, or leave it out of planners"
        )
    if not names:
        raise ConfigurationError("no planner backend is installed here; see `planshape planners`")
    if labels is None:
        labels = [problem_label(d, p) for d, p in pairs]
    if len(labels) != len(pairs):
        raise ConfigurationError(f"labels has {len(labels)} names for {len(pairs)} problems; give one per problem")
    started = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    t0 = time.perf_counter()
    specs = _worker_backends(names) if jobs > 1 else []
    jobs_list = [(str(d), str(p), reader, n, timeout) for d, p in pairs for n in names]
    results: list[Any] = [None] * len(jobs_list)
    done_per_problem = [0] * len(pairs)
    finished: list[ProblemResult | None] = [None] * len(pairs)
    next_to_report = 0
    bar = _bar(len(jobs_list), 0, progress, "compare", mininterval=1.0)

    def collect(i: int, value: tuple[CompareRow | None, str, bool | None]) -> None:
        nonlocal next_to_report
        results[i] = value
        k = i // len(names)
        done_per_problem[k] += 1
        bar.update(1)
        if done_per_problem[k] == len(names):
            finished[k] = _problem_result(labels[k], pairs[k], results[k * len(names):(k + 1) * len(names)])
        while next_to_report < len(pairs) and finished[next_to_report] is not None:
            if on_result is not None:
                with _quiet_bar(bar):  # what on_result prints must not be drawn over by the bar
                    on_result(finished[next_to_report])
            next_to_report += 1

    try:
        if jobs == 1:
            for i, job in enumerate(jobs_list):
                bar.set_postfix_str(f"{labels[i // len(names)]} {job[3]}", refresh=False)
                collect(i, _job(*job))
        else:
            # Spawned, not forked: see ``jobs`` above. Not capped at the CPUs: a planner run mostly waits.
            pool = LocalExecutor(jobs, start_method="spawn", initializer=_init_worker, initargs=(specs,), cap=False)
            for i, value in pool.map_unordered(_job, jobs_list):
                if isinstance(value, BaseException):  # _job raised, or its worker died (e.g. out of memory)
                    row = CompareRow(jobs_list[i][3], STATUS_ERROR,
                                     message=f"the worker process failed: {type(value).__name__}: {value}")
                    value = (row, "", None)
                collect(i, value)
    finally:
        bar.close()
    problems = [pr for pr in finished if pr is not None]
    return Comparison(
        planners=list(names),
        problems=problems,
        summary=summarise(problems, names),
        timeout=timeout,
        jobs=jobs,
        reader=reader,
        wall_time=time.perf_counter() - t0,
        started=started,
    )


def _problem_result(label: str, pair: tuple[str | Path, str | Path],
                    values: Sequence[tuple[CompareRow | None, str, bool | None]]) -> ProblemResult:
    pr = ProblemResult(label, str(pair[0]), str(pair[1]))
    read_errors = [err for row, err, _ in values if row is None]
    if read_errors:
        pr.read_error = read_errors[0]
        return pr
    pr.rows = [row for row, _, _ in values]
    pr.uses_costs = values[0][2]
    pr.best_cost = finish_rows(pr.rows)
    return pr


@contextlib.contextmanager
def _quiet_bar(bar: Any) -> Iterator[None]:
    if isinstance(bar, _NoBar):
        yield
        return
    with bar.external_write_mode(file=sys.stdout):
        yield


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
    executor: Executor | None = None,
) -> None:
    """Train with each row's plan (rows without a plan are skipped) and store the summaries in ``row.learning``.

    Args:
        rows: the comparison's rows; each with a plan gets one summary per learner.
        task: the task the plans solve (for their potentials).
        env: the pair or env id to train on.
        learners: ``"sarsa"`` and/or ``"dyna-q"``.
        runs: runs per (plan, learner), seeds ``seed, seed + 1, ...``.
        episodes: episodes per run.
        seed: the first run's seed.
        executor: where the (plan, learner) trainings run (a local pool or Ray, see
            :mod:`planshape.experiments.executors`); ``None`` trains here, one after another. The
            summaries do not depend on it.
    """
    cells, items = [], []
    for row in rows:
        if row.plan is None:
            continue
        pot = plan_potential(task, row.plan)
        for learner in learners:
            cells.append((row, learner))
            items.append((env, pot, learner, runs, episodes, seed))
    if executor is None:
        results = enumerate(_train(*args) for args in items)
    else:
        results = executor.map_unordered(_train, items)
    for i, summary in results:
        row, learner = cells[i]
        if isinstance(summary, BaseException):
            raise PlanshapeError(f"training {learner} with {row.backend}'s plan failed: "
                                 f"{type(summary).__name__}: {summary}") from summary
        row.learning[learner] = summary


def _train(env: str, pot: Any, learner: str, runs: int, episodes: int, seed: int) -> dict[str, Any]:
    # Module level: an executor's workers import it by name.
    return train_potential(env, pot, learner=learner, runs=runs, episodes=episodes, seed=seed)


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


def _aligned(head: Sequence[str], body: Sequence[Sequence[str]], right: Iterable[int] = ()) -> str:
    right = set(right)
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(cells, widths)))

    lines = [line(head).rstrip(), "  ".join("-" * w for w in widths), *(line(b).rstrip() for b in body)]
    return "\n".join(lines) + "\n"


def _notes(r: CompareRow) -> str:
    notes = []
    if r.disagreement:
        notes.append(f"DISAGREES: {r.disagreement}")
    if r.deterministic is False:
        notes.append("non-deterministic")
    if r.status in (STATUS_ERROR, STATUS_NOT_INSTALLED, STATUS_UNSUPPORTED) and r.message:
        notes.append(" ".join(r.message.split())[:160])
    return "; ".join(notes)


def _up_validated(r: CompareRow) -> bool:
    return r.plan is not None and any(v.startswith("up:") for v in r.validated_by)


def _validated(r: CompareRow) -> str:
    if r.plan is None:
        return "-"
    return "+".join("replay" if v == "planshape" else "UP" if v.startswith("up:") else v for v in r.validated_by)


def format_problem_table(pr: ProblemResult) -> str:
    """One problem's table: backend, status, steps, cost, time, validated, notes.

    The status of a plan is ``optimal`` or ``satisficing``; ``validated`` says who checked it
    (``replay``: planshape's replay to the goal; ``UP``: unified-planning's plan validator too).
    """
    title = f"{pr.label} ({pr.problem})"
    if pr.read_error:
        return f"{title}\n  {STATUS_NOT_READ}: {' '.join(pr.read_error.split())[:300]}\n"
    best = "-" if pr.best_cost is None else format(pr.best_cost, "g")
    title += f", best known cost {best}"
    head = ["backend", "status", "steps", "cost", "time [s]", "validated", "notes"]
    body = [[r.backend, r.status, _fmt(r.length), _fmt(r.cost, "g"), _fmt(r.time, ".2f"), _validated(r), _notes(r)]
            for r in pr.rows]
    return title + "\n" + _aligned(head, body, right=(2, 3, 4))


def format_summary(cmp: Comparison) -> str:
    """The per-backend summary: coverage, IPC quality, cost against the best known, times, failures."""
    n = len(cmp.problems)
    head = ["backend", "guarantee", "deterministic", "solved", "quality", "at best", "cost/best", "total [s]",
            "median [s]", "optimal plans", "UP-validated", "unsolvable", "no plan", "time-outs", "unsupported",
            "invalid", "errors", "wrong claims"]
    det = {True: "yes", False: "NO", None: "?"}
    body = [
        [s.backend, s.guarantee, det[s.deterministic], f"{s.solved}/{n}", f"{s.quality:.2f}", str(s.at_best),
         _fmt(s.cost_ratio, ".3f"), f"{s.total_time:.1f}", _fmt(s.median_time, ".2f"), str(s.optimal_plans),
         str(s.up_validated),
         str(s.unsolvable), str(s.no_plan), str(s.timeouts), str(s.unsupported), str(s.invalid), str(s.errors),
         str(s.disagreements)]
        for s in cmp.summary
    ]
    return _aligned(head, body, right=range(3, len(head)))


def format_disagreements(lines: Sequence[str]) -> str:
    """The wrong claims, loudly; or one line saying there are none."""
    if not lines:
        return ("agreement: every plan labelled optimal has the best known cost, and no backend claimed "
                "unsolvable where another found a plan\n")
    out = [f"!! {len(lines)} DISAGREEMENT(S): a backend's claim is contradicted by a valid plan"]
    out += [f"!!   {line}" for line in lines]
    return "\n".join(out) + "\n"


__all__ = [
    "STATUS_INVALID",
    "STATUS_NOT_READ",
    "STATUS_UNSUPPORTED",
    "BackendSummary",
    "CompareRow",
    "Comparison",
    "ProblemResult",
    "add_learning",
    "add_low_level_cost",
    "check_planner_names",
    "compare_planners",
    "compare_problems",
    "corpus_problems",
    "default_planners",
    "finish_rows",
    "format_disagreements",
    "format_problem_table",
    "format_summary",
    "format_table",
    "machine_info",
    "not_installed_planners",
    "plan_flag_order",
    "problem_label",
    "problems_in",
    "run_backend",
    "summarise",
]
