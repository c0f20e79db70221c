"""The published studies: a registry, and a resumable runner shared by all of them.

A study is a set of jobs, one per (condition, seed), and a report. :func:`run_study` runs the
jobs that are not complete yet on an executor (a local pool of ``jobs`` processes, or Ray), then
writes the study's page and plots; the workers compute, this process writes every run file. Layout of ``out``::

    runs/<condition>/seed<k>.npz    the run's arrays (study-specific, e.g. episode returns)
    runs/<condition>/seed<k>.json   its config, seed, fingerprint and timing
    <name>.md, img/<name>-*.png      the page and its plots (or under ``publish``)

Resuming: a run is reused only when its ``.json`` holds the same fingerprint, a hash of
everything that determines its numbers (the job's config and seed, the study's name, the
planshape version and the SHA-256 of each PDDL file the study reads), and its ``.npz``
loads. Both files are written atomically, the JSON first, so a run with an ``.npz`` is complete.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planshape.errors import ConfigurationError, JobsFailedError
from planshape.experiments.executors import Executor, LocalExecutor
from planshape.experiments.provenance import code_identity
from planshape.experiments.reproduction.runner import _bar, load_run, versions
from planshape.experiments.studies.base import Study, StudyJob
from planshape.experiments.studies.doorkey import DOORKEY, UNLOCKPICKUP
from planshape.experiments.studies.taxi_study import TAXI
from planshape.fileio import write_atomic, write_json_atomic
from planshape.planning.names import closest
from planshape.resources import resolve

#: The studies by name.
STUDIES: dict[str, Study] = {s.name: s for s in (DOORKEY, UNLOCKPICKUP, TAXI)}


def get_study(name: str) -> Study:
    """The study of that name.

    Raises:
        ConfigurationError: no such study (the message lists the names and the closest one).
    """
    if name not in STUDIES:
        raise ConfigurationError(
            f"no study named {name!r} ({closest(name, STUDIES)}); `planshape study --list` describes each"
        )
    return STUDIES[name]


def study_names() -> list[str]:
    """The registered study names, sorted."""
    return sorted(STUDIES)


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes (shipped paths like ``pddl/doorkey/domain.pddl`` resolve)."""
    return hashlib.sha256(Path(resolve(path)).read_bytes()).hexdigest()


def fingerprint(job: StudyJob, pddl: tuple[str, ...]) -> str:
    """A hash of everything that determines a run's numbers (planshape's code among them: :func:`code_identity`)."""
    doc = {
        "study": job.study,
        "condition": job.condition,
        "seed": job.seed,
        "config": job.config,
        "planshape": code_identity(),
        "pddl": {p: file_sha256(p) for p in pddl},
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:20]


def _complete(job: StudyJob, out: Path) -> dict[str, np.ndarray] | None:
    path = job.path(out)
    try:
        meta = json.loads(path.with_suffix(".json").read_text())
    except (OSError, ValueError):
        return None
    if meta.get("fingerprint") != job.fingerprint:
        return None
    return load_run(path)


def _compute_one(study_name: str, job: StudyJob) -> tuple[dict[str, np.ndarray], float, int]:
    # A worker's part: compute, write nothing.
    study = get_study(study_name)
    t0 = time.perf_counter()
    arrays = study.run(job)
    return arrays, time.perf_counter() - t0, os.getpid()


def _write_one(job: StudyJob, out: Path, arrays: dict[str, np.ndarray], seconds: float, pid: int) -> None:
    # The driver's part: the JSON first, then the .npz (the completion marker).
    path = job.path(out)
    meta = {
        "study": job.study,
        "condition": job.condition,
        "seed": job.seed,
        "config": job.config,
        "fingerprint": job.fingerprint,
        "seconds": round(seconds, 3),
        "pid": pid,
    }
    write_json_atomic(path.with_suffix(".json"), meta, indent=1)
    write_atomic(path, lambda f: np.savez(f, **arrays))


@dataclass
class StudyResult:
    """What :func:`run_study` did.

    Attributes:
        jobs: runs of the study.
        ran: runs computed now.
        skipped: runs reused from ``out``.
        seconds: wall time of this call.
        page: the page written.
    """

    jobs: int
    ran: int
    skipped: int
    seconds: float
    page: Path


