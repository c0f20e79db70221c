"""Run experiment configs: plan and tabulate once, run jobs in parallel, store atomically.

Layout of ``out``::

    config.json                       every config, hyperparameters and library versions
    summary.csv                       one row per run (final performance)
    runs/<config>/<shaping>/run<r>.npz   env_return (float64), flags (int8), steps (int32),
                                         truncated (bool: cut at the 10,000-step cap, planshape's
                                         safeguard; the paper names no limit), seed
                                         [+ entries, visited_abstract, visited_states]
    runs/<config>/<shaping>/run<r>.json  the job's config, seed, fingerprint and timing
    .lock                             held (``fcntl.flock``) while a process writes here

The jobs run on an executor (:mod:`planshape.experiments.executors`: a local process pool or a
Ray cluster); the workers only compute, and this process, the driver, writes every file, so the
files are the same whichever executor computed them.

Each file is written to a temporary file and renamed into place (``os.replace``). A run is
complete when its ``.json`` loads and holds the job's fingerprint (a hash of everything that
determines its numbers, :func:`job_fingerprint`) and its ``.npz`` loads with the job's episodes
and seed; restarting with the same ``out`` skips complete runs and redoes the others. The
``.npz`` of a run to redo is removed before its new ``.json`` is written, so a stale ``.npz``
never sits next to a matching ``.json``.

``summary.csv`` and ``config.json`` describe every complete run in ``out``: the configs of this
call and those of earlier calls into the same folder (:func:`describe_out`).
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import json
import os
import platform
import signal
import sys
import threading
import time
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field, fields, replace
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from planshape.envs import ABSTRACT_PREDICATES, FLAG_REWARD
from planshape.errors import (
    ConfigurationError,
    JobsFailedError,
    MemoryLimitError,
    OutputLockedError,
    OutputPathError,
    PlanshapeError,
)
from planshape.experiments.compiled.engine import Learner, Shaping, World, run_engine
from planshape.experiments.compiled.tabulate import world_of
from planshape.experiments.executors import WORKER_SETUP, Executor, LocalExecutor, available_cpus, parent_gone
from planshape.experiments.provenance import code_identity
from planshape.experiments.reproduction.configs import (
    LEVEL,
    REVISED,
    SHAPING_OPTIONS,
    SHAPING_POTENTIALS,
    ExperimentConfig,
    run_seed,
)
from planshape.experiments.stats import FINAL_WINDOW, final_mean
from planshape.fileio import write_atomic, write_json_atomic

DEFAULT_SEED = 20100


@dataclass(frozen=True)
class Job:
    """One run: a config, a shaping, a run index, and everything a worker needs."""

    config: str
    shaping_name: str
    run: int
    seed: tuple[int, ...]
    map_name: str
    learner: Learner
    shaping: Shaping | None
    episodes: int
    record_episodes: int
    max_episode_steps: int
    meta: dict[str, Any]
    fingerprint: str = ""
    base_seed: int = DEFAULT_SEED
    #: the config, when the shaping is one of configs.REVISED (run with knowledge revision), else ``None``
    revision: ExperimentConfig | None = None

    def path(self, out: Path) -> Path:
        """The run's ``.npz`` file."""
        return out / "runs" / self.config / self.shaping_name / f"run{self.run}.npz"


# --------------------------------------------------------------------------------------------
# Plans and shaping tables (parent process, once per pair and shaping)
# --------------------------------------------------------------------------------------------


def _resolve(path: str) -> str:
    from planshape.resources import pddl_path

    p = Path(path)
    return str(p if p.is_absolute() else pddl_path(path))


@cache
def _task(domain: str, problem: str) -> Any:
    from planshape.planning import load_task

    return load_task(_resolve(domain), _resolve(problem))


def plan_for(config: ExperimentConfig) -> tuple[Any, Any, str]:
    """``(task, plan, description)`` for a config's knowledge (see ``plan_source``)."""
    from planshape.envs import get_pair

    pair = get_pair(config.pair)
    task = _task(pair.domain, pair.problem)
    src = config.plan_source
    if callable(src):
        return task, src(task), f"callable {getattr(src, '__qualname__', src)!r}"
    plan_file = src if src is not None else pair.plan_file
    if plan_file is not None:
        return task, _cached_plan(pair.domain, pair.problem, "file", plan_file, config.planner_timeout), plan_file
    return task, _cached_plan(pair.domain, pair.problem, config.planner, None, config.planner_timeout), config.planner


@cache
def _cached_plan(domain: str, problem: str, planner: str, plan_file: str | None, timeout: float) -> Any:
    from planshape.planning import solve

    task = _task(domain, problem)
    if plan_file is not None:
        return solve(task, "file", plan_file=_resolve(plan_file))
    return solve(task, planner, timeout=timeout)


