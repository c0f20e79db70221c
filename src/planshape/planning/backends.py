r"""Planner backends, one registry.

Each backend turns a :class:`~planshape.planning.task.Task` into a validated
:class:`~planshape.planning.plan.Plan`. The registry holds:

* every **one-shot planner of unified-planning's engine factory** that is installed, under its UP name
  (``fast-downward``, ``fast-downward-opt``, ``symk``, ``symk-opt``, ``pyperplan``, ``pyperplan-opt``, and with
  ``pip install "planshape[planners]"``: ``enhsp``, ``enhsp-opt``, ``enhsp-any``, ``tamer``, ``lpg``,
  ``lpg-anytime``, ``lpg-repairer``, ``aries``); found lazily, on the first :func:`planners` or on the first
  name the static registry does not know, so ``import planshape`` builds no factory. Known engines that are
  not installed are listed too, with what to install;
* ``bfs``: breadth-first search over planshape's own grounding (:mod:`planshape.planning.bfs`);
  ``tarski-bfs`` is a deprecated alias of it;
* ``file``: a plan file the user brings, validated step by step;
* backends registered with :func:`register_up_engine` (a UP engine under a name of one's own) or
  :func:`register_backend` (any planner).

A UP engine's plan is labelled optimal only when the engine returned ``SOLVED_OPTIMALLY`` or declares the
optimality guarantee for the task's kind (UP's engine metadata), never by a registry flag. With a time-out,
every UP engine runs in a child process that is killed, with every process it started, at the deadline.
Every plan is replayed by planshape and validated by UP's plan validator
(:func:`~planshape.planning.plan.validate_plan`) before :func:`solve` returns it.

Planner processes (Fast Downward, SymK, ENHSP, LPG) run in a private temporary folder each, removed
afterwards, so solves started at once in one current folder never see each other's files and nothing is
written into the current folder.
"""

from __future__ import annotations

import importlib.util
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planshape.errors import (
    BackendNameError,
    ConfigurationError,
    NoPlanFoundError,
    PlannerNotInstalledError,
    PlannerTimeoutError,
    PlannerUnsupportedError,
    PlanningError,
    UnknownPlannerError,
    UnsolvableError,
)
from planshape.planning.names import closest
from planshape.planning.plan import OPTIMAL, SATISFICING, Plan, make_plan, validate_plan
from planshape.planning.task import Task

Solver = Callable[[Task, "float | None", dict], Plan]
"""``solver(task, timeout, options) -> Plan``; ``options`` holds ``backend`` (the name asked for, to label
the plan with), ``seed`` and ``plan_file``."""


@dataclass(frozen=True)
class Backend:
    """A registered planner backend.

    Attributes:
        name: the registry key.
        description: one line for listings.
        optimal: whether the backend guarantees optimal plans; ``None`` for a UP engine, whose guarantee
            comes from its metadata (per kind of task).
        requires: Python modules that must be importable for it to run.
        install_hint: what to install when they are missing.
        solver: ``solver(task, timeout, options) -> Plan`` (see :data:`Solver`).
        up_engine: the unified-planning engine name, for UP backends.
        deterministic: whether it returns the same plan in every run and process (``None``: not measured).
        optimal_for: ``optimal_for(task) -> bool``, whether its plan for this task is guaranteed optimal
            (``None``: ``optimal`` for every task).
        source: ``"planshape"``, ``"unified-planning"`` (found in UP's factory) or ``"user"``.
    """

    name: str
    description: str
    optimal: bool | None
    requires: tuple[str, ...]
    install_hint: str
    solver: Solver
    up_engine: str | None = None
    deterministic: bool | None = None
    optimal_for: Callable[[Task], bool] | None = None
    source: str = "user"

    def available(self) -> bool:
        """Whether the backend can run here (for a UP engine: whether UP's factory has it)."""
        if not all(importlib.util.find_spec(m) is not None for m in self.requires):
            return False
        if self.up_engine is None:
            return True
        from planshape.planning.engines import engine_installed

        return engine_installed(self.up_engine)

    def guarantees_optimal(self, task: Task) -> bool:
        """Whether this backend's plan for ``task`` is guaranteed optimal (in cost)."""
        if self.optimal_for is not None:
            return bool(self.optimal_for(task))
        if self.up_engine is not None and self.optimal is None:
            from planshape.planning.engines import guarantees_optimal

            return guarantees_optimal(self.up_engine, _up_problem(task).kind)
        return bool(self.optimal)


