"""The unified-planning side of the planner backends: the engine factory, running an engine, its validator.

Every one-shot planner in unified-planning's engine factory
(``unified_planning.shortcuts.get_environment().factory``) is a planshape backend under its UP name.
This module finds them (lazily: building the factory imports every installed engine package), says
which planner packages are missing and what to install, runs an engine in a child process that is
killed at the deadline, and validates plans with UP's own plan validator.

Nothing here is imported by ``import planshape``; :mod:`planshape.planning.backends` imports it on
first use.
"""

from __future__ import annotations

import contextlib
import functools
import os
import shutil
import signal
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planshape.errors import PlanningError

if TYPE_CHECKING:
    from unified_planning.engines import PlanGenerationResultStatus


# ----------------------------------------------------------------------------- what is known about the engines

#: The pip package of each one-shot planner of unified-planning's default factory, for the install hint
#: of a planner that is not installed. The first three packages are dependencies of planshape; the
#: others come with ``pip install "planshape[planners]"``.
UP_PLANNER_PACKAGES: dict[str, str] = {
    "fast-downward": "up-fast-downward",
    "fast-downward-opt": "up-fast-downward",
    "symk": "up-symk",
    "symk-opt": "up-symk",
    "pyperplan": "up-pyperplan",
    "pyperplan-opt": "up-pyperplan",
    "enhsp": "up-enhsp",
    "enhsp-opt": "up-enhsp",
    "enhsp-any": "up-enhsp",
    "tamer": "up-tamer",
    "lpg": "up-lpg",
    "lpg-anytime": "up-lpg",
    "lpg-repairer": "up-lpg",
    "aries": "up-aries",
}
CORE_PACKAGES = frozenset({"up-fast-downward", "up-symk", "up-pyperplan"})

#: Whether an engine returns the same plan for the same task in every run and process (with the seed
#: planshape passes, where it takes one). Measured on pddl/flags and three corpus tasks, three fresh
#: processes each (docs/planners.md, "Determinism of the backends"). An engine not listed is "not measured".
DETERMINISTIC: dict[str, bool] = {
    "fast-downward": True,
    "fast-downward-opt": True,
    "symk": False,
    "symk-opt": False,
    "pyperplan": False,  # iterates over Python sets: the order follows string hash randomisation
    "pyperplan-opt": False,
    "enhsp": True,
    "enhsp-opt": True,
    "enhsp-any": True,
    "tamer": True,
    "lpg": True,  # with planshape's -seed
    "lpg-anytime": True,
    "lpg-repairer": True,
    "aries": False,  # a portfolio of parallel strategies, no seed
}

#: One line per known engine for ``planshape planners``.
DESCRIPTIONS: dict[str, str] = {
    "symk": "SymK, symbolic search, first plan (satisficing)",
    "pyperplan-opt": "pyperplan, A* with an admissible heuristic (optimal)",
    "enhsp": "ENHSP (Java), greedy best-first search, numeric planning",
    "enhsp-opt": "ENHSP (Java), A* with an admissible heuristic (optimal)",
    "enhsp-any": "ENHSP (Java), anytime configuration, first plan",
    "tamer": "Tamer, heuristic search in the process (ignores time-outs: killed at the deadline)",
    "lpg": "LPG, local search on planning graphs (seeded)",
    "lpg-anytime": "LPG, anytime configuration, first plan (seeded)",
    "lpg-repairer": "LPG's plan repairer run as a planner (seeded)",
    "aries": "Aries, constraint-based planning (parallel strategies, not seeded)",
}

#: Why the factory's meta engines are not backends: they wrap another engine for problems planshape's
#: tasks never are (oversubscription goals; replanning), and the wrapped engine is a backend itself.
META_ENGINE_MARK = "["


def install_hint(engine: str) -> str:
    """What to install to get a UP engine (a generic hint for an engine planshape does not know)."""
    package = UP_PLANNER_PACKAGES.get(engine)
    if package is None:
        return f"install the Python package that provides unified-planning's engine {engine!r}"
    if package in CORE_PACKAGES:
        return f"pip install {package}  (it is a dependency of planshape; reinstall planshape)"
    return f'pip install "planshape[planners]"  (or only: pip install {package})'


# ----------------------------------------------------------------------------- the factory


def factory() -> Any:
    """unified-planning's engine factory (built on the first call: it imports every installed engine)."""
    from unified_planning.shortcuts import get_environment

    with warnings.catch_warnings():
        # Building the factory imports every engine package; up-lpg's import of pkg_resources warns about
        # setuptools' plans, which is nothing the user can act on.
        warnings.filterwarnings("ignore", message=r".*pkg_resources", category=UserWarning)
        env = get_environment()
        env.credits_stream = None  # the engines' credit banners stay quiet
        return env.factory


