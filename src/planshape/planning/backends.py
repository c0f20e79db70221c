r"""Planner backends, one registry.

Each backend turns a :class:`~planshape.planning.task.Task` into a validated
:class:`~planshape.planning.plan.Plan`. Backends are imported lazily, so a missing
planner costs nothing until it is asked for, and then says what to install.

=====================  ===========  =========================================================
name                   guarantee    what runs
=====================  ===========  =========================================================
``pyperplan``          satisficing  pyperplan through unified-planning (up-pyperplan)
``fast-downward``      satisficing  Fast Downward (lama-first) through unified-planning
``fast-downward-opt``  optimal      Fast Downward (A*, admissible heuristic) through UP
``symk-opt``           optimal      SymK symbolic search through unified-planning
``tarski-bfs``         optimal*     tarski's grounding, then breadth-first search here
``file``               (as given)   a plan file the user brings, validated step by step
=====================  ===========  =========================================================

\\* optimal in plan length; on tasks with action costs it is only satisficing.

Planner processes (Fast Downward, SymK) run in a private temporary folder each, removed afterwards,
so solves started at once in one current folder never see each other's files and nothing is
written into the current folder.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import multiprocessing
import os
import shutil
import signal
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planshape.errors import (
    ConfigurationError,
    NoPlanFoundError,
    PlannerNotInstalledError,
    PlannerTimeoutError,
    PlanningError,
    UnknownPlannerError,
    UnsolvableError,
)
from planshape.planning.names import closest
from planshape.planning.plan import OPTIMAL, SATISFICING, Plan, make_plan
from planshape.planning.task import Task

if TYPE_CHECKING:
    from unified_planning.engines import PlanGenerationResultStatus

Solver = Callable[[Task, "float | None", dict], Plan]


@dataclass(frozen=True)
class Backend:
    """A registered planner backend.

    Attributes:
        name: the registry key.
        description: one line for listings.
        optimal: whether the backend guarantees optimal plans.
        requires: Python modules that must be importable for it to run.
        install_hint: what to install when they are missing.
        solver: ``solver(task, timeout, options) -> Plan``.
        up_engine: the unified-planning engine name, for UP backends.
    """

    name: str
    description: str
    optimal: bool
    requires: tuple[str, ...]
    install_hint: str
    solver: Solver
    up_engine: str | None = None

    def available(self) -> bool:
        """Whether the backend can run here."""
        return all(importlib.util.find_spec(m) is not None for m in self.requires)


@dataclass(frozen=True)
class PlannerInfo:
    """A row of :func:`planners`."""

    name: str
    available: bool
    optimal: bool
    description: str
    install_hint: str


_REGISTRY: dict[str, Backend] = {}


def register_backend(backend: Backend) -> None:
    """Add a backend to the registry (a later registration of the same name replaces it)."""
    _REGISTRY[backend.name] = backend


def get_backend(name: str) -> Backend:
    """The backend of a name.

    Raises:
        UnknownPlannerError: no backend has that name (names the closest).
    """
    try:
        return _REGISTRY[name]
    except KeyError:
        raise UnknownPlannerError(
            f"no planner backend named {name!r} ({closest(name, _REGISTRY)}); "
            f"registered: {', '.join(_REGISTRY)}"
        ) from None


def planners() -> list[PlannerInfo]:
    """The registered backends, with whether each is available here."""
    return [PlannerInfo(b.name, b.available(), b.optimal, b.description, b.install_hint) for b in _REGISTRY.values()]


#: The longest time-out :func:`solve` accepts, in seconds (about 11.6 days): the waits on planner
#: processes overflow beyond it (e.g. ``1e308``); ``None`` waits without a limit.
MAX_TIMEOUT = 1e6


def solve(
    task: Task,
    planner: str = "fast-downward-opt",
    *,
    timeout: float | None = 60.0,
    plan_file: str | Path | None = None,
) -> Plan:
    """Solve a task with a registered backend and return the validated plan.

    Args:
        task: the task, from :func:`planshape.load_task`.
        planner: a backend name (see :func:`planners`).
        timeout: seconds before :class:`~planshape.errors.PlannerTimeoutError`, positive and at most
            :data:`MAX_TIMEOUT` (nan and inf are refused); ``None`` waits.
        plan_file: with ``planner="file"``, the IPC plan file to read.

    A planner process runs in a private folder under the system's temporary folder (``TMPDIR``),
    removed when it ends, also on an error or a time-out; solves may run at once in one current
    folder (e.g. in the workers of a vectorised env), and none writes into it.

    Raises:
        UnknownPlannerError: no backend has that name.
        PlannerNotInstalledError: the backend is not installed here.
        UnsolvableError: the planner proved that no plan reaches the goal.
        PlannerTimeoutError: the planner ran out of time.
        PlanningError: any other planner failure; each error says what to do in its message.
    """
    if timeout is not None and (
        isinstance(timeout, bool) or not isinstance(timeout, int | float) or not 0 < timeout <= MAX_TIMEOUT
    ):  # `not 0 < t` also rejects nan, which would never time out
        raise ConfigurationError(
            f"timeout must be a positive number of seconds up to {MAX_TIMEOUT:g}, or None to wait without a "
            f"limit, got {timeout!r}"
        )
    backend = get_backend(planner)
    if plan_file is not None and planner != "file":
        raise ConfigurationError(f"plan_file is only read by planner='file', got planner={planner!r}")
    if not backend.available():
        raise PlannerNotInstalledError(
            f"planner {planner!r} is not installed here: {backend.install_hint}"
        )
    return backend.solver(task, timeout, {"plan_file": plan_file})


# ----------------------------------------------------------------------------- unified-planning backends


def _up_problem(task: Task) -> Any:
    if task.up_problem is not None:
        return task.up_problem
    from planshape.planning.readers import read_up_problem

    return read_up_problem(task.domain_path, task.problem_path)


def _up_plan_actions(plan: Any) -> list[tuple[str, ...]]:
    return [
        (ai.action.name, *(p.object().name if p.is_object_exp() else str(p) for p in ai.actual_parameters))
        for ai in plan.actions
    ]


def _status_enum() -> type[PlanGenerationResultStatus]:
    from unified_planning.engines import PlanGenerationResultStatus

    return PlanGenerationResultStatus


# ----------------------------------------------------------------------------- private working folders
#
# Fast Downward and SymK write their intermediate files (output.sas) into the folder they run in, and
# unified-planning starts them (PDDLPlanner._solve -> subprocess.Popen, no cwd=) in the caller's current
# folder. Planners started at once in one folder (a SubprocVecEnv of shaped envs) then read each other's
# output.sas: false "unsolvable" proofs, invalid plans, crashes. So every run gets a private folder that is
# removed afterwards. How the planner gets into it:
# - not os.chdir: the current folder belongs to the whole process, its other threads included;
# - not a forked child per run that changes its own folder: forking a process with threads (torch, SB3's
#   workers) can deadlock, and Windows has no fork;
# - not an engine option: up-fast-downward passes no driver option through (FD's --sas-file would
#   cover only one file anyway), and UP's own temporary folder only holds the PDDL and plan files;
# - so the engine's command line is prefixed with a tiny launcher that enters the private folder and
#   execs the planner. The planner process keeps the pid (and the session) UP started, so UP's time-out
#   still kills its process group, and the launcher is the only process whose folder changes. Its cost is
#   one interpreter start-up without site (about 20 ms) per planner run.
# Backends that run in this process (pyperplan, tarski-bfs, file) start no planner process and write no file.

_LAUNCHER = (
    "import os, sys\n"
    "os.chdir(sys.argv[1])\n"
    # Windows has no exec that keeps the pid, the pipes and the exit code: run the planner and forward.
    "if os.name == 'nt':\n"
    "    import subprocess\n"
    "    sys.exit(subprocess.call(sys.argv[2:]))\n"
    "os.execv(sys.argv[2], sys.argv[2:])\n"
)


@contextlib.contextmanager
def _private_folder() -> Iterator[str]:
    """A fresh folder under the system's temporary folder (``TMPDIR``), removed on the way out.

    Removed also after an error or a time-out; a planner process that is still dying may write into it
    for a moment after it was killed, hence the retries.
    """
    path = tempfile.mkdtemp(prefix="planshape-planner-")
    try:
        yield path
    finally:
        for attempt in range(5):
            try:
                shutil.rmtree(path)
                break
            except FileNotFoundError:
                break
            except OSError:
                time.sleep(0.05 * (attempt + 1))
        else:
            warnings.warn(f"could not remove the planner's working folder {path}; remove it by hand",
                          stacklevel=3)


def _launch_in(workdir: str, make_cmd: Callable[..., list[str]], *args: Any) -> list[str]:
    cmd = list(make_cmd(*args))
    # The launcher changes folder before it execs cmd[0]: a relative program path would then be wrong.
    program = cmd[0] if os.path.isabs(cmd[0]) else (shutil.which(cmd[0]) or os.path.abspath(cmd[0]))
    return [sys.executable, "-I", "-S", "-c", _LAUNCHER, workdir, program, *cmd[1:]]


def _run_planner_in(planner: Any, workdir: str) -> None:
    """Make a unified-planning engine start its planner process in ``workdir`` (see the comment above).

    Raises:
        PlanningError: the engine starts a planner process but not through the hook this relies on
            (a unified-planning release that changed it); running it anyway would write into the
            current folder.
    """
    from unified_planning.engines import PDDLPlanner

    if not isinstance(planner, PDDLPlanner):
        return  # an engine in this process (pyperplan): it starts no planner process
    hooks = [name for name in ("_get_cmd", "_get_anytime_cmd") if callable(getattr(planner, name, None))]
    if "_get_cmd" not in hooks:
        raise PlanningError(
            f"{type(planner).__name__} has no _get_cmd, so planshape cannot give it a private working folder "
            "and will not let it write into the current folder; install the unified-planning version "
            "planshape requires (see pyproject.toml)"
        )
    for name in hooks:
        # An instance attribute shadows the class's method, for this engine object only.
        setattr(planner, name, functools.partial(_launch_in, workdir, getattr(planner, name)))


def _up_solve_raw(
    engine: str, problem: Any, timeout: float | None, workdir: str | None = None
) -> tuple[PlanGenerationResultStatus, list[tuple[str, ...]], str]:
    """Run a UP engine; return (its result status, the plan's actions, log text).

    ``workdir``: the folder the planner process runs in; ``None`` makes a private one for this run.
    """
    from unified_planning.shortcuts import OneshotPlanner, get_environment

    env = get_environment()
    env.credits_stream = None  # the engines' credit banners stay quiet
    with contextlib.ExitStack() as stack:
        if workdir is None:
            workdir = stack.enter_context(_private_folder())
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # e.g. pyperplan's "does not support timeout"
            with OneshotPlanner(name=engine) as planner:
                _run_planner_in(planner, workdir)
                result = planner.solve(problem, timeout=timeout, output_stream=None)
    logs = "\n".join(str(log.message) for log in (result.log_messages or []))
    actions = _up_plan_actions(result.plan) if result.plan is not None else []
    return result.status, actions, logs


_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


def _die_with_parent() -> None:
    """Ask Linux to SIGKILL this process when its parent dies (elsewhere: nothing to do)."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)


def _forked(engine: str, problem: Any, timeout: float | None, conn: Any, workdir: str | None = None) -> None:
    # Killed with the parent: a parent that is SIGKILLed cannot stop the child, and a child of
    # its own session is not reached by a signal to the parent's process group either.
    parent = os.getppid()
    _die_with_parent()
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)
    # A session of its own, so that the parent can stop this process and anything it starts at once.
    with contextlib.suppress(OSError):
        os.setsid()
    try:
        conn.send(("ok", _up_solve_raw(engine, problem, timeout, workdir)))
    except Exception as exc:  # report, the parent raises
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def _stop(proc: Any) -> None:
    """Kill a child started by :func:`_run_in_child` (and its process group) and reap it."""
    if proc.is_alive():
        with contextlib.suppress(OSError):
            os.killpg(proc.pid, signal.SIGKILL)  # the child leads its own group once setsid ran
        with contextlib.suppress(OSError):
            proc.kill()
    proc.join()


