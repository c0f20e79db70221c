"""Run experiment configs: plan and tabulate once, run jobs in parallel, store atomically.

Layout of ``out``::

    config.json                       every config, hyperparameters and library versions
    summary.csv                       one row per run (final performance)
    runs/<config>/<shaping>/run<r>.npz   env_return (float64), flags (int8), steps (int32)
                                         [+ entries, visited_abstract, visited_states]
    runs/<config>/<shaping>/run<r>.json  the job's config, seed and timing

A run file is written to a temporary file and renamed into place (``os.replace``), so a
file that exists is complete. Restarting with the same ``out`` skips runs whose file
exists, loads and matches the job (episodes and seed); anything else is (re)run.
"""

from __future__ import annotations

import csv
import os
import platform
import sys
import time
from collections.abc import Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from planshape.envs import ABSTRACT_PREDICATES, FLAG_REWARD
from planshape.errors import ConfigurationError
from planshape.experiments.compiled.engine import Learner, Shaping, World, run_engine
from planshape.experiments.compiled.tabulate import world_of
from planshape.experiments.reproduction.configs import SHAPING_POTENTIALS, ExperimentConfig, run_seed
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
    """The engine tables of one shaping of a config, and a description for the records."""
    from planshape.envs import get_pair, load_map
    from planshape.experiments.compiled.tabulate import tabulate
    from planshape.potentials import build_potential, potential_options

    pot_name = SHAPING_POTENTIALS[shaping]
    if pot_name is None:
        return None, {"potential": None}
    key = (
        config.pair,
        shaping,
        repr(config.plan_source),
        config.planner,
        config.scale,
        config.max_return,
        config.gamma,
        config.zero_terminal,
    )
    if cache is not None and key in cache:
        return cache[key]
    pair = get_pair(config.pair)
    if pot_name == "cost-aware":
        from planshape.envs.flag_costs import cost_aware_plan

        cap = cost_aware_plan(config.pair, config.planner, timeout=config.planner_timeout,
                              max_return=config.max_return)
        pot, plan = cap.potential, cap.plan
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
        pot = build_potential(
            pot_name,
            task,
            plan,
            scale=config.scale,
            max_return=config.max_return,
            predicates=ABSTRACT_PREDICATES,
            **{k: v for k, v in options.items() if k in accepted},
        )
    tables = tabulate(pot, load_map(pair.map_name), config.gamma, config.zero_terminal)
    info = {
        "potential": pot_name,
        "repr": repr(pot),
        "plan": plan_desc,
        "plan_length": int(plan.length),
        "plan_actions": list(plan.actions),
    }
    if cache is not None:
        cache[key] = (tables, info)
    return tables, info


def expand(configs: Iterable[ExperimentConfig], base_seed: int = DEFAULT_SEED) -> list[Job]:
    """All jobs of the configs (config × shaping × run), plans and tables computed once."""
    from planshape.envs import get_pair

    cache: dict = {}
    jobs = []
    for c in configs:
        pair = get_pair(c.pair)
        learner = Learner(
            kind=c.learner,
            alpha=c.alpha,
            gamma=c.gamma,
            eps_start=c.eps_start,
            eps_end=c.eps_end,
            planning_steps=c.planning_steps,
        )
        for s in c.shapings:
            tables, info = shaping_for(c, s, cache)
            for r in range(c.runs):
                seed = tuple(run_seed(base_seed, c, s, r))
                meta = {"config": c.to_json(), "shaping": s, "run": r, "seed": list(seed), "shaping_info": info}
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
                    )
                )
    return jobs


# --------------------------------------------------------------------------------------------
# Workers
# --------------------------------------------------------------------------------------------


@cache
def _world(map_name: str, max_episode_steps: int) -> World:
    return world_of(map_name, max_episode_steps)