def oneshot_engines() -> list[str]:
    """The names of the one-shot planners in unified-planning's factory, in the factory's order.

    Meta engines (``oversubscription[...]``, ``replanner[...]``) are left out (see
    :data:`META_ENGINE_MARK`).
    """
    f = factory()
    out = []
    for name in f.engines:
        if META_ENGINE_MARK in name:
            continue
        try:
            cls = f.engine(name)
        except KeyError:  # removed from the factory meanwhile
            continue
        if getattr(cls, "is_oneshot_planner", lambda: False)():
            out.append(name)
    return out


def engine_installed(engine: str) -> bool:
    """Whether the factory has a one-shot planner of this name."""
    return engine in oneshot_engines()


def engine_class(engine: str) -> Any:
    """The engine class of a factory name.

    Raises:
        PlanningError: the factory has no engine of that name.
    """
    f = factory()
    try:
        return f.engine(engine)
    except KeyError:
        raise PlanningError(
            f"unified-planning's factory has no engine named {engine!r}; installed one-shot planners: "
            f"{', '.join(oneshot_engines())}; {install_hint(engine)}"
        ) from None


def declares_optimal(engine: str) -> bool:
    """Whether the engine declares a cost-optimality guarantee (for the kinds of task it supports)."""
    from unified_planning.engines import OptimalityGuarantee

    return bool(engine_class(engine).satisfies(OptimalityGuarantee.SOLVED_OPTIMALLY))


def guarantees_optimal(engine: str, problem_kind: Any) -> bool:
    """Whether the UP engine declares a cost-optimality guarantee for a problem of this kind.

    Fast Downward's and SymK's optimal configurations answer ``SOLVED_SATISFICING`` for plans they are
    guaranteed to have found optimally; their declared guarantee (UP's engine metadata) is what tells.
    """
    cls = engine_class(engine)
    return declares_optimal(engine) and bool(cls.supports(problem_kind))


def unsupported_features(engine: str, problem_kind: Any) -> list[str]:
    """The features of a problem kind that the engine does not support (empty: it supports the kind)."""
    cls = engine_class(engine)
    if cls.supports(problem_kind):
        return []
    supported = cls.supported_kind()
    missing = sorted(set(problem_kind.features) - set(supported.features))
    # Some engines refuse a kind for a reason other than one feature: say so rather than an empty list.
    return missing or ["(this combination of features)"]


# ----------------------------------------------------------------------------- seeds


def _lpg_seed(planner: Any, seed: int) -> None:
    # up-lpg appends LPGEngine.parameter to LPG's command line (all three of its engines);
    # LPG draws its random numbers from -seed, or from the clock without it.
    if isinstance(getattr(planner, "parameter", None), list):
        planner.parameter = [p for p in planner.parameter if p != "-seed"] + ["-seed", str(seed)]


#: How to give an engine a seed, by engine name. Engines not here take none (see :data:`DETERMINISTIC`).
SEEDERS: dict[str, Callable[[Any, int], None]] = {
    "lpg": _lpg_seed,
    "lpg-anytime": _lpg_seed,
    "lpg-repairer": _lpg_seed,
}


def takes_seed(engine: str) -> bool:
    """Whether planshape passes a seed to this engine."""
    return engine in SEEDERS


# ----------------------------------------------------------------------------- private working folders
#
# Fast Downward and SymK write their intermediate files (output.sas) into the folder they run in, and
# unified-planning starts them (PDDLPlanner._solve -> subprocess.Popen, no cwd=) in the caller's current
# folder. Planners started at once in one folder (a SubprocVecEnv of shaped envs) then read each other's
# output.sas: false "unsolvable" proofs, invalid plans, crashes. So every run gets a private folder that is
# removed afterwards. How the planner gets into it:
# - not os.chdir: the current folder belongs to the whole process, its other threads included;
# - not an engine option: up-fast-downward passes no driver option through (FD's --sas-file would
#   cover only one file anyway), and UP's own temporary folder only holds the PDDL and plan files;
# - so the engine's command line is prefixed with a tiny launcher that enters the private folder and
#   execs the planner. The planner process keeps the pid (and the session) UP started, so UP's time-out
#   still kills its process group, and the launcher is the only process whose folder changes. Its cost is
#   one interpreter start-up without site (about 20 ms) per planner run.
# Engines that run in this process (pyperplan, tamer) start no planner process and write no file.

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
def private_folder() -> Iterator[str]:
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


def run_planner_in(planner: Any, workdir: str) -> None:
    """Make a unified-planning engine start its planner process in ``workdir`` (see the comment above).

    Raises:
        PlanningError: the engine starts a planner process but not through the hook this relies on
            (a unified-planning release that changed it); running it anyway would write into the
            current folder.
    """
    from unified_planning.engines import PDDLPlanner

    if not isinstance(planner, PDDLPlanner):
        return  # an engine in this process (pyperplan, tamer) or one with its own server (aries)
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