@dataclass(frozen=True)
class PlannerInfo:
    """A row of :func:`planners`.

    Attributes:
        name: the backend name, for :func:`solve`, ``shape_env`` and configs.
        installed: whether it runs here.
        optimal: whether it declares an optimality guarantee (for a UP engine: for the kinds of task it
            supports, UP's metadata; ``None`` when it is not installed and cannot be asked). Per task, use
            :meth:`optimal_for`.
        deterministic: whether it returns the same plan in every run and process, with the seed
            :func:`solve` passes where the engine takes one; ``None``: not measured.
        seeded: whether :func:`solve` passes its ``seed`` to the planner.
        description: one line.
        install_hint: what to install when it is not installed (empty when it is).
        up_engine: the unified-planning engine it runs, or ``None``.
        source: ``"planshape"``, ``"unified-planning"`` or ``"user"``.
    """

    name: str
    installed: bool
    optimal: bool | None
    deterministic: bool | None
    seeded: bool
    description: str
    install_hint: str
    up_engine: str | None = None
    source: str = "planshape"
    _backend: Backend | None = field(default=None, repr=False, compare=False)

    @property
    def available(self) -> bool:
        """The same as ``installed`` (the older name)."""
        return self.installed

    def optimal_for(self, task: Task) -> bool:
        """Whether the planner's plan for this task is guaranteed optimal (False when it is not installed)."""
        if not self.installed or self._backend is None:
            return False
        return self._backend.guarantees_optimal(task)


_REGISTRY: dict[str, Backend] = {}
#: Deprecated names: the backend each stands for.
_ALIASES: dict[str, str] = {"tarski-bfs": "bfs"}


def _add(backend: Backend) -> None:
    _REGISTRY[backend.name] = backend


def _check_name(name: Any, replace: bool) -> None:
    if not isinstance(name, str) or not name or any(c.isspace() for c in name):
        raise BackendNameError(f"a backend name must be a non-empty string without spaces, got {name!r}")
    _discover()
    taken = name in _REGISTRY or name in _ALIASES
    if taken and not replace:
        what = f"the deprecated alias of {_ALIASES[name]!r}" if name in _ALIASES else repr(_REGISTRY[name].description)
        raise BackendNameError(
            f"a backend named {name!r} is already registered ({what}); choose another name, or pass "
            "replace=True to replace it"
        )


def register_backend(backend: Backend, *, replace: bool = False) -> None:
    """Register a planner backend of one's own (any planner, in or outside unified-planning).

    Args:
        backend: the backend; its ``solver(task, timeout, options)`` returns a
            :class:`~planshape.planning.plan.Plan` (make it with :func:`~planshape.planning.plan.make_plan`,
            which replays the actions). :func:`solve` validates the plan again before returning it.
        replace: replace a backend of the same name; without it a taken name is an error.

    Raises:
        BackendNameError: the name is taken (also by a UP engine or a deprecated alias) and ``replace`` is
            false, or it is not a usable name.
    """
    if not isinstance(backend, Backend):
        raise ConfigurationError(f"register_backend needs a Backend, got {type(backend).__name__}: {backend!r}")
    _check_name(backend.name, replace)
    _add(backend)


def unregister_backend(name: str) -> None:
    """Remove a registered backend.

    Raises:
        UnknownPlannerError: no backend has that name.
    """
    get_backend(name)
    del _REGISTRY[name]


def register_up_engine(
    name: str,
    engine: str,
    *,
    description: str | None = None,
    deterministic: bool | None = None,
    replace: bool = False,
) -> Backend:
    """Register a unified-planning engine under a planshape name (several names may run one engine).

    The engine is any one-shot planner in UP's factory, including one added with
    ``get_environment().factory.add_engine(...)``. Its plans are labelled optimal when it declares the
    guarantee for the task's kind, as for the engines found in the factory.

    Args:
        name: the planshape name (for :func:`solve`, ``shape_env``, configs).
        engine: the UP factory name of the engine.
        description: one line for ``planshape planners``.
        deterministic: whether it returns the same plan every run; default: what planshape measured for
            that engine, else ``None`` (not measured).
        replace: replace a backend of the same name.

    Returns:
        the registered backend.

    Raises:
        BackendNameError: the name is taken and ``replace`` is false.
        UnknownPlannerError: UP's factory has no one-shot planner of that name and planshape knows no
            package that provides it.
    """
    from planshape.planning.engines import DETERMINISTIC, UP_PLANNER_PACKAGES, install_hint, oneshot_engines

    if not isinstance(engine, str) or (engine not in oneshot_engines() and engine not in UP_PLANNER_PACKAGES):
        raise UnknownPlannerError(
            f"unified-planning's factory has no one-shot planner named {engine!r} "
            f"({closest(str(engine), oneshot_engines())}); installed: {', '.join(oneshot_engines())}"
        )
    _check_name(name, replace)
    backend = _up_backend(
        name, engine, description or f"unified-planning's {engine}",
        DETERMINISTIC.get(engine) if deterministic is None else deterministic, install_hint(engine), "user",
    )
    _add(backend)
    return backend