def run_study(
    name: str,
    out: str | Path,
    *,
    quick: bool = False,
    seeds: int | None = None,
    jobs: int = 1,
    progress: bool = True,
    page_dir: str | Path | None = None,
    command: str | None = None,
    executor: Executor | None = None,
) -> StudyResult:
    """Run a study's missing runs, then write its page and plots.

    Args:
        name: a name from :func:`study_names`.
        out: the folder of the run files (and of the page, unless ``page_dir`` is given).
        quick: the study's tiny budget (for tests and a first look).
        seeds: seeds per condition (default: the study's).
        jobs: worker processes; 1 runs in this process.
        progress: show a tqdm progress bar.
        page_dir: where ``<name>.md`` and ``img/`` go (default ``out``).
        command: the command line to state on the page.
        executor: where the runs are computed (default: a local pool of ``jobs`` processes); one
            passed in is left open for the caller.

    Raises:
        JobsFailedError: some runs raised (the others are written; the page is not).
    """
    study = get_study(name)
    if seeds is not None and (isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1):
        raise ConfigurationError(f"seeds must be a positive integer, got {seeds!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigurationError(f"jobs must be a positive integer, got {jobs!r}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    all_jobs = [
        StudyJob(j.study, j.condition, j.seed, j.config, fingerprint(j, study.pddl))
        for j in study.make_jobs(quick, seeds)
    ]
    results: dict[tuple[str, int], dict[str, np.ndarray]] = {}
    seconds: dict[tuple[str, int], float] = {}
    todo = []
    for job in all_jobs:
        arrays = _complete(job, out)
        if arrays is None:
            todo.append(job)
        else:
            results[(job.condition, job.seed)] = arrays
    bar = _bar(len(all_jobs), len(all_jobs) - len(todo), progress)
    if hasattr(bar, "set_description"):
        bar.set_description(f"study {name}")
    own = executor is None
    if executor is None:
        executor = LocalExecutor(max(1, min(jobs, len(todo))))
    failures: list[tuple[str, BaseException]] = []
    try:
        for i, result in executor.map_unordered(_compute_one, [(name, job) for job in todo]):
            job = todo[i]
            if isinstance(result, BaseException):
                failures.append((f"{job.condition}/seed{job.seed}", result))
            else:
                arrays, s, pid = result
                _write_one(job, out, arrays, s, pid)
                results[(job.condition, job.seed)] = arrays
                seconds[(job.condition, job.seed)] = s
            bar.update(1)
    except BaseException:
        executor.abort()
        raise
    finally:
        bar.close()
        if own:
            executor.close()
    if failures:
        shown = "; ".join(f"{n} ({type(e).__name__}: {' '.join(str(e).split())[:120]})" for n, e in failures[:10])
        raise JobsFailedError(
            f"{len(failures)} of {len(todo)} runs of study {name} failed: {shown}; the other runs are kept; fix the "
            "cause and run the same command again to redo only the failed runs",
            failures,
        )
    run_seconds = _run_seconds(all_jobs, out)
    context = {
        "command": command or f"planshape study {name}",
        "machine": f"{platform.machine()}, {os.cpu_count()} CPU(s), {platform.platform()}",
        "versions": versions(),
        "jobs": jobs,
        "run_seconds": run_seconds,
        "date": time.strftime("%Y-%m-%d"),
    }
    page = study.report(study, all_jobs, results, Path(page_dir) if page_dir is not None else out, context)
    return StudyResult(len(all_jobs), len(todo), len(all_jobs) - len(todo), time.perf_counter() - t0, page)


def _run_seconds(jobs: list[StudyJob], out: Path) -> float:
    """The summed compute time of the runs, read from their JSON (resumed runs included)."""
    total = 0.0
    for job in jobs:
        try:
            total += float(json.loads(job.path(out).with_suffix(".json").read_text()).get("seconds", 0.0))
        except (OSError, ValueError):
            pass
    return total


__all__ = [
    "STUDIES",
    "Study",
    "StudyJob",
    "StudyResult",
    "file_sha256",
    "fingerprint",
    "get_study",
    "run_study",
    "study_names",
]