def shaping_for(config: ExperimentConfig, shaping: str, cache: dict | None = None) -> tuple[Shaping | None, dict]:
    """The engine tables of one shaping of a config, and a description for the records.

    The config's ``offset`` (resolved by :func:`resolve_level`) is passed to every potential as
    :func:`~planshape.potentials.build_potential`'s ``offset``; a shaping's own options
    (:data:`~planshape.experiments.reproduction.configs.SHAPING_OPTIONS`) are passed unfiltered,
    so a potential that does not take one raises.
    """
    from planshape.envs import get_pair, load_map
    from planshape.experiments.compiled.tabulate import tabulate
    from planshape.potentials import PlanPotential, build_potential, potential_options

    pot_name = SHAPING_POTENTIALS[shaping]
    if pot_name is None:
        return None, {"potential": None}
    offset = resolve_level(config, config.offset, "offset")
    key = (
        config.pair,
        shaping,
        repr(config.plan_source),
        config.planner,
        config.scale,
        config.max_return,
        config.gamma,
        config.zero_terminal,
        offset,
    )
    if cache is not None and key in cache:
        return cache[key]
    pair = get_pair(config.pair)
    if pot_name == "cost-aware":
        from planshape.envs.flag_costs import cost_aware_plan

        cap = cost_aware_plan(config.pair, config.planner, timeout=config.planner_timeout,
                              max_return=config.max_return)
        plan = cap.plan
        # omega = 1 keeps the step values in low-level steps (the headline's unit: one per step);
        # "auto" is cost_aware_plan's own scaling to max_return.
        pot = cap.potential if config.scale == "auto" else PlanPotential(
            list(cap.states), scale=float(config.scale), predicates=ABSTRACT_PREDICATES,
            step_values=list(cap.step_values),
        )
        plan_desc = f"cost-aware {config.planner}, flags {' '.join(cap.flags)}, low-level cost {cap.cost:g}"
    else:
        task, plan, plan_desc = plan_for(config)
        # The flags are what the maze pays for (the paper's flags(s)) ...
        options: dict[str, Any] = {"count_predicates": ("taken",)}
        if pot_name == "mdp-return":
            # ... and the episode may end in the goal area, paid per flag taken.
            options |= {
                "end_atoms": [a for a in task.goal if a.startswith("robot-in(")],
                "reward_per_atom": FLAG_REWARD,
                "mdp_gamma": config.gamma,
            }
        accepted = potential_options(pot_name)
        own = dict(SHAPING_OPTIONS.get(shaping, {}))
        if offset != 0.0:
            own["offset"] = offset
        pot = build_potential(
            pot_name,
            task,
            plan,
            scale=config.scale,
            max_return=config.max_return,
            predicates=ABSTRACT_PREDICATES,
            **{k: v for k, v in options.items() if k in accepted},
            **own,
        )
    tables = tabulate(pot, load_map(pair.map_name), config.gamma, config.zero_terminal)
    info = {
        "potential": pot_name,
        "repr": repr(pot),
        "plan": plan_desc,
        "plan_length": int(plan.length),
        "plan_actions": list(plan.actions),
        "offset": offset,
    }
    if cache is not None:
        cache[key] = (tables, info)
    return tables, info


def start_abstract_id(map_name: str) -> int:
    """The abstract id of a map's start state (flags on the start cell are taken at once)."""
    world = _world(map_name, 1)
    flag = int(world.flag_of_cell[world.start_cell])
    return world.abstract_index(world.start_cell, 0 if flag < 0 else 1 << flag)


@cache
def _mdp_level(pair: str, scale: float | str, max_return: float, gamma: float, planner: str,
               timeout: float) -> float:
    from planshape.experiments.reproduction.configs import ExperimentConfig as _Config

    probe = _Config("level-probe", "", pair, "sarsa", shapings=("mdp",), planner=planner, scale=scale,
                    max_return=max_return, gamma=gamma, planner_timeout=timeout)
    tables, _ = shaping_for(probe, "mdp")
    assert tables is not None
    z0 = start_abstract_id(get_map_name(probe))
    # mdp-vi is static: Phi(z0) is its table entry (no plan term).
    return float(tables.static_phi[z0])


def resolve_level(config: ExperimentConfig, value: float | str, what: str = "offset") -> float:
    """A config's ``offset`` or ``q_init`` as a number.

    :data:`~planshape.experiments.reproduction.configs.LEVEL` is the literal MDP potential's
    level, Phi of ``mdp-vi`` at the start state of the config's pair, with the config's scale
    (100·0.99^16 ≈ 85.1 on the correct world with ω = 1), computed from the potential;
    ``"-mdp-level"`` is its negative; a number is itself.
    """
    if isinstance(value, str):
        sign = -1.0 if value.startswith("-") else 1.0
        if value.lstrip("-") != LEVEL:
            raise ConfigurationError(f"config {config.name!r}: {what} must be a number or {LEVEL!r}, got {value!r}")
        return sign * _mdp_level(config.pair, config.scale, config.max_return, config.gamma, config.planner,
                                 config.planner_timeout)
    return float(value)


def learner_of(config: ExperimentConfig) -> Learner:
    """The engine learner of a config (``q_init`` resolved by :func:`resolve_level`)."""
    return Learner(
        kind=config.learner,
        alpha=config.alpha,
        gamma=config.gamma,
        eps_start=config.eps_start,
        eps_end=config.eps_end,
        planning_steps=config.planning_steps,
        q_init=resolve_level(config, config.q_init, "q_init"),
        tie_break=config.tie_break,
    )


