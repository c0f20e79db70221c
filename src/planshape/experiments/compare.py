"""Compare planner backends on one task: their plans, and how the resulting potentials differ.

:func:`compare_planners` runs each backend (every available one but ``file`` by default)
and returns one :class:`CompareRow` per backend. A backend that fails is a row with its
status (``unsolvable``, ``time-out``, ``not installed``, ``error``), never an exception.
Two plans of the same length can still shape very differently; the rows say how:

* ``order``: for the flag domain, the flag order the plan implies (its ``take`` actions),
  e.g. ``"C E F B A D"``;
* ``new_states``: generally, the number of the plan's abstract states not on the first
  optimal plan's trajectory (0 for the same route).

:func:`train_potential` / :func:`learning_summary` add what learning with each plan
gives (compiled engine): final mean return and flags with 95% intervals, and the episodes
until the smoothed return first reaches 90% of its final value.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planshape.errors import (
    PlannerNotInstalledError,
    PlannerTimeoutError,
    PlanshapeError,
    UnsolvableError,
)
from planshape.planning import load_task, planners, solve
from planshape.planning.plan import Plan
from planshape.planning.task import Task
from planshape.potentials import Potential

#: Final performance: the last this-many episodes, or the last 10% of a shorter run.
FINAL_WINDOW = 1000
#: The flag maze's maximum return (six flags of 100), the auto scale's target.
MAX_RETURN = 600.0

STATUS_UNSOLVABLE = "unsolvable"
STATUS_TIMEOUT = "time-out"
STATUS_NOT_INSTALLED = "not installed"
STATUS_ERROR = "error"


@dataclass
class CompareRow:
    """One backend's result.

    Attributes:
        backend: the backend name.
        status: ``optimal``, ``satisficing``, ``unsolvable``, ``time-out``, ``not installed`` or ``error``.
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


def _flag_label(flag: str) -> str:
    # "flagc" -> "C": the paper's letters; other names are kept as they are.
    return flag[4:].upper() if flag.startswith("flag") and len(flag) > 4 else flag


def plan_flag_order(plan: Plan) -> str | None:
    """The flags in the order the plan takes them, as letters; ``None`` without ``take`` actions."""
    flags = [a[len("take(") :].split(",")[0].rstrip(")") for a in plan.actions if a.startswith("take(")]
    return " ".join(_flag_label(f) for f in flags) if flags else None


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
    rows = [_run_backend(task, name, timeout, plan_file if name == "file" else None) for name in names]
    reference = next((r.plan for r in rows if r.status == "optimal"), None)
    if reference is None:
        reference = next((r.plan for r in rows if r.plan is not None), None)
    ref_states = set(reference.states) if reference is not None else set()
    for r in rows:
        if r.plan is not None:
            r.new_states = sum(1 for z in set(r.plan.states) if z not in ref_states)
    return rows


def _run_backend(task: Task, name: str, timeout: float, plan_file: str | Path | None) -> CompareRow:
    import time

    start = time.perf_counter()
    try:
        plan = solve(task, name, timeout=timeout, plan_file=plan_file)
    except PlannerNotInstalledError as exc:
        return CompareRow(name, STATUS_NOT_INSTALLED, message=str(exc))
    except UnsolvableError as exc:
        return CompareRow(name, STATUS_UNSOLVABLE, time=time.perf_counter() - start, message=str(exc))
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