def get_backend(name: str) -> Backend:
    """The backend of a name (a deprecated alias warns and gives the backend it stands for).

    Raises:
        UnknownPlannerError: no backend has that name (names the closest).
    """
    if not isinstance(name, str):
        raise UnknownPlannerError(f"a planner name is a string, got {type(name).__name__}: {name!r}")
    if name in _ALIASES:
        warnings.warn(f"planner {name!r} is deprecated and runs {_ALIASES[name]!r} (breadth-first search over "
                      f"planshape's grounding); use planner={_ALIASES[name]!r}", DeprecationWarning, stacklevel=3)
        name = _ALIASES[name]
    if name not in _REGISTRY:
        _discover()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise UnknownPlannerError(
            f"no planner backend named {name!r} ({closest(name, _REGISTRY)}); "
            f"registered: {', '.join(_REGISTRY)}"
        ) from None


def planners() -> list[PlannerInfo]:
    """Every backend: planshape's, every one-shot planner of UP's factory, known ones not installed, users'.

    Deprecated aliases are not listed.
    """
    from planshape.planning.engines import takes_seed

    _discover()
    out = []
    for b in list(_REGISTRY.values()):
        installed = b.available()
        optimal = b.optimal
        if optimal is None and b.up_engine is not None and installed:
            from planshape.planning.engines import declares_optimal

            optimal = declares_optimal(b.up_engine)
        seeded = b.up_engine is not None and takes_seed(b.up_engine)
        out.append(PlannerInfo(b.name, installed, optimal, b.deterministic, seeded, b.description,
                               "" if installed else b.install_hint, b.up_engine, b.source, b))
    return out


#: The longest time-out :func:`solve` accepts, in seconds (about 11.6 days): the waits on planner
#: processes overflow beyond it (e.g. ``1e308``); ``None`` waits without a limit.
MAX_TIMEOUT = 1e6


def solve(
    task: Task,
    planner: str = "fast-downward-opt",
    *,
    timeout: float | None = 60.0,
    plan_file: str | Path | None = None,
    seed: int | None = 0,
) -> Plan:
    """Solve a task with a registered backend and return the validated plan.

    Args:
        task: the task, from :func:`planshape.load_task`.
        planner: a backend name (see :func:`planners`).
        timeout: seconds before :class:`~planshape.errors.PlannerTimeoutError`, positive and at most
            :data:`MAX_TIMEOUT` (nan and inf are refused); ``None`` waits. It covers all the backend does
            (writing the task for the planner, grounding, search); a UP engine runs in a child process that
            is killed, with everything it started, at the deadline.
        plan_file: with ``planner="file"``, the IPC plan file to read.
        seed: given to planners that take one (LPG's ``-seed``; see ``PlannerInfo.seeded``), so that the
            same seed gives the same plan; a non-negative int, or ``None`` for the planner's own choice
            (LPG: the clock). Planners that take none and vary are marked ``deterministic=False``.

    A planner process runs in a private folder under the system's temporary folder (``TMPDIR``),
    removed when it ends, also on an error or a time-out; solves may run at once in one current
    folder (e.g. in the workers of a vectorised env), and none writes into it.

    The plan is replayed to the goal by planshape and validated by unified-planning's plan validator where
    one supports the task (``Plan.validated_by``).

    Raises:
        UnknownPlannerError: no backend has that name.
        PlannerNotInstalledError: the backend is not installed here (the message says what to install).
        PlannerUnsupportedError: the planner does not support a feature of the task (it names them).
        UnsolvableError: the planner proved that no plan reaches the goal.
        NoPlanFoundError: the planner stopped without a plan and without a proof ("no plan found, not
            proven unsolvable").
        PlannerTimeoutError: the planner ran out of time.
        ValidatorDisagreementError: planshape's replay and UP's validator disagree on the plan.
        PlanningError: any other planner failure; each error says what to do in its message.
    """
    if timeout is not None and (
        isinstance(timeout, bool) or not isinstance(timeout, int | float) or not 0 < timeout <= MAX_TIMEOUT
    ):  # `not 0 < t` also rejects nan, which would never time out
        raise ConfigurationError(
            f"timeout must be a positive number of seconds up to {MAX_TIMEOUT:g}, or None to wait without a "
            f"limit, got {timeout!r}"
        )
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**31):
        raise ConfigurationError(f"seed must be an int in [0, 2**31) or None, got {seed!r}")
    backend = get_backend(planner)
    if plan_file is not None and backend.name != "file":
        raise ConfigurationError(f"plan_file is only read by planner='file', got planner={planner!r}")
    if not backend.available():
        raise PlannerNotInstalledError(f"planner {planner!r} is not installed here: {backend.install_hint}")
    plan = backend.solver(task, timeout, {"plan_file": plan_file, "backend": planner, "seed": seed})
    if not any(v.startswith("up:") for v in plan.validated_by):
        plan = validate_plan(task, plan)
    return plan