@cache
def _file_sha256(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _arrays_sha256(*arrays: np.ndarray | None) -> str:
    h = hashlib.sha256()
    for a in arrays:
        if a is None:
            h.update(b"none")
        else:
            a = np.ascontiguousarray(a)
            h.update(f"{a.dtype.str}{a.shape}".encode())
            h.update(a.tobytes())
    return h.hexdigest()


def _pddl_files(config: ExperimentConfig) -> dict[str, str]:
    """SHA-256 of the PDDL and plan files a config's runs read."""
    from planshape.envs import get_pair

    pair = get_pair(config.pair)
    paths = [pair.domain, pair.problem]
    src = config.plan_source if isinstance(config.plan_source, str) else pair.plan_file
    if src is not None:
        paths.append(src)
    return {p: _file_sha256(_resolve(p)) for p in paths}


def job_fingerprint(
    config: ExperimentConfig,
    shaping: str,
    seed: tuple[int, ...],
    tables: Shaping | None,
    info: dict[str, Any],
    learner: Learner | None = None,
) -> str:
    """A hash of everything that determines a run's numbers.

    It covers the config's fields (all but ``runs``, which does not change any one run), the
    shaping, the run's seed, the tabulated potential (its arrays and scalars) and the plan's
    actions, the maze's arrays, the planshape version with a digest of its source code
    (:func:`~planshape.experiments.provenance.code_identity`), the SHA-256 of the PDDL and plan files,
    and the learner as the engine gets it (``q_init`` and ``offset`` resolved to numbers, so that
    a change of the level they name is a change of the run).
    """
    world = _world(get_map_name(config), config.max_episode_steps)
    pot = None
    if tables is not None:
        pot = {
            "arrays": _arrays_sha256(tables.plan_step, tables.static_phi),
            "plan_weight": float(tables.plan_weight),
            "strict": bool(tables.strict),
            "gamma": float(tables.gamma),
            "zero_terminal": bool(tables.zero_terminal),
        }
    doc = {
        "config": {k: v for k, v in config.to_json().items() if k != "runs"},
        "shaping": shaping,
        "seed": [int(x) for x in seed],
        "potential": pot,
        "plan": info.get("plan_actions"),
        "world": _arrays_sha256(world.next_cell, world.flag_of_cell, world.area_of_cell)
        + f"/{world.start_cell}/{world.goal_cell}/{world.n_flags}/{world.max_episode_steps}",
        "planshape": code_identity(),
        "pddl": _pddl_files(config),
        "offset": info.get("offset", 0.0),
        "learner": None if learner is None else {f.name: getattr(learner, f.name) for f in fields(learner)},
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()[:24]


def get_map_name(config: ExperimentConfig) -> str:
    """The map of a config's pair."""
    from planshape.envs import get_pair

    return get_pair(config.pair).map_name


def expand(configs: Iterable[ExperimentConfig], base_seed: int = DEFAULT_SEED) -> list[Job]:
    """All jobs of the configs (config × shaping × run), plans and tables computed once."""
    from planshape.envs import get_pair

    cache: dict = {}
    jobs = []
    for c in configs:
        pair = get_pair(c.pair)
        learner = learner_of(c)
        for s in c.shapings:
            tables, info = shaping_for(c, s, cache)
            for r in range(c.runs):
                seed = tuple(run_seed(base_seed, c, s, r))
                fp = job_fingerprint(c, s, seed, tables, info, learner)
                meta = {
                    "config": c.to_json(),
                    "shaping": s,
                    "run": r,
                    "seed": list(seed),
                    "base_seed": int(base_seed),
                    "fingerprint": fp,
                    "shaping_info": info,
                    "q_init": learner.q_init,
                }
                jobs.append(
                    Job(
                        c.name,
                        s,
                        r,
                        seed,
                        pair.map_name,
                        learner,
                        tables,
                        c.episodes,
                        c.record_episodes,
                        c.max_episode_steps,
                        meta,
                        fp,
                        int(base_seed),
                        c if s in REVISED else None,
                    )
                )
    return jobs


# --------------------------------------------------------------------------------------------
# Workers
# --------------------------------------------------------------------------------------------


@cache
def _world(map_name: str, max_episode_steps: int) -> World:
    return world_of(map_name, max_episode_steps)


def _forget_locks() -> None:
    # A forked pool worker inherits the folder lock's descriptor; closing it lets the lock go when
    # the parent dies (the worker dies too, but not always first).
    for fd in list(_HELD_LOCKS.values()):
        with contextlib.suppress(OSError):
            os.close(fd[0])
    _HELD_LOCKS.clear()


WORKER_SETUP.append(_forget_locks)


@dataclass
class RunResult:
    """What a worker computed for one job (:func:`compute_job`); the driver writes it (:func:`write_run`).

    Attributes:
        arrays: the arrays of the run's ``.npz``.
        seconds: the compute time of the run.
        pid: the process that computed it.
    """

    arrays: dict[str, np.ndarray]
    seconds: float
    pid: int


def compute_job(job: Job, shaping: Shaping | None = None) -> RunResult:
    """Run one job and return its arrays; writes nothing (a worker's part).

    Args:
        job: the job.
        shaping: its tables when the job was sent without them (``job.shaping`` is then ``None``;
            an executor shares the tables of many jobs once, see :meth:`Executor.share`).
    """
    if shaping is not None:
        job = replace(job, shaping=shaping)
    t0 = time.perf_counter()
    world = _world(job.map_name, job.max_episode_steps)
    rng = np.random.default_rng(np.random.SeedSequence(list(job.seed)))
    extra: dict[str, np.ndarray] = {}
    if job.revision is not None:
        res, extra = _run_revised(job, rng)
    else:
        res = run_engine(world, job.shaping, job.learner, job.episodes, rng, record_episodes=job.record_episodes)
    seconds = time.perf_counter() - t0
    arrays: dict[str, np.ndarray] = {
        "env_return": res.env_return.astype(np.float64),
        "flags": res.flags.astype(np.int8),
        "steps": res.steps.astype(np.int32),
        # Cut at the step cap (planshape's safeguard, the paper names none): counted per config.
        "truncated": np.asarray(res.truncated, dtype=np.bool_),
        "seed": np.asarray(job.seed, dtype=np.int64),
    }
    if res.visits is not None:
        arrays["entries"] = res.visits.entries.astype(np.int64)
        arrays["visited_abstract"] = res.visits.visited_abstract
        arrays["visited_states"] = res.visits.visited_states
    arrays.update(extra)
    if parent_gone():  # an orphan's result reaches no one (the engine holds the GIL, so the watcher may be late)
        os._exit(1)
    return RunResult(arrays, seconds, os.getpid())


#: Plans of revised tasks, by revised knowledge (see planshape.planning.revision.replan), per worker process.
_REPLANS: dict = {}


def _run_revised(job: Job, rng: np.random.Generator) -> tuple[Any, dict[str, np.ndarray]]:
    """Run a revised-shaping job (:func:`~planshape.experiments.compiled.revise.run_with_revision`).

    Returns the engine result and the run's revision arrays: ``revision_episode`` (``int64[k]``, the
    first episode with each revision's knowledge), ``revision_applied`` (``bool[k]``, whether it
    changed the plan), ``revision_events`` (one JSON object per revision: ``episode``, ``added``,
    ``removed``, ``goals_added``, ``evidence``, ``plan_length``, ``applied``) and ``revision_use`` (a
    JSON object: for every static fact of the final knowledge that a revision added, the steps of the
    final window explained by an action that needs it; and ``final_window``, its episodes).
    """
    from planshape.experiments.compiled.revise import run_with_revision
    from planshape.experiments.stats import final_window
    from planshape.planning.revision import support

    c = job.revision
    assert c is not None
    task, plan, _ = plan_for(c)
    window = final_window(job.episodes)
    run = run_with_revision(
        c.pair, job.learner, job.episodes, rng, chunk=c.revision_chunk, revision=c.revision(), planner=c.planner,
        scale=c.scale, max_return=c.max_return, zero_terminal=c.zero_terminal, max_episode_steps=c.max_episode_steps,
        timeout=c.planner_timeout, cache=_REPLANS, knowledge=(task, plan), final_window=window,
    )
    records = []
    for r in run.events:
        records.append(json.dumps({
            "episode": r.episode,
            "added": sorted(r.added),
            "removed": sorted(r.removed),
            "goals_added": sorted(r.goals_added),
            "evidence": {k: int(v) for k, v in sorted(r.event.evidence.items())},
            "plan_length": r.plan_length,
            "applied": r.applied,
        }, sort_keys=True))
    added = frozenset().union(*(r.added for r in run.events if r.applied)) & run.task.init
    used = support(run.task, run.final_log, predicates=ABSTRACT_PREDICATES) if added else {}
    use = {"final_window": window, "facts": {f: int(used.get(f, 0)) for f in sorted(added)}}
    extra = {
        "revision_episode": np.array([r.episode for r in run.events], dtype=np.int64),
        "revision_applied": np.array([r.applied for r in run.events], dtype=np.bool_),
        "revision_events": np.array(records, dtype=np.str_),
        "revision_use": np.array(json.dumps(use, sort_keys=True), dtype=np.str_),
    }
    return run.result, extra


def write_run(job: Job, out: Path, result: RunResult) -> dict[str, Any]:
    """Write a computed run's files (the driver's part); returns its summary row."""
    path = job.path(out)
    meta = dict(job.meta, seconds=result.seconds, total_steps=int(result.arrays["steps"].sum()), pid=result.pid)
    # The .npz is the completion marker and the .json carries the fingerprint: remove a stale .npz
    # first, so that the new .json is never next to an old run's arrays.
    path.unlink(missing_ok=True)
    write_json_atomic(path.with_suffix(".json"), meta, indent=1)
    write_atomic(path, lambda f: np.savez(f, **result.arrays))
    return summary_row(job, result.arrays, result.seconds)


def run_job(job: Job, out: Path) -> dict[str, Any]:
    """Run one job in this process and write its files; returns its summary row."""
    return write_run(job, out, compute_job(job))


def job_name(job: Job) -> str:
    """``config/shaping/run<r>``: how a job is named in messages (its files' path under ``runs/``)."""
    return f"{job.config}/{job.shaping_name}/run{job.run}"


def summary_row(job: Job, arrays: dict[str, np.ndarray], seconds: float | None = None) -> dict[str, Any]:
    """The summary.csv row of a run."""
    return {
        "config": job.config,
        "shaping": job.shaping_name,
        "learner": job.learner.kind,
        "run": job.run,
        "final_return": final_mean(arrays["env_return"]),
        "final_flags": final_mean(arrays["flags"]),
        "final_steps": final_mean(arrays["steps"]),
        "total_steps": int(arrays["steps"].astype(np.int64).sum()),
        "capped": capped_episodes(arrays, job.max_episode_steps),
        "seconds": "" if seconds is None else round(seconds, 3),
    }


def capped_episodes(arrays: dict[str, np.ndarray], max_episode_steps: int) -> int:
    """Episodes of a run cut at the step cap (planshape's safeguard; the paper names no limit).

    From the run's ``truncated`` array; a run file written before it existed counts the episodes
    that ran to the cap (``steps >= max_episode_steps``), which is the same unless an episode
    reached the goal on exactly its last allowed step.
    """
    if "truncated" in arrays:
        return int(np.asarray(arrays["truncated"]).sum())
    return int((np.asarray(arrays["steps"]) >= max_episode_steps).sum())


def load_run(path: Path) -> dict[str, np.ndarray] | None:
    """The arrays of a run file, or ``None`` when it is missing or unreadable."""
    try:
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, KeyError):
        return None
    except Exception:  # noqa: BLE001 - a corrupt zip raises assorted errors; treat all as "not done"
        return None


def read_meta(path: Path) -> dict[str, Any] | None:
    """A run's ``.json`` as a dict, or ``None`` when it is missing, truncated or not an object."""
    try:
        meta = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    return meta if isinstance(meta, dict) else None


def _complete(job: Job, out: Path) -> dict[str, np.ndarray] | None:
    """The arrays of a complete run of ``job``, else ``None`` (then the run is redone)."""
    path = job.path(out)
    meta = read_meta(path.with_suffix(".json"))
    if meta is None or not job.fingerprint or meta.get("fingerprint") != job.fingerprint:
        return None
    arrays = load_run(path)
    if arrays is None or "env_return" not in arrays or len(arrays["env_return"]) != job.episodes:
        return None
    if "seed" not in arrays or tuple(int(x) for x in arrays["seed"]) != tuple(job.seed):
        return None
    return arrays


def _seconds_of(job: Job, out: Path) -> float | None:
    meta = read_meta(job.path(out).with_suffix(".json"))
    try:
        return float(meta["seconds"]) if meta is not None else None
    except (KeyError, TypeError, ValueError):
        return None


# --------------------------------------------------------------------------------------------
# Driver
# --------------------------------------------------------------------------------------------


def versions() -> dict[str, str]:
    """Versions of Python, the key libraries and the platform."""
    from importlib import metadata

    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for dist in ("numpy", "numba", "gymnasium", "unified-planning", "planshape"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    out["planshape_code"] = code_identity()
    return out


# --------------------------------------------------------------------------------------------
# The folder lock
# --------------------------------------------------------------------------------------------

#: Locks this process holds: resolved folder -> (descriptor, depth), so that nested holders
#: (the CLI around :func:`run_configs`) share one lock.
_HELD_LOCKS: dict[str, tuple[int, int]] = {}


@contextlib.contextmanager
def lock_output(out: str | Path) -> Iterator[Path]:
    """Hold ``out/.lock`` (``fcntl.flock``, exclusive) for the duration; re-entrant in one process.

    The file holds the holder's pid and start time. The operating system releases the lock when
    the holder exits, however it exits, so a stale ``.lock`` file does not block anyone.

    Raises:
        OutputLockedError: another process holds the lock (the message names its pid).
        OutputPathError: ``out/.lock`` cannot be opened as a file.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    key = str(out.resolve())
    if key in _HELD_LOCKS:
        fd, depth = _HELD_LOCKS[key]
        _HELD_LOCKS[key] = (fd, depth + 1)
        try:
            yield out
        finally:
            fd, depth = _HELD_LOCKS[key]
            _HELD_LOCKS[key] = (fd, depth - 1)
        return
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock, as before
        yield out
        return
    path = out / ".lock"
    try:
        # Not the atomic writer: replacing the file would give the next process another inode to lock.
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise OutputPathError(f"cannot open the lock file {str(path)!r}: {exc.strerror}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = os.pread(fd, 200, 0).decode("utf-8", "replace").split()
        os.close(fd)
        who = f"pid {holder[0]}, started {' '.join(holder[1:])}" if holder else "another process"
        raise OutputLockedError(
            f"{str(out)!r} is in use by {who} (lock {str(path)!r}); wait for it to finish or choose another --out"
        ) from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()} {time.strftime('%Y-%m-%dT%H:%M:%S%z')}\n".encode(), 0)
    _HELD_LOCKS[key] = (fd, 1)
    try:
        yield out
    finally:
        _, depth = _HELD_LOCKS[key]
        if depth > 1:  # pragma: no cover - the nested holder's finally runs first
            _HELD_LOCKS[key] = (fd, depth - 1)
        else:
            del _HELD_LOCKS[key]
            os.close(fd)


# --------------------------------------------------------------------------------------------
# Interrupts
# --------------------------------------------------------------------------------------------


class RunInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped :func:`run_configs`; the complete runs are kept and described.

    Attributes:
        signum: the signal (``signal.SIGINT`` or ``signal.SIGTERM``).
        stats: what was complete when it stopped (summary.csv and config.json say the same).
    """

    def __init__(self, signum: int, stats: RunStats | None = None) -> None:
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = int(signum)
        self.stats = stats


def _raise_terminated(signum: int, frame: Any) -> None:
    raise RunInterrupted(signum)


@contextlib.contextmanager
def terminate_raises() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`RunInterrupted` (as Ctrl-C raises KeyboardInterrupt)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


# --------------------------------------------------------------------------------------------
# Workers and memory
# --------------------------------------------------------------------------------------------

#: Bytes per episode a run holds at its peak: the engine's epsilons, env and shaped returns, flags
#: and steps (36 B) and the stored copies (13 B), rounded up.
BYTES_PER_EPISODE = 64


def available_memory() -> int | None:
    """Bytes of memory available to new processes (``psutil`` if installed, else ``sysconf``)."""
    try:
        import psutil
    except ImportError:
        psutil = None
    if psutil is not None:
        return int(psutil.virtual_memory().available)
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not POSIX
        return None


def run_memory(config: ExperimentConfig) -> int:
    """Estimated peak bytes of one run of ``config``: per-episode arrays plus Q (and Dyna-Q's model)."""
    world = _world(get_map_name(config), config.max_episode_steps)
    cells = world.n_states * world.n_actions
    tables = cells * 8 + world.n_abstract * 8
    if config.learner == "dyna_q":
        tables += cells * (8 + 8 + 1 + 8 + 8)  # reward, next, terminal, seen state and action
    if config.record_episodes:
        tables += world.n_states + world.n_abstract * 9
    return int(config.episodes) * BYTES_PER_EPISODE + tables


def _fmt_bytes(n: float) -> str:
    for unit in ("B", "KB", "MB", "GB", "TB", "PB"):
        if n < 1024 or unit == "PB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    raise AssertionError  # pragma: no cover


def check_memory(configs: list[ExperimentConfig], workers: int) -> int:
    """Refuse a run set whose ``workers`` largest concurrent runs would not fit in available memory.

    Returns:
        The estimate in bytes.

    Raises:
        MemoryLimitError: the estimate exceeds :func:`available_memory`.
    """
    per_run = sorted(
        ((run_memory(c), c) for c in configs for _ in range(len(c.shapings) * c.runs)),
        key=lambda x: -x[0],
    )[: max(1, workers)]
    need = sum(m for m, _ in per_run)
    have = available_memory()
    if have is not None and need > have:
        big = per_run[0][1]
        raise MemoryLimitError(
            f"the runs would need about {_fmt_bytes(need)} of memory ({len(per_run)} at once; the largest, "
            f"{big.name}, {big.episodes:,} episodes x {BYTES_PER_EPISODE} B plus its tables) but "
            f"{_fmt_bytes(have)} is available; use fewer --episodes or --jobs"
        )
    return need


# --------------------------------------------------------------------------------------------
# What the folder holds
# --------------------------------------------------------------------------------------------


def _config_from_json(d: dict[str, Any]) -> ExperimentConfig | None:
    """Rebuild a config from its ``to_json`` (``None`` for a callable plan source or unknown fields)."""
    names = {f.name for f in fields(ExperimentConfig)}
    if not isinstance(d, dict) or set(d) - names or "name" not in d:
        return None
    if isinstance(d.get("plan_source"), str) and d["plan_source"].startswith("callable:"):
        return None
    kw = dict(d)
    kw["shapings"] = tuple(kw.get("shapings", ()))
    try:
        return ExperimentConfig(**kw)
    except (PlanshapeError, TypeError, ValueError):
        return None


def _earlier_configs(out: Path, skip: set[str]) -> list[tuple[ExperimentConfig, int]]:
    """Configs of earlier calls whose run files are in ``out`` (the latest settings of each name)."""
    runs = out / "runs"
    if not runs.is_dir():
        return []
    found = []
    for cdir in sorted(p for p in runs.iterdir() if p.is_dir() and p.name not in skip):
        groups: dict[str, tuple[float, dict, int, int]] = {}
        for js in cdir.glob("*/run*.json"):
            meta = read_meta(js)
            if meta is None or not isinstance(meta.get("config"), dict) or "base_seed" not in meta:
                continue
            cfg = meta["config"]
            if cfg.get("name") != cdir.name:
                continue
            key = json.dumps([{k: v for k, v in cfg.items() if k != "runs"}, meta["base_seed"]], sort_keys=True)
            mtime = js.stat().st_mtime
            last, _, _, top = groups.get(key, (0.0, cfg, 0, -1))
            groups[key] = (max(last, mtime), cfg, int(meta["base_seed"]), max(top, int(meta.get("run", 0))))
        if not groups:
            continue
        _, cfg, seed, top = max(groups.values(), key=lambda g: g[0])
        c = _config_from_json(cfg)
        if c is not None:
            found.append((replace(c, runs=top + 1), seed))
    return found


def describe_out(
    out: str | Path, configs: list[ExperimentConfig], base_seed: int, jobs: list[Job] | None = None
) -> tuple[list[tuple[ExperimentConfig, int]], list[dict[str, Any]]]:
    """Every complete run in ``out``: ``([(config, base_seed), ...], summary rows)``.

    The configs of this call come first, each with the runs of it that are complete; then the
    configs of earlier calls into ``out`` (read from their runs' ``.json``), each with its
    longest prefix of run indices whose files are all complete (a file of other settings ends
    the prefix, so the report, which reads runs by index, never mixes settings). A config with
    no complete run is left out.
    """
    out = Path(out)
    described: list[tuple[ExperimentConfig, int]] = []
    rows: list[dict[str, Any]] = []
    groups: list[tuple[ExperimentConfig, int, list[Job], bool]] = []
    if jobs is None:
        jobs = expand(configs, base_seed)
    for c in configs:
        groups.append((c, base_seed, [j for j in jobs if j.config == c.name], False))
    for c, seed in _earlier_configs(out, {c.name for c in configs}):
        try:
            groups.append((c, seed, expand([c], seed), True))
        except PlanshapeError as exc:
            warnings.warn(f"{c.name}: runs in {str(out)!r} are not described: {exc}", stacklevel=2)
    for c, seed, cjobs, earlier in groups:
        limit = c.runs
        done: list[tuple[Job, dict[str, np.ndarray]]] = []
        for job in cjobs:
            arrays = _complete(job, out)
            if arrays is not None:
                done.append((job, arrays))
            elif earlier and job.path(out).exists():
                limit = min(limit, job.run)
        done = [(j, a) for j, a in done if j.run < limit]
        if not done:
            continue
        described.append((replace(c, runs=limit) if earlier else c, seed))
        rows.extend(summary_row(j, a, _seconds_of(j, out)) for j, a in done)
    return described, rows


def write_config_json(
    out: Path,
    configs: list[ExperimentConfig],
    base_seed: int,
    extra: dict | None = None,
    *,
    described: list[tuple[ExperimentConfig, int]] | None = None,
    rows: list[dict[str, Any]] | None = None,
) -> None:
    """Write ``out/config.json``: the configs described (default ``configs``), seeds and versions.

    With ``described``, each config entry also holds its ``base_seed`` and ``complete_runs``
    (counted in ``rows``).
    """
    if described is None:
        entries = [c.to_json() for c in configs]
    else:
        count: dict[str, int] = {}
        for r in rows or []:
            count[r["config"]] = count.get(r["config"], 0) + 1
        entries = [dict(c.to_json(), base_seed=seed, complete_runs=count.get(c.name, 0)) for c, seed in described]
    doc = {
        "base_seed": base_seed,
        "final_window": FINAL_WINDOW,
        "configs": entries,
        "versions": versions(),
        **(extra or {}),
    }
    write_json_atomic(out / "config.json", doc, indent=1)


def write_summary(out: Path, rows: list[dict[str, Any]]) -> Path:
    """Write ``out/summary.csv`` (rows sorted by config, shaping, run)."""
    rows = sorted(rows, key=lambda r: (r["config"], r["shaping"], r["run"]))
    fields = [
        "config",
        "shaping",
        "learner",
        "run",
        "final_return",
        "final_flags",
        "final_steps",
        "total_steps",
        "capped",
        "seconds",
    ]

    def write(f: Any) -> None:
        import io

        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
        f.write(buf.getvalue().encode())

    write_atomic(out / "summary.csv", write)
    return out / "summary.csv"


@dataclass
class RunStats:
    """What :func:`run_configs` did.

    Attributes:
        jobs: runs of the configs asked for.
        ran: runs computed by this call.
        skipped: runs found complete.
        seconds: wall time.
        total_steps: steps of the complete runs of the configs asked for.
        workers: processes used (1: this process).
        described: every config with complete runs in ``out`` (this call's and earlier calls'),
            with the runs it has; what summary.csv and config.json describe, and what the report
            and plots should be made from.
        complete: complete runs in ``out`` (rows of summary.csv).
    """

    jobs: int
    ran: int
    skipped: int
    seconds: float
    total_steps: int
    workers: int = 1
    described: list[ExperimentConfig] = field(default_factory=list)
    complete: int = 0


def _remove_stale_temporaries(out: Path) -> None:
    # Under the lock no one else writes here, so a temporary file is the leftover of a killed writer.
    runs = out / "runs"
    if runs.is_dir():
        for tmp in runs.glob("*/*/.*.tmp"):
            with contextlib.suppress(OSError):
                tmp.unlink()


def run_configs(
    configs: list[ExperimentConfig],
    out: str | Path,
    *,
    jobs: int | None = None,
    base_seed: int = DEFAULT_SEED,
    progress: bool = True,
    executor: Executor | None = None,
) -> RunStats:
    """Run every job of ``configs`` (skipping complete ones) and write config.json and summary.csv.

    The folder is locked for the call (:func:`lock_output`). Before anything runs, the memory the
    concurrent runs need is estimated and the call refused when it exceeds what is available.
    The workers compute; this process writes every run file (the same files whichever executor
    ran the job). A job that raises is reported on stderr with its name and the others go on;
    :class:`~planshape.errors.JobsFailedError` then names them all. On SIGINT or SIGTERM, pending
    jobs are cancelled, the workers stopped, summary.csv and config.json written from the complete
    runs on disk, and :class:`RunInterrupted` raised.

    Args:
        configs: the experiments.
        out: output folder.
        jobs: worker processes of the local executor (default: the CPUs available), capped at the
            CPUs available and at the runs to do; 1 runs in this process. Ignored with ``executor``.
        base_seed: the seed all run seeds derive from.
        progress: show a tqdm progress bar.
        executor: where the jobs run (default: a :class:`~planshape.experiments.executors.LocalExecutor`
            of ``jobs`` processes, closed at the end); one passed in is left open for the caller,
            unless an interrupt aborted it.

    Raises:
        ConfigurationError: no configs, or ``jobs`` is not a positive integer.
        MemoryLimitError: the runs would not fit in memory.
        OutputLockedError: another process is writing into ``out``.
        JobsFailedError: some jobs raised (the others are complete and described).
        RunInterrupted: SIGINT or SIGTERM.
    """
    if not configs:
        raise ConfigurationError("no experiments selected")
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int | np.integer) or jobs < 1):
        raise ConfigurationError(f"jobs must be a positive integer, got {jobs!r}")
    requested = int(jobs) if jobs is not None else available_cpus()
    n_runs = sum(len(c.shapings) * c.runs for c in configs)
    concurrent = executor.local_workers if executor is not None else requested
    check_memory(configs, min(concurrent, available_cpus(), n_runs))
    out = Path(out)
    with lock_output(out), terminate_raises():
        return _run_locked(configs, out, requested, base_seed, progress, executor)