# ----------------------------------------------------------------------------- running an engine


def up_plan_actions(plan: Any) -> list[tuple[str, ...]]:
    """A UP sequential plan as ``(action, *objects)`` tuples."""
    return [
        (ai.action.name, *(p.object().name if p.is_object_exp() else str(p) for p in ai.actual_parameters))
        for ai in plan.actions
    ]


def status_enum() -> type[PlanGenerationResultStatus]:
    """unified-planning's result status enum."""
    from unified_planning.engines import PlanGenerationResultStatus

    return PlanGenerationResultStatus


def run_engine(
    engine: str, problem: Any, timeout: float | None, workdir: str | None = None, seed: int | None = None
) -> tuple[PlanGenerationResultStatus, list[tuple[str, ...]], str]:
    """Run a UP engine in this process; return (its result status, the plan's actions, log text).

    ``workdir``: the folder the planner process runs in; ``None`` makes a private one for this run.
    ``seed``: given to the engine where it takes one (:data:`SEEDERS`).
    """
    from unified_planning.shortcuts import OneshotPlanner

    factory()  # credits off
    with contextlib.ExitStack() as stack:
        if workdir is None:
            workdir = stack.enter_context(private_folder())
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # e.g. pyperplan's and Tamer's "does not support timeout"
            with OneshotPlanner(name=engine) as planner:
                run_planner_in(planner, workdir)
                if seed is not None and engine in SEEDERS:
                    SEEDERS[engine](planner, seed)
                result = planner.solve(problem, timeout=timeout, output_stream=None)
    logs = "\n".join(str(log.message) for log in (result.log_messages or []))
    actions = up_plan_actions(result.plan) if result.plan is not None else []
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


def forked(engine: str, problem: Any, timeout: float | None, conn: Any, workdir: str | None = None,
           seed: int | None = None) -> None:
    """The body of the child process of :func:`run_in_child`: run the engine, send the answer."""
    # Killed with the parent: a parent that is SIGKILLed cannot stop the child, and a child of
    # its own session is not reached by a signal to the parent's process group either.
    parent = os.getppid()
    _die_with_parent()
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)
    # A session of its own, so that the parent can stop this process and anything it starts at once.
    with contextlib.suppress(OSError):
        os.setsid()
    if workdir is not None:
        # unified-planning writes the task's PDDL into a temporary folder it removes when the engine returns;
        # a child killed at its deadline never does, so that folder goes into the private one, which the
        # parent removes. Safe here: this process is the child's alone.
        tempfile.tempdir = workdir
    try:
        conn.send(("ok", run_engine(engine, problem, timeout, workdir, seed)))
    except Exception as exc:  # report, the parent raises
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def _children_by_parent() -> dict[int, list[int]]:
    out: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            # The command name in parentheses may hold spaces and parentheses: split after the last ")".
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        out.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    return out


def descendants(pid: int) -> list[int]:
    """The pids of a process's descendants, from /proc (empty where there is no /proc)."""
    if not os.path.isdir("/proc"):
        return []
    tree = _children_by_parent()
    out: list[int] = []
    todo = [pid]
    while todo:
        for child in tree.get(todo.pop(), []):
            out.append(child)
            todo.append(child)
    return out


def kill_tree(pid: int) -> None:
    """SIGKILL a process and every process it started, planner processes in sessions of their own included.

    UP starts planner processes with ``start_new_session=True``, so killing the child's process group does
    not reach them, and a planner outlives a killed parent unless it is killed too. Each process is stopped
    first (SIGSTOP), so that none can start another one while the tree is collected.
    """
    stopped: list[int] = []
    with contextlib.suppress(OSError):
        os.kill(pid, signal.SIGSTOP)
        stopped.append(pid)
    for _ in range(20):  # until no new descendant appears (a process forking while the tree is read)
        new = [p for p in descendants(pid) if p not in stopped]
        if not new:
            break
        for p in new:
            with contextlib.suppress(OSError):
                os.kill(p, signal.SIGSTOP)
            stopped.append(p)
    for p in reversed(stopped):
        with contextlib.suppress(OSError):
            os.killpg(p, signal.SIGKILL)  # a planner leads its own group, with its own children in it
        with contextlib.suppress(OSError):
            os.kill(p, signal.SIGKILL)
    # SIGKILL is delivered, not done: a JVM with many threads takes a moment to exit. Wait, so that
    # when the caller gets its answer, nothing it started still runs (or holds files in its folder).
    _wait_gone(stopped, timeout=5.0)


