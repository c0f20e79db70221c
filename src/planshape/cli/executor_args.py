"""``--executor`` and ``--address``: where a command's jobs run, for every command that runs many.

Example::

    add_executor_arguments(parser)
    ...
    executor = executor_from_args(args, args.jobs)
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from planshape.errors import ConfigurationError

if TYPE_CHECKING:  # the executors module is imported when a command runs, not when the CLI parses
    from planshape.experiments.executors import Executor

EXECUTORS = ("local", "ray")


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--executor {local,ray}`` (default local) and ``--address ADDR`` to ``parser``."""
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="where the jobs run: local (a process pool of --jobs processes, the default) or ray (a Ray cluster: "
        "one started on this machine with --jobs CPUs, or the one at --address; needs planshape[ray])",
    )
    parser.add_argument(
        "--address",
        metavar="ADDR",
        default=None,
        help="with --executor ray: the cluster to join, HOST:PORT (as `ray start --head` prints) or auto "
        "(the cluster this machine belongs to); default: start Ray here",
    )


def executor_from_args(args: argparse.Namespace, jobs: int | None) -> Executor:
    """The executor ``args`` ask for; close it when done (it is a context manager).

    Args:
        args: parsed arguments with ``executor`` and ``address`` (see :func:`add_executor_arguments`).
        jobs: worker processes of the local executor, or CPUs of a Ray started here (default: the
            CPUs available); with ``--address`` the cluster's own CPUs are used and ``jobs`` must be None.

    Raises:
        ConfigurationError: ``--address`` without ``--executor ray``, a malformed address, or
            ``--jobs`` with ``--address``.
        MissingDependencyError: ``--executor ray`` without Ray installed.
        ExecutorError: the cluster cannot be reached.
    """
    from planshape.experiments.executors import LocalExecutor, RayExecutor, check_address

    kind = getattr(args, "executor", "local") or "local"
    address = getattr(args, "address", None)
    if address is not None and kind != "ray":
        raise ConfigurationError(
            f"--address {address!r} names a Ray cluster; it needs --executor ray (the local executor has no address)"
        )
    if kind == "local":
        return LocalExecutor(jobs)
    if address is not None:
        check_address(address)
        if jobs is not None:
            raise ConfigurationError(
                f"--jobs {jobs} sets the CPUs of a Ray started here; the cluster at {address!r} has its own "
                "(`ray start --num-cpus`): leave --jobs out"
            )
    return RayExecutor(address=address, num_cpus=jobs)


__all__ = ["EXECUTORS", "add_executor_arguments", "executor_from_args"]