def job_cost(job: Job) -> float:
    """A job's estimated cost in SARSA step units: ``episodes``, times ``1 + n`` for Dyna-Q with ``n`` planning steps.

    Only its order matters: it ranks jobs for :func:`submission_order`.
    """
    per_step = 1 + job.learner.planning_steps if job.learner.kind == "dyna_q" else 1
    return float(job.episodes) * per_step


def submission_order(jobs: list[Job]) -> list[Job]:
    """The jobs in the order they go to the pool: highest :func:`job_cost` first, ties in their own order."""
    return [job for _, job in sorted(enumerate(jobs), key=lambda ij: (-job_cost(ij[1]), ij[0]))]


def _run_locked(configs: list[ExperimentConfig], out: Path, requested: int, base_seed: int,
                progress: bool, executor: Executor | None) -> RunStats:
    t0 = time.perf_counter()
    _remove_stale_temporaries(out)
    all_jobs = expand(configs, base_seed)
    todo = [job for job in all_jobs if _complete(job, out) is None]
    # A run to redo is removed now, not when its new result arrives, so that an interrupted call
    # leaves no run of other settings where the report reads this config's runs.
    for job in todo:
        job.path(out).unlink(missing_ok=True)
    own = executor is None
    if executor is None:
        executor = LocalExecutor(max(1, min(requested, available_cpus(), len(todo))))
    workers = max(1, min(executor.workers, len(todo)))
    bar = _bar(len(all_jobs), len(all_jobs) - len(todo), progress, f"reproduce ({executor.name}, {workers} workers)")
    failures: list[tuple[str, BaseException]] = []

    def finish() -> RunStats:
        described, rows = describe_out(out, configs, base_seed, all_jobs)
        write_summary(out, rows)
        write_config_json(out, configs, base_seed, described=described, rows=rows)
        names = {c.name for c in configs}
        return RunStats(
            jobs=len(all_jobs),
            ran=len(todo) - len(failures),
            skipped=len(all_jobs) - len(todo),
            seconds=time.perf_counter() - t0,
            total_steps=int(sum(r["total_steps"] for r in rows if r["config"] in names)),
            workers=workers,
            described=[c for c, _ in described],
            complete=len(rows),
        )

    try:
        # Longest jobs first so the workers do not end on a straggler; results do not depend on
        # the order (each job has its own seed) and the summary keeps the jobs' own order.
        order = submission_order(todo)
        # The tables of a config's shaping are one object shared by its runs: sent once, not per job.
        handles: dict[int, Any] = {}
        items = []
        for job in order:
            if job.shaping is not None and id(job.shaping) not in handles:
                handles[id(job.shaping)] = executor.share(job.shaping)
            shared = handles[id(job.shaping)] if job.shaping is not None else None
            items.append((replace(job, shaping=None), shared))
        for i, result in executor.map_unordered(compute_job, items):
            job = order[i]
            if isinstance(result, BaseException):
                failures.append((job_name(job), result))
                _report_failure(bar, job, result)
            else:
                write_run(job, out, result)
            bar.update(1)
    except KeyboardInterrupt as exc:
        executor.abort()
        bar.close()
        signum = exc.signum if isinstance(exc, RunInterrupted) else int(signal.SIGINT)
        # Further signals must not cut the summary short; it is written from what is on disk.
        with _signals_ignored():
            if own:
                executor.close()
            stats = finish()
        stats.ran = sum(1 for j in todo if _complete(j, out) is not None)
        raise RunInterrupted(signum, stats) from None
    except BaseException:
        executor.abort()
        bar.close()
        with _signals_ignored():
            if own:
                executor.close()
            finish()
        raise
    bar.close()
    if own:
        executor.close()
    stats = finish()
    if failures:
        raise JobsFailedError(_failures_message(failures, len(todo)), failures)
    return stats