# ----------------------------------------------------------------------------- unified-planning backends


def _up_problem(task: Task) -> Any:
    if task.up_problem is not None:
        return task.up_problem
    from planshape.planning.readers import read_up_problem

    return read_up_problem(task.domain_path, task.problem_path)


def _can_fork() -> bool:
    import multiprocessing

    return "fork" in multiprocessing.get_all_start_methods()


def _make_up_solver(engine: str) -> Solver:
    def solver(task: Task, timeout: float | None, options: dict) -> Plan:
        from planshape.planning import engines

        name = options.get("backend", engine)
        start = time.perf_counter()
        status = engines.status_enum()
        problem = _up_problem(task)
        # As unified-planning does for an engine chosen by name, an engine runs also on a task of a kind it does
        # not declare (Fast Downward solves tasks with undefined numeric initial values correctly); its plan is
        # validated twice anyway, but its failures and its proofs are read in that light.
        missing = engines.unsupported_features(engine, problem.kind)
        outside = f"{name} ({engine}) does not declare support for {', '.join(missing)}, which {task.name} uses"

        def failed(detail: str) -> PlanningError:
            if missing:
                return PlannerUnsupportedError(f"{outside}, and it failed: {detail}; choose a planner that "
                                               "supports them (planshape planners)")
            return PlanningError(f"planner {name!r} failed on {task.name}: {detail}")

        seed = options.get("seed")
        # Made here, in this process, so that it is removed even when a child running the engine is killed.
        with engines.private_folder() as workdir:
            if timeout is not None and _can_fork():
                remaining = timeout - (time.perf_counter() - start)
                if remaining <= 0:
                    result, actions, logs = status.TIMEOUT, [], ""
                else:
                    try:
                        result, actions, logs = engines.run_in_child(engine, problem, remaining, workdir, seed)
                    except PlanningError as exc:
                        raise failed(str(exc)) from None
            else:  # no time-out to enforce (or no fork here: the engine's own time-out)
                try:
                    result, actions, logs = engines.run_engine(engine, problem, timeout, workdir, seed)
                except PlanningError as exc:
                    raise failed(str(exc)) from None
                except Exception as exc:
                    raise failed(f"{type(exc).__name__}: {exc}") from None
        wall = time.perf_counter() - start
        if result in (status.SOLVED_SATISFICING, status.SOLVED_OPTIMALLY):
            # Optimal when the engine says so for this plan, or guarantees it for this kind of task.
            certified = result is status.SOLVED_OPTIMALLY or engines.guarantees_optimal(engine, problem.kind)
            plan = make_plan(task, actions, backend=name, status=OPTIMAL if certified else SATISFICING,
                             wall_time=wall)
            return validate_plan(task, plan, up_problem=problem)
        if result is status.UNSOLVABLE_PROVEN and missing:
            raise NoPlanFoundError(
                f"no plan found, not proven unsolvable: {outside}, so its answer that the task has no plan is "
                "not taken as a proof; try a planner that supports them, such as fast-downward-opt or bfs"
            )
        if result is status.UNSOLVABLE_PROVEN:
            raise UnsolvableError(
                f"{name} proved that {task.name} has no plan; "
                "check the goal, the initial state and the action preconditions"
            )
        if result is status.UNSOLVABLE_INCOMPLETELY:
            raise NoPlanFoundError(
                f"no plan found, not proven unsolvable: {name} stopped without a plan for {task.name} and did not "
                "prove that none exists (its search is incomplete); try a complete planner such as "
                "fast-downward-opt or bfs"
            )
        if result is status.TIMEOUT:
            within = f" within {timeout:g} s" if timeout is not None else ""
            raise PlannerTimeoutError(
                f"{name} found no plan for {task.name}{within}; raise timeout= or try another planner"
            )
        tail = " / ".join(line.strip() for line in logs.splitlines() if line.strip())[-500:]
        detail = f" (its log ends: {tail})" if tail else ""
        if result is status.UNSUPPORTED_PROBLEM:
            raise PlannerUnsupportedError(f"{name} answered that it does not support {task.name}{detail}; choose "
                                          "another planner (planshape planners)")
        if missing:
            raise failed(f"status {result.name}{detail}")
        if result is status.MEMOUT:
            raise PlanningError(f"{name} ran out of memory on {task.name}{detail}; try another planner")
        raise PlanningError(f"{name} ended with status {result.name} on {task.name}{detail}")

    return solver