def _run_in_child(
    engine: str, problem: Any, timeout: float, workdir: str | None = None
) -> tuple[PlanGenerationResultStatus, list[tuple[str, ...]], str]:
    """Run a UP engine in a forked child, stopped after ``timeout`` seconds.

    For engines that ignore UP's timeout (pyperplan): the child gets the timeout too, for an
    engine that honours it, and the parent kills the child when it has not answered in time.
    """
    status = _status_enum()
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_forked, args=(engine, problem, timeout, child, workdir), daemon=True)
    proc.start()
    child.close()
    try:
        if not parent.poll(timeout):
            return status.TIMEOUT, [], ""
        try:
            kind, payload = parent.recv()
        except EOFError:
            kind, payload = "died", None
    finally:
        _stop(proc)
        parent.close()
    if kind == "died":
        raise PlanningError(f"{engine} stopped without an answer (exit code {proc.exitcode})")
    if kind == "error":
        raise PlanningError(f"{engine} failed: {payload}")
    return payload


def _guarantees_optimal(engine: str, problem: Any) -> bool:
    """Whether the UP engine declares a cost-optimality guarantee for this problem's kind.

    Fast Downward's and SymK's optimal configurations answer ``SOLVED_SATISFICING`` for plans
    they are guaranteed to have found optimally; their declared guarantee (UP's engine
    metadata) is what tells.
    """
    from unified_planning.engines import OptimalityGuarantee
    from unified_planning.shortcuts import get_environment

    cls = get_environment().factory.engine(engine)
    return bool(cls.satisfies(OptimalityGuarantee.SOLVED_OPTIMALLY) and cls.supports(problem.kind))