def _report_failure(bar: Any, job: Job, exc: BaseException) -> None:
    text = f"planshape: run {job_name(job)} failed: {type(exc).__name__}: {' '.join(str(exc).split())[:300]}"
    write = getattr(bar, "write", None)
    if write is not None:  # above the bar, which would otherwise overwrite the line
        write(text, file=sys.stderr)
    else:
        print(text, file=sys.stderr)


def _failures_message(failures: list[tuple[str, BaseException]], ran: int) -> str:
    shown = "; ".join(f"{name} ({type(exc).__name__}: {' '.join(str(exc).split())[:120]})"
                      for name, exc in failures[:10])
    more = f"; and {len(failures) - 10} more" if len(failures) > 10 else ""
    return (
        f"{len(failures)} of {ran} runs failed: {shown}{more}; the other runs are complete and kept; "
        "fix the cause and run the same command again to redo only the failed runs"
    )


@contextlib.contextmanager
def _signals_ignored() -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


class _NoBar:
    """What a disabled progress bar does: nothing (the calls of tqdm the commands make)."""

    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        pass

    def close(self) -> None:
        pass


def _bar(total: int, initial: int, enabled: bool, desc: str = "reproduce", **options: Any) -> Any:
    """A tqdm bar of runs on stderr (``options`` go to tqdm), or a :class:`_NoBar` when disabled."""
    if not enabled:
        return _NoBar()
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency, but a bar is not essential
        return _NoBar()
    return tqdm(total=total, initial=initial, unit="run", desc=desc, file=sys.stderr, **options)


__all__ = [
    "BYTES_PER_EPISODE",
    "DEFAULT_SEED",
    "Job",
    "RunInterrupted",
    "RunResult",
    "RunStats",
    "available_cpus",
    "available_memory",
    "check_memory",
    "compute_job",
    "describe_out",
    "expand",
    "capped_episodes",
    "job_fingerprint",
    "job_name",
    "learner_of",
    "load_run",
    "lock_output",
    "plan_for",
    "read_meta",
    "resolve_level",
    "run_configs",
    "run_job",
    "run_memory",
    "shaping_for",
    "start_abstract_id",
    "terminate_raises",
    "versions",
    "write_run",
]