def _running(pid: int) -> bool:
    """Whether ``pid`` is a live process (a zombie, dead but not yet reaped, is not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")


def _wait_gone(pids: Sequence[int], timeout: float) -> None:
    if not os.path.isdir("/proc"):
        return
    deadline = time.monotonic() + timeout
    left = [p for p in pids if _running(p)]
    while left and time.monotonic() < deadline:
        time.sleep(0.01)
        left = [p for p in left if _running(p)]


def _stop(pid: int) -> int:
    """Kill a child started by :func:`run_in_child` and everything it started; reap it, return its exit code."""
    kill_tree(pid)
    with contextlib.suppress(ChildProcessError):
        _, status = os.waitpid(pid, 0)
        return os.waitstatus_to_exitcode(status)
    return 0


def run_in_child(
    engine: str, problem: Any, timeout: float, workdir: str | None = None, seed: int | None = None
) -> tuple[PlanGenerationResultStatus, list[tuple[str, ...]], str]:
    """Run a UP engine in a forked child that is killed, with every process it started, after ``timeout`` s.

    The engine gets the time-out too, so that one that honours it stops by itself and answers ``TIMEOUT``;
    the parent kills the child when it has not answered in time (engines that ignore UP's time-out:
    pyperplan, Tamer), and returns ``TIMEOUT``.

    The child is a plain ``os.fork``, not a ``multiprocessing.Process``: multiprocessing refuses to start
    children from a daemonic process, and gymnasium's and SB3's vector envs and worker pools run
    environments (hence ``shape_env``'s planner call) in daemonic processes.

    Raises:
        PlanningError: the engine failed or its process died without an answer.
    """
    status = status_enum()
    read_fd, write_fd = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns into the caller's code
        code = 1
        try:
            os.close(read_fd)
            forked(engine, problem, timeout, Connection(write_fd, readable=False), workdir, seed)
            code = 0
        finally:
            os._exit(code)
    os.close(write_fd)
    parent = Connection(read_fd, writable=False)
    exitcode = None
    try:
        if not parent.poll(timeout):
            return status.TIMEOUT, [], ""
        try:
            kind, payload = parent.recv()
        except EOFError:
            kind, payload = "died", None
    finally:
        exitcode = _stop(pid)
        parent.close()
    if kind == "died":
        raise PlanningError(f"{engine} stopped without an answer (exit code {exitcode})")
    if kind == "error":
        raise PlanningError(f"{engine} failed: {payload}")
    return payload


# ----------------------------------------------------------------------------- UP's plan validator


@dataclass(frozen=True)
class UPValidation:
    """The answer of unified-planning's plan validator on a plan.

    Attributes:
        valid: whether UP's validator accepts the plan; ``None`` when it could not be asked (see ``reason``).
        validator: the validator engine's name (``""`` when none ran).
        reason: why it rejects the plan, or why it was not asked.
    """

    valid: bool | None
    validator: str
    reason: str


def up_validate(problem: Any, actions: Sequence[tuple[str, Sequence[str]]]) -> UPValidation:
    """Validate a sequential plan with unified-planning's plan validator (the factory's choice for the kind).

    Args:
        problem: the unified-planning problem.
        actions: ``(schema, args)`` pairs in planshape's lower-case spelling.

    Returns a :class:`UPValidation`; ``valid=None`` when no installed validator supports the problem's
    kind or the plan's names are not the UP problem's (a task compiled from it).
    """
    from unified_planning.engines import ValidationResultStatus
    from unified_planning.plans import ActionInstance, PlanKind, SequentialPlan

    f = factory()
    by_name = {a.name.lower(): a for a in problem.actions}
    objects = {o.name.lower(): o for o in problem.all_objects}
    steps = []
    for schema, args in actions:
        action = by_name.get(schema)
        if action is None or any(a not in objects for a in args) or len(args) != len(action.parameters):
            return UPValidation(None, "", f"the UP problem has no ground action {schema}({','.join(args)})")
        steps.append(ActionInstance(action, tuple(objects[a] for a in args)))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            # UP's own validator where it supports the kind (part of unified-planning itself, no
            # external process), else the factory's choice among the installed ones (Tamer, aries-val).
            own = "sequential_plan_validator"
            if own in f.engines and f.engine(own).supports(problem.kind):
                validator = f.PlanValidator(name=own)
            else:
                validator = f.PlanValidator(problem_kind=problem.kind, plan_kind=PlanKind.SEQUENTIAL_PLAN)
    except Exception as exc:  # UP raises UPNoSuitableEngineAvailableException: no validator for this kind
        return UPValidation(None, "", f"no installed UP plan validator supports this task ({type(exc).__name__})")
    with validator:
        result = validator.validate(problem, SequentialPlan(steps))
    valid = result.status is ValidationResultStatus.VALID
    reason = "" if valid else str(result.reason.name if result.reason is not None else result.status.name)
    if not valid and result.inapplicable_action is not None:
        reason += f" at {result.inapplicable_action}"
    return UPValidation(valid, validator.name, reason)