def final_window(episodes: int) -> int:
    """The final-performance window: the last 1,000 episodes, or the last 10% of a shorter run."""
    return FINAL_WINDOW if episodes >= 10 * FINAL_WINDOW else max(1, episodes // 10)


def _interval(values: np.ndarray) -> tuple[float, float]:
    # Mean and 95% half-width over runs (Student t; 0 for a single run).
    mean = float(np.mean(values))
    n = values.size
    if n < 2:
        return mean, 0.0
    try:
        from scipy import stats

        t = float(stats.t.ppf(0.975, n - 1))
    except ImportError:  # pragma: no cover - scipy is a dependency of the experiments
        t = 1.96
    return mean, t * float(np.std(values, ddof=1)) / math.sqrt(n)


def learning_summary(
    env_return: np.ndarray, flags: np.ndarray, smooth: int | None = None, steps: np.ndarray | None = None
) -> dict[str, Any]:
    """Summarise runs x episodes arrays of return and flags.

    Args:
        env_return: ``[runs, episodes]`` environment returns.
        flags: ``[runs, episodes]`` flags at episode end.
        smooth: moving-average window for the time-to-90% (default ``max(1, episodes // 100)``).
        steps: optional ``[runs, episodes]`` episode lengths; adds ``steps_mean`` / ``steps_ci95``
            (the route length the learner settles on, where a cost-aware plan pays off).

    Returns:
        ``return_mean``, ``return_ci95``, ``flags_mean``, ``flags_ci95`` (over runs, of each
        run's mean over the final window), ``window``, ``episodes_to_90`` (first episode, 1-based,
        where the run-averaged smoothed return reaches 90% of its final value; ``None`` if never
        or if the final value is not positive), ``runs``, ``episodes``.
    """
    env_return = np.atleast_2d(np.asarray(env_return, dtype=np.float64))
    flags = np.atleast_2d(np.asarray(flags, dtype=np.float64))
    runs, episodes = env_return.shape
    w = final_window(episodes)
    ret_mean, ret_ci = _interval(env_return[:, -w:].mean(axis=1))
    flag_mean, flag_ci = _interval(flags[:, -w:].mean(axis=1))
    k = smooth or max(1, episodes // 100)
    curve = env_return.mean(axis=0)
    smoothed = np.convolve(curve, np.ones(k) / k, mode="valid")
    final = float(curve[-w:].mean())
    to90 = None
    if final > 0:
        hit = np.nonzero(smoothed >= 0.9 * final)[0]
        if hit.size:
            to90 = int(hit[0]) + k  # the window ending at this episode (1-based)
    extra: dict[str, Any] = {}
    if steps is not None:
        steps = np.atleast_2d(np.asarray(steps, dtype=np.float64))
        extra["steps_mean"], extra["steps_ci95"] = _interval(steps[:, -w:].mean(axis=1))
    return extra | {
        "return_mean": ret_mean,
        "return_ci95": ret_ci,
        "flags_mean": flag_mean,
        "flags_ci95": flag_ci,
        "window": w,
        "episodes_to_90": to90,
        "runs": runs,
        "episodes": episodes,
    }


def resolve_env(pair_or_id: str) -> str:
    """The pair name of a pair name or a registered gymnasium id (e.g. ``planshape/FlagMaze-v0``)."""
    from planshape.envs import PAIRS, get_pair

    for p in PAIRS.values():
        if pair_or_id == p.env_id:
            return p.name
    return get_pair(pair_or_id).name


def train_potential(
    pair_or_map: str,
    potential: Potential | None,
    *,
    learner: str = "sarsa",
    runs: int = 10,
    episodes: int = 2000,
    seed: int = 0,
    gamma: float | None = None,
) -> dict[str, Any]:
    """Train on a pair's world (or a built-in map name) with a potential; the :func:`learning_summary`.

    Args:
        pair_or_map: a pair name, a registered env id, or a built-in map name.
        potential: the shaping potential (tabulated for the engine); ``None`` for no shaping.
        learner: ``"sarsa"`` or ``"dyna-q"`` (``"dyna_q"`` too).
        runs: independent runs (seeds ``seed, seed + 1, ...``).
        episodes: episodes per run.
        seed: the first run's seed.
        gamma: the discount (learner and shaping); default the learner's.
    """
    from planshape.envs import load_map
    from planshape.experiments.engine import Learner, run_engine
    from planshape.experiments.tabulate import tabulate, world_of

    try:
        from planshape.envs import get_pair

        map_name = get_pair(resolve_env(pair_or_map)).map_name
    except PlanshapeError:
        map_name = pair_or_map
    kind = learner.replace("-", "_")
    spec = Learner(kind=kind) if gamma is None else Learner(kind=kind, gamma=gamma)
    shaping = tabulate(potential, load_map(map_name), spec.gamma)
    world = world_of(map_name)
    rets, flags, steps = [], [], []
    for r in range(runs):
        res = run_engine(world, shaping, spec, episodes, np.random.default_rng(seed + r))
        rets.append(res.env_return)
        flags.append(res.flags)
        steps.append(res.steps)
    return learning_summary(np.array(rets), np.array(flags), steps=np.array(steps))


def plan_potential(task: Task, plan: Plan, max_return: float = MAX_RETURN) -> Potential:
    """The shaping potential of a plan for training: Fig. 1, scale ``auto`` (``max_return / |plan|``)."""
    from planshape.potentials import build_potential

    return build_potential("plan", task, plan, scale="auto", max_return=max_return, predicates=("robot-in", "taken"))


def add_low_level_cost(rows: Iterable[CompareRow], env: str) -> None:
    """Set ``row.low_level``: the maze's shortest route taking the flags in each plan's order."""
    from planshape.envs import get_pair, load_map
    from planshape.experiments.costs import flag_order, flag_order_cost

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
    "learning_summary",
    "plan_flag_order",
    "plan_potential",
    "resolve_env",
    "train_potential",
]