def _make_up_solver(engine: str, native_timeout: bool) -> Solver:
    def solver(task: Task, timeout: float | None, options: dict) -> Plan:
        status = _status_enum()
        problem = _up_problem(task)
        start = time.perf_counter()
        # Made here, in this process, so that it is removed even when a child running the engine is killed.
        with _private_folder() as workdir:
            if timeout is not None and not native_timeout:
                result, actions, logs = _run_in_child(engine, problem, timeout, workdir)
            else:
                try:
                    result, actions, logs = _up_solve_raw(engine, problem, timeout, workdir)
                except PlanningError:
                    raise
                except Exception as exc:
                    raise PlanningError(
                        f"planner {engine!r} failed on {task.name}: {type(exc).__name__}: {exc}"
                    ) from None
        wall = time.perf_counter() - start
        if result in (status.SOLVED_SATISFICING, status.SOLVED_OPTIMALLY):
            # Optimal when the engine says so for this plan, or guarantees it for this kind of task.
            certified = result is status.SOLVED_OPTIMALLY or _guarantees_optimal(engine, problem)
            label = OPTIMAL if certified else SATISFICING
            return make_plan(task, actions, backend=_NAMES[engine], status=label, wall_time=wall)
        if result is status.UNSOLVABLE_PROVEN:
            raise UnsolvableError(
                f"{engine} proved that {task.name} has no plan; "
                "check the goal, the initial state and the action preconditions"
            )
        if result is status.UNSOLVABLE_INCOMPLETELY:
            raise NoPlanFoundError(
                f"{engine} found no plan for {task.name} but did not prove that none exists (its search is "
                "incomplete); try a complete planner such as fast-downward-opt or tarski-bfs"
            )
        if result is status.TIMEOUT:
            within = f" within {timeout:g} s" if timeout is not None else ""
            raise PlannerTimeoutError(
                f"{engine} found no plan for {task.name}{within}; raise timeout= or try another planner"
            )
        detail = f": {logs.strip()[-500:]}" if logs.strip() else ""
        raise PlanningError(f"{engine} ended with status {result.name} on {task.name}{detail}")

    return solver