def _up_backend(name: str, engine: str, description: str, deterministic: bool | None, hint: str,
                source: str) -> Backend:
    return Backend(
        name=name,
        description=description,
        optimal=None,
        requires=("unified_planning",),
        install_hint=hint,
        solver=_make_up_solver(engine),
        up_engine=engine,
        deterministic=deterministic,
        source=source,
    )


_discovering = False


def _discover() -> None:
    """Add every one-shot planner of UP's factory, and the known ones not installed, to the registry.

    Names already registered are left as they are (planshape's, or a user's).
    """
    global _discovering
    if _discovering:
        return
    _discovering = True
    try:
        from planshape.planning import engines

        found = engines.oneshot_engines()
        known = [e for e in engines.UP_PLANNER_PACKAGES if e not in found]
        for engine in [*found, *known]:
            if engine in _REGISTRY or engine in _ALIASES:
                continue
            text = engines.DESCRIPTIONS.get(engine, f"unified-planning's {engine}")
            _add(_up_backend(engine, engine, text,
                             engines.DETERMINISTIC.get(engine), engines.install_hint(engine), "unified-planning"))
    finally:
        _discovering = False


def _builtin_up(name: str, description: str) -> None:
    from planshape.planning.engines import DETERMINISTIC, install_hint

    backend = _up_backend(name, name, description, DETERMINISTIC.get(name), install_hint(name), "planshape")
    _add(backend)


# planshape's historic names, which are UP's names too, listed first; engines.py is imported here only for
# its tables (it imports nothing heavy).
_builtin_up("pyperplan", "pyperplan (greedy best-first search) via unified-planning")
_builtin_up("fast-downward", "Fast Downward, LAMA-first configuration, via unified-planning")
_builtin_up("fast-downward-opt", "Fast Downward, A* with an admissible heuristic, via unified-planning")
_builtin_up("symk-opt", "SymK, optimal symbolic search, via unified-planning")


# ----------------------------------------------------------------------------- bfs


def _bfs(task: Task, timeout: float | None, options: dict) -> Plan:
    from planshape.planning.bfs import bfs_solve

    return bfs_solve(task, timeout, options)


_add(
    Backend(
        name="bfs",
        description="breadth-first search over planshape's grounding (optimal in plan length)",
        optimal=True,
        requires=(),
        install_hint="",
        solver=_bfs,
        deterministic=True,
        optimal_for=lambda task: not task.uses_costs,
        source="planshape",
    )
)


# ----------------------------------------------------------------------------- file


def _file(task: Task, timeout: float | None, options: dict) -> Plan:
    from planshape.planning.plan_file import read_plan

    path = options.get("plan_file")
    if path is None:
        raise ConfigurationError("planner='file' needs plan_file=PATH (an IPC plan file)")
    return read_plan(task, path)


_add(
    Backend(
        name="file",
        description="a plan file you bring (IPC format), validated step by step",
        optimal=False,
        requires=(),
        install_hint="",
        solver=_file,
        deterministic=True,
        source="planshape",
    )
)
