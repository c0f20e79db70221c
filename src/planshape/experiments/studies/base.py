"""What a study is: its jobs (one per condition and seed) and how it runs and reports them.

The registry and the resumable runner are in :mod:`planshape.experiments.studies.registry`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


@dataclass(frozen=True)
class StudyJob:
    """One run of a study: a condition and a seed, with the config that determines it.

    Attributes:
        study: the study's name.
        condition: e.g. ``"DoorKey-8x8/plan"``; a path below ``runs/``.
        seed: the run's seed.
        config: JSON-able settings the run function reads (budget, env, hyperparameters, ...).
        fingerprint: hash of the config, seed, study, version and source digest, and PDDL hashes (set by
            :func:`run_study`).
    """

    study: str
    condition: str
    seed: int
    config: dict[str, Any]
    fingerprint: str = ""

    def path(self, out: Path) -> Path:
        """The run's ``.npz`` file."""
        return out / "runs" / self.condition / f"seed{self.seed}.npz"


@dataclass(frozen=True)
class Study:
    """A registered study.

    Attributes:
        name: the registry key (``planshape study NAME``).
        description: one line for listings.
        make_jobs: ``make_jobs(quick, seeds)`` -> the jobs (fingerprint still empty).
        run: ``run(job)`` -> the run's arrays; a module-level function, so a worker process can run it.
        report: ``report(study, jobs, results, page_dir, context)`` -> the page written, where
            ``results`` maps each job's condition and seed to its arrays and ``context`` holds
            the command, machine and times to state on the page.
        pddl: the PDDL files the runs read, hashed into each fingerprint.
        default_seeds: seeds of a full run.
    """

    name: str
    description: str
    make_jobs: Callable[[bool, int | None], list[StudyJob]]
    run: Callable[[StudyJob], dict[str, np.ndarray]]
    report: Callable[..., Path]
    pddl: tuple[str, ...] = ()
    default_seeds: int = 5


__all__ = ["Study", "StudyJob"]
