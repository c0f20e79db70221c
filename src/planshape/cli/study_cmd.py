"""``planshape study NAME``: run a published study (resumable) and write its page, table and plots."""

from __future__ import annotations

import argparse
import contextlib
import shlex
import sys
from pathlib import Path

from planshape.cli.executor_args import add_executor_arguments, executor_from_args
from planshape.cli.types import path_arg, positive_int
from planshape.errors import ConfigurationError

#: Where ``--publish`` writes the page and plots, relative to the current folder (the repository root).
PUBLISH_DIR = Path("docs/studies")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``study`` command."""
    p = sub.add_parser(
        "study",
        help="run a published study (doorkey, unlockpickup, taxi) and write its page and plots",
        description="Run each (condition, seed) of a study as a job, store each run's arrays atomically in "
        "OUT/runs/ with a fingerprint of everything that determines it, then write OUT/NAME.md (a table with "
        "95 % intervals) and OUT/img/*.png. Restarting with the same --out reuses the runs whose fingerprint "
        "matches and redoes the others.",
    )
    p.add_argument("name", help="the study (see `planshape study --list`)", nargs="?")
    p.add_argument("--list", action="store_true", help="list the studies and exit")
    p.add_argument("--out", type=path_arg,
                   help="folder of the run files (default results/studies/NAME, or NAME-quick with --quick)")
    p.add_argument("--quick", action="store_true", help="a tiny budget, to try the command (seconds)")
    p.add_argument("--seeds", type=positive_int, default=None, help="seeds per condition (default: the study's)")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="worker processes, or CPUs of a Ray started here (default 1)")
    add_executor_arguments(p)
    p.add_argument(
        "--publish",
        action="store_true",
        help=f"write the page and plots into {PUBLISH_DIR}/ (run from the repository root) instead of --out",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``planshape study``."""
    from planshape.experiments.studies.registry import get_study, run_study, study_names

    if args.list or args.name is None:
        for name in study_names():
            print(f"{name}: {get_study(name).description}")
        return 0 if args.list else 2
    study = get_study(args.name)  # an unknown name is an error listing the names
    if args.seeds is not None and args.seeds < 1:
        raise ConfigurationError(f"--seeds must be at least 1, got {args.seeds}")
    if args.jobs is not None and args.jobs < 1:
        raise ConfigurationError(f"--jobs must be at least 1, got {args.jobs}")
    jobs = args.jobs or 1
    out = Path(args.out or f"results/studies/{study.name}{'-quick' if args.quick else ''}")
    page_dir = None
    if args.publish:
        if not Path("docs").is_dir() or not Path("mkdocs.yml").is_file():
            raise ConfigurationError(
                f"--publish writes into {PUBLISH_DIR}/ of the repository; the current folder {Path.cwd()} has no "
                "docs/ and mkdocs.yml: run it from the repository root, or leave --publish out to write into --out"
            )
        page_dir = PUBLISH_DIR
    command = "planshape " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:2] == ["study"] else None
    if command is None:
        parts = ["planshape study", study.name] + (["--quick"] if args.quick else [])
        parts += [f"--seeds {args.seeds}"] if args.seeds else []
        parts += [f"--jobs {jobs}"] + (["--publish"] if args.publish else [])
        command = " ".join(parts)
    executor = None
    if args.executor != "local" or args.address is not None:
        # Without --jobs, a Ray started here gets the CPUs available (the local default is 1 process).
        executor = executor_from_args(args, args.jobs)
    with executor or contextlib.nullcontext():
        res = run_study(study.name, out, quick=args.quick, seeds=args.seeds, jobs=jobs,
                        progress=not args.no_progress, page_dir=page_dir, command=command, executor=executor)
    print(f"{res.jobs} runs ({res.ran} run, {res.skipped} reused), {res.seconds:.1f} s; page: {res.page}")
    return 0