_NAMES: dict[str, str] = {}


def _register_up(name: str, engine: str, optimal: bool, package: str, module: str, native_timeout: bool,
                 description: str) -> None:
    _NAMES[engine] = name
    register_backend(
        Backend(
            name=name,
            description=description,
            optimal=optimal,
            requires=("unified_planning", module),
            install_hint=f"pip install {package}  (it is a dependency of planshape; reinstall planshape)",
            solver=_make_up_solver(engine, native_timeout),
            up_engine=engine,
        )
    )


_register_up("pyperplan", "pyperplan", False, "up-pyperplan", "up_pyperplan", False,
             "pyperplan (greedy best-first search) via unified-planning")
_register_up("fast-downward", "fast-downward", False, "up-fast-downward", "up_fast_downward", True,
             "Fast Downward, LAMA-first configuration, via unified-planning")
_register_up("fast-downward-opt", "fast-downward-opt", True, "up-fast-downward", "up_fast_downward", True,
             "Fast Downward, A* with an admissible heuristic, via unified-planning")
_register_up("symk-opt", "symk-opt", True, "up-symk", "up_symk", True,
             "SymK, optimal symbolic search, via unified-planning")


# ----------------------------------------------------------------------------- tarski-bfs


def _tarski_bfs(task: Task, timeout: float | None, options: dict) -> Plan:
    from tarski.grounding import NaiveGroundingStrategy

    from planshape.atoms import make_atom
    from planshape.planning.readers import _read_tarski
    from planshape.planning.search import breadth_first_plan, encode_task

    start = time.perf_counter()
    problem = _read_tarski(task.domain_path, task.problem_path)
    bindings = NaiveGroundingStrategy(problem).ground_actions()
    names = {
        make_atom(action, (str(c.name) for c in binding)) for action, combos in bindings.items() for binding in combos
    }
    # tarski enumerates every type-consistent binding; the task's relaxed-reachable ones are the useful subset.
    actions = [a for name, a in task.actions.items() if name in names]
    bt = encode_task(task, actions)
    remaining = None
    if timeout is not None:
        remaining = timeout - (time.perf_counter() - start)
        if remaining <= 0:
            raise PlannerTimeoutError(
                f"tarski-bfs used its {timeout:g} s reading and grounding {task.name}; raise the timeout"
            )
    steps = breadth_first_plan(bt, timeout=remaining)
    status = SATISFICING if task.uses_costs else OPTIMAL
    return make_plan(task, [bt.actions[k] for k in steps], backend="tarski-bfs", status=status,
                     wall_time=time.perf_counter() - start)


register_backend(
    Backend(
        name="tarski-bfs",
        description="tarski's grounding, then breadth-first search (optimal in plan length)",
        optimal=True,
        requires=("tarski",),
        install_hint="pip install tarski  (it is a dependency of planshape; reinstall planshape)",
        solver=_tarski_bfs,
    )
)


# ----------------------------------------------------------------------------- file


def _file(task: Task, timeout: float | None, options: dict) -> Plan:
    from planshape.planning.plan_file import read_plan

    path = options.get("plan_file")
    if path is None:
        raise ConfigurationError("planner='file' needs plan_file=PATH (an IPC plan file)")
    return read_plan(task, path)


register_backend(
    Backend(
        name="file",
        description="a plan file you bring (IPC format), validated step by step",
        optimal=False,
        requires=(),
        install_hint="",
        solver=_file,
    )
)