def run_job(job: Job, out: Path) -> dict[str, Any]:
    """Run one job and write its files; returns its summary row."""
    t0 = time.perf_counter()
    world = _world(job.map_name, job.max_episode_steps)
    rng = np.random.default_rng(np.random.SeedSequence(list(job.seed)))
    res = run_engine(world, job.shaping, job.learner, job.episodes, rng, record_episodes=job.record_episodes)
    seconds = time.perf_counter() - t0
    arrays: dict[str, np.ndarray] = {
        "env_return": res.env_return.astype(np.float64),
        "flags": res.flags.astype(np.int8),
        "steps": res.steps.astype(np.int32),
        "seed": np.asarray(job.seed, dtype=np.int64),
    }
    if res.visits is not None:
        arrays["entries"] = res.visits.entries.astype(np.int64)
        arrays["visited_abstract"] = res.visits.visited_abstract
        arrays["visited_states"] = res.visits.visited_states
    path = job.path(out)
    meta = dict(job.meta, seconds=seconds, total_steps=int(res.steps.sum()), pid=os.getpid())
    # JSON first: the .npz is the completion marker, so a run with an .npz always has its JSON.
    write_json_atomic(path.with_suffix(".json"), meta, indent=1)
    write_atomic(path, lambda f: np.savez(f, **arrays))
    return summary_row(job, arrays, seconds)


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
        "seconds": "" if seconds is None else round(seconds, 3),
    }


def load_run(path: Path) -> dict[str, np.ndarray] | None:
    """The arrays of a run file, or ``None`` when it is missing or unreadable."""
    try:
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, KeyError):
        return None
    except Exception:  # noqa: BLE001 - a corrupt zip raises assorted errors; treat all as "not done"
        return None


def _complete(job: Job, out: Path) -> dict[str, np.ndarray] | None:
    arrays = load_run(job.path(out))
    if arrays is None or "env_return" not in arrays or len(arrays["env_return"]) != job.episodes:
        return None
    if "seed" in arrays and tuple(int(x) for x in arrays["seed"]) != tuple(job.seed):
        return None
    return arrays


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
    return out


def write_config_json(out: Path, configs: list[ExperimentConfig], base_seed: int, extra: dict | None = None) -> None:
    """Write ``out/config.json``."""
    doc = {
        "base_seed": base_seed,
        "final_window": FINAL_WINDOW,
        "configs": [c.to_json() for c in configs],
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
    """What :func:`run_configs` did."""

    jobs: int
    ran: int
    skipped: int
    seconds: float
    total_steps: int


def run_configs(
    configs: list[ExperimentConfig],
    out: str | Path,
    *,
    jobs: int | None = None,
    base_seed: int = DEFAULT_SEED,
    progress: bool = True,
) -> RunStats:
    """Run every job of ``configs`` (skipping complete ones) and write config.json and summary.csv.

    Args:
        configs: the experiments.
        out: output folder.
        jobs: worker processes (default ``os.cpu_count()``); 1 runs in this process.
        base_seed: the seed all run seeds derive from.
        progress: show a tqdm progress bar.
    """
    if not configs:
        raise ConfigurationError("no experiments selected")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    all_jobs = expand(configs, base_seed)
    write_config_json(out, configs, base_seed)
    rows: list[dict[str, Any]] = []
    todo: list[Job] = []
    for job in all_jobs:
        arrays = _complete(job, out)
        if arrays is None:
            todo.append(job)
        else:
            rows.append(summary_row(job, arrays))
    n_jobs = max(1, int(jobs or os.cpu_count() or 1))
    bar = _bar(len(all_jobs), len(all_jobs) - len(todo), progress)
    try:
        if n_jobs == 1 or len(todo) <= 1:
            for job in todo:
                rows.append(run_job(job, out))
                bar.update(1)
        else:
            # Longest jobs first (Dyna-Q, then by episodes) so the pool does not end on a straggler.
            todo.sort(key=lambda j: (j.learner.kind != "dyna_q", -j.episodes))
            with ProcessPoolExecutor(max_workers=min(n_jobs, len(todo))) as pool:
                pending = {pool.submit(run_job, job, out) for job in todo}
                while pending:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for f in done:
                        rows.append(f.result())
                        bar.update(1)
    finally:
        bar.close()
        write_summary(out, rows)
    return RunStats(
        jobs=len(all_jobs),
        ran=len(todo),
        skipped=len(all_jobs) - len(todo),
        seconds=time.perf_counter() - t0,
        total_steps=int(sum(r["total_steps"] for r in rows)),
    )


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def _bar(total: int, initial: int, enabled: bool) -> Any:
    if not enabled:
        return _NoBar()
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency, but a bar is not essential
        return _NoBar()
    return tqdm(total=total, initial=initial, unit="run", desc="reproduce", file=sys.stderr)


__all__ = [
    "DEFAULT_SEED",
    "Job",
    "RunStats",
    "expand",
    "load_run",
    "plan_for",
    "run_configs",
    "run_job",
    "shaping_for",
    "versions",
]
