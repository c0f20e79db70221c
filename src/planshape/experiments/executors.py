"""Where experiment tasks run: local processes (:class:`LocalExecutor`) or a Ray cluster (:class:`RayExecutor`).

An :class:`Executor` runs one function over many argument tuples and yields each result as it
arrives, with the index of its arguments, so that the caller (the driver) writes every output
file itself: the workers compute and return, they never touch the output folder. That keeps the
files of a run the same whichever executor computed it, and leaves one process to hold the
folder's lock.

Large inputs that many tasks read (the tabulated potentials a config's runs share) go through
:meth:`Executor.share` once; a task gets the object itself in place of the handle.

Example::

    with RayExecutor(address="auto") as ex:
        table = ex.share(big_table)
        for i, result in ex.map_unordered(work, [(table, k) for k in range(100)]):
            ...
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import signal
import socket
import sys
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from planshape.errors import ConfigurationError, ExecutorError, MissingDependencyError

#: Retries of a Ray task whose worker died (killed, out of memory, node lost); an exception the
#: task raises itself is never retried: it would raise again.
RAY_MAX_RETRIES = 3

#: How long the driver blocks waiting for Ray results before it lets Python run signal handlers
#: (Ctrl-C and SIGTERM are only seen between waits).
_RAY_WAIT_SECONDS = 0.2
# How often a local map looks for a recorded signal (see _DeferredSignals).
_POLL_SECONDS = 0.1


def available_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


class Shared:
    """A handle to an object shared by many tasks (see :meth:`Executor.share`)."""

    __slots__ = ("obj",)

    def __init__(self, obj: Any) -> None:
        self.obj = obj


def _resolve(args: Sequence[Any]) -> list[Any]:
    return [a.obj if isinstance(a, Shared) else a for a in args]


def _call_local(fn: Callable[..., Any], args: Sequence[Any]) -> Any:
    return fn(*_resolve(args))


class Executor(ABC):
    """Runs tasks somewhere and hands their results back to the caller.

    Attributes:
        name: ``"local"`` or ``"ray"`` (for progress bars and records).
    """

    name: str = "executor"

    @property
    @abstractmethod
    def workers(self) -> int:
        """How many tasks run at once (processes here, or the cluster's CPUs)."""

    @property
    def local_workers(self) -> int:
        """How many of those tasks run on this machine (what its memory must hold)."""
        return self.workers

    def share(self, obj: Any) -> Any:
        """A handle to pass in place of ``obj`` in many tasks' arguments; each task receives ``obj``.

        The handle must be a top-level element of a task's argument tuple.
        """
        return Shared(obj)

    @abstractmethod
    def map_unordered(self, fn: Callable[..., Any], items: Iterable[Sequence[Any]]) -> Iterator[tuple[int, Any]]:
        """Run ``fn(*item)`` for every item; yield ``(index, result)`` in the order they finish.

        A task that raises yields ``(index, exception)`` (an instance of :class:`BaseException`)
        and the others go on. ``fn`` must be importable by name (a module-level function) for
        executors that run it in other processes. Tasks are started in the order of ``items``.
        """

    @abstractmethod
    def abort(self) -> None:
        """Stop every pending and running task now (on an interrupt); their results are lost."""

    @abstractmethod
    def close(self) -> None:
        """Release the workers (and whatever the executor started)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# --------------------------------------------------------------------------------------------
# Local processes
# --------------------------------------------------------------------------------------------

#: The process a pool worker serves (set by :func:`worker_init`; ``None`` outside pool workers).
_PARENT_PID: int | None = None


def parent_gone() -> bool:
    """True in a pool worker whose parent died (it is an orphan; its results would reach no one)."""
    return _PARENT_PID is not None and os.getppid() != _PARENT_PID


def _watch_parent(interval: float) -> None:
    # Fallback for when PR_SET_PDEATHSIG is not there (not Linux) or did not fire: a worker whose
    # parent died is re-parented, so its parent pid changes.
    while True:
        time.sleep(interval)
        if parent_gone():
            os._exit(1)


#: Called in each new pool worker before it runs a task (e.g. to close inherited descriptors).
WORKER_SETUP: list[Callable[[], None]] = []


def worker_init(parent_pid: int) -> None:
    """Pool worker set-up: die with the parent, leave interrupts to the parent, run :data:`WORKER_SETUP`."""
    global _PARENT_PID
    _PARENT_PID = parent_pid
    # The parent handles Ctrl-C and terminates the workers; a worker that raised KeyboardInterrupt
    # itself would print a traceback and break the pool.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    for setup in WORKER_SETUP:
        setup()
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the watcher thread remains
            pass
    if parent_gone():  # the parent died before prctl took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(0.5,), daemon=True, name="planshape-parent-watch").start()


class _DeferredSignals:
    """SIGINT and SIGTERM recorded while a map waits, then handed to the previous handlers at a safe point.

    A KeyboardInterrupt raised at an arbitrary bytecode can land inside concurrent.futures' (or Ray's)
    own locking and leave a lock held, and the process then hangs at exit joining the pool's manager
    thread. So while tasks run, the handlers only record the signal; :meth:`check` (called between
    waits, at most ``_POLL_SECONDS`` apart) restores the previous handlers and delivers the signal to
    them, which raise KeyboardInterrupt (or the runner's RunInterrupted) there. Only in the main
    thread, where Python runs signal handlers.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self._previous: dict[int, Any] = {}
        self._pending: list[int] = []

    def __enter__(self) -> _DeferredSignals:
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                self._previous[sig] = signal.signal(sig, self._record)
        return self

    def _record(self, signum: int, frame: Any) -> None:
        self._pending.append(signum)

    def _restore(self) -> None:
        previous, self._previous = self._previous, {}
        for sig, handler in previous.items():
            signal.signal(sig, handler)

    def check(self) -> None:
        """Deliver a recorded signal to its previous handler (which normally raises)."""
        if self._pending:
            self._deliver()

    def _deliver(self) -> None:
        signum = self._pending.pop(0)
        handlers = dict(self._previous)
        self._restore()
        handler = handlers.get(signum, signal.SIG_DFL)
        if callable(handler):
            handler(signum, None)
        elif handler == signal.SIG_DFL:
            signal.raise_signal(signum)
        # SIG_IGN: the signal was to be ignored; carry on without deferral.

    def __exit__(self, exc_type: Any, *exc: object) -> None:
        if self._pending and self._previous and exc_type is None:
            self._deliver()  # a signal that came with the last result is not lost
        self._restore()


def _abort_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel pending tasks and stop the workers now (running tasks are lost)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.terminate()
    deadline = time.monotonic() + 2.0
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.join(max(0.0, deadline - time.monotonic()))
            if proc.is_alive():
                proc.kill()
                proc.join(1.0)


class LocalExecutor(Executor):
    """Tasks in a pool of processes on this machine, or in this process when ``workers`` is 1.

    The pool is made for each :meth:`map_unordered` call with at most as many processes as there
    are tasks, and its workers die with this process (:func:`worker_init`). Shared objects are
    sent with each task (a pool has no object store); in this process they are not copied.

    Args:
        workers: processes (default: the CPUs available); capped at the CPUs available.

    Raises:
        ConfigurationError: ``workers`` is not a positive integer.
    """

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise ConfigurationError(f"workers must be a positive integer, got {workers!r}")
        self._workers = min(workers or available_cpus(), available_cpus())
        self._pool: ProcessPoolExecutor | None = None
        self._last = 1

    @property
    def workers(self) -> int:
        """Processes a map may use (at most; see :attr:`used` for what the last one used)."""
        return self._workers

    @property
    def used(self) -> int:
        """Processes the last :meth:`map_unordered` call used (1: this process)."""
        return self._last

    def map_unordered(self, fn: Callable[..., Any], items: Iterable[Sequence[Any]]) -> Iterator[tuple[int, Any]]:
        """See :meth:`Executor.map_unordered`."""
        items = list(items)
        n = max(1, min(self._workers, len(items)))
        self._last = n
        if n == 1:
            for i, args in enumerate(items):
                try:
                    result = _call_local(fn, args)
                except Exception as exc:  # noqa: BLE001 - reported to the caller with the task's index
                    result = exc
                yield i, result
            return
        signals = _DeferredSignals()
        self._pool = ProcessPoolExecutor(max_workers=n, initializer=worker_init, initargs=(os.getpid(),))
        try:
            with signals:
                index: dict[Future, int] = {self._pool.submit(_call_local, fn, args): i
                                            for i, args in enumerate(items)}
                pending = set(index)
                while pending:
                    signals.check()
                    done, pending = wait(pending, timeout=_POLL_SECONDS, return_when=FIRST_COMPLETED)
                    for f in done:
                        exc = f.exception()
                        yield index[f], exc if exc is not None else f.result()
                        signals.check()
        except BaseException:
            self.abort()
            raise
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True)

    def abort(self) -> None:
        """See :meth:`Executor.abort`."""
        pool, self._pool = self._pool, None
        if pool is not None:
            _abort_pool(pool)

    def close(self) -> None:
        """See :meth:`Executor.close`."""
        self.abort()


# --------------------------------------------------------------------------------------------
# Ray
# --------------------------------------------------------------------------------------------

_ADDRESS = re.compile(r"^(auto|ray://[^\s:]+:\d+|[^\s:/]+:\d+)$")


def check_address(address: str) -> str:
    """``address`` if it is ``auto``, ``HOST:PORT`` or ``ray://HOST:PORT``.

    Raises:
        ConfigurationError: it is none of these.
    """
    if not isinstance(address, str) or not _ADDRESS.match(address):
        raise ConfigurationError(
            f"a Ray address must be 'auto', HOST:PORT or ray://HOST:PORT (as `ray start --head` prints), "
            f"got {address!r}"
        )
    return address


#: Seconds to wait for a cluster's port to accept a connection before joining it.
CONNECT_TIMEOUT = 5.0


def _check_reachable(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    # ray.init retries an unreachable cluster for minutes; a plain TCP connect says so in seconds.
    if address == "auto":
        return
    host, port = address.removeprefix("ray://").rsplit(":", 1)
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            pass
    except OSError as exc:
        raise ExecutorError(
            f"cannot reach the Ray cluster at {address!r}: {exc.strerror or exc}; start it there with "
            "`ray start --head`, check --address (HOST:PORT as `ray start` prints it), or use --executor local"
        ) from None


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise MissingDependencyError(
            'the ray executor needs Ray, which is not installed; install it with pip install "planshape[ray]"'
        ) from None
    return ray


def _call_ray(fn: Callable[..., Any], *args: Any) -> Any:
    # Ray resolves object references passed as top-level arguments, so `args` hold the shared
    # objects themselves here (read from the node's object store, not sent with each task).
    return fn(*args)


class RayExecutor(Executor):
    """Tasks on a Ray cluster: one started on this machine, or one already running.

    A task whose worker process dies is retried (:data:`RAY_MAX_RETRIES`); a task that raises is
    not. :meth:`share` puts an object into Ray's object store once (``ray.put``).

    Args:
        address: ``None`` starts Ray on this machine for the executor's lifetime; ``"auto"`` joins
            the cluster this machine is part of (``ray start`` ran here); ``HOST:PORT`` (or
            ``ray://HOST:PORT`` for Ray Client) joins that cluster. The cluster's nodes must have
            planshape installed (the same version) for the tasks to import it.
        num_cpus: CPUs of a Ray started here (default: the CPUs available); not allowed with
            ``address`` (a cluster has its own).
        max_retries: retries of a task whose worker died.

    Raises:
        MissingDependencyError: Ray is not installed.
        ConfigurationError: a bad address, or ``num_cpus`` with an address.
        ExecutorError: the cluster cannot be reached (its port does not answer in
            :data:`CONNECT_TIMEOUT` seconds, or Ray cannot join it).
    """

    name = "ray"

    def __init__(self, address: str | None = None, num_cpus: int | None = None,
                 max_retries: int = RAY_MAX_RETRIES) -> None:
        if address is not None:
            check_address(address)
            if num_cpus is not None:
                raise ConfigurationError(
                    f"num_cpus={num_cpus!r} applies to a Ray started here, not to the cluster at {address!r} "
                    "(its CPUs are set by `ray start --num-cpus`); leave it out"
                )
        if num_cpus is not None and (isinstance(num_cpus, bool) or not isinstance(num_cpus, int) or num_cpus < 1):
            raise ConfigurationError(f"num_cpus must be a positive integer, got {num_cpus!r}")
        ray = _import_ray()
        self._ray = ray
        self.address = address
        self._started = False
        self._pending: list[Any] = []
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {
                "include_dashboard": False,
                # Workers' output would break the driver's progress bar; task errors come back as exceptions.
                "log_to_driver": False,
                "logging_level": logging.WARNING,
            }
            if address is not None:
                _check_reachable(address)
            else:
                # Ray would otherwise ask, and report usage, on a machine that only runs a local pool.
                os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
                kwargs["num_cpus"] = num_cpus or available_cpus()
            try:
                ray.init(address=address, **kwargs)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                where = "start Ray here" if address is None else f"join the Ray cluster at {address!r}"
                raise ExecutorError(
                    f"cannot {where}: {' '.join(str(exc).split())[:300]}; check that `ray start --head` runs there "
                    "and that this machine reaches its port, or use --executor local"
                ) from None
            self._started = True
        self._remote = ray.remote(max_retries=int(max_retries), num_cpus=1)(_call_ray)
        self._local = int(num_cpus or available_cpus()) if address is None and self._started else 1

    @property
    def workers(self) -> int:
        """The cluster's CPUs (tasks take one each)."""
        return max(1, int(self._ray.cluster_resources().get("CPU", 1)))

    @property
    def local_workers(self) -> int:
        """CPUs of a Ray started here; 1 on a cluster joined (only results come back here)."""
        return self._local

    def share(self, obj: Any) -> Any:
        """``ray.put(obj)``: stored once, read by each task from its node's object store."""
        return self._ray.put(obj)

    def map_unordered(self, fn: Callable[..., Any], items: Iterable[Sequence[Any]]) -> Iterator[tuple[int, Any]]:
        """See :meth:`Executor.map_unordered`."""
        ray = self._ray
        # All at once: Ray queues them in this order and the driver only waits for results.
        index = {self._remote.remote(fn, *args): i for i, args in enumerate(items)}
        self._pending = list(index)
        try:
            while self._pending:
                ready, self._pending = ray.wait(self._pending, num_returns=1, timeout=_RAY_WAIT_SECONDS)
                if not ready:
                    continue
                if self._pending:  # whatever else is ready, in the same round trip
                    more, self._pending = ray.wait(self._pending, num_returns=len(self._pending), timeout=0)
                    ready += more
                for ref in ready:
                    try:
                        result = ray.get(ref)
                    except ray.exceptions.RayTaskError as exc:
                        # The task's own exception, as the local executor reports it.
                        cause = getattr(exc, "cause", None)
                        result = cause if isinstance(cause, BaseException) else exc
                    except ray.exceptions.RayError as exc:  # worker died more than max_retries times, ...
                        result = exc
                    yield index[ref], result
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """Cancel the pending tasks (``ray.cancel(force=True)`` kills the workers running them)."""
        pending, self._pending = self._pending, []
        for ref in pending:
            with contextlib.suppress(Exception):
                self._ray.cancel(ref, force=True)

    def close(self) -> None:
        """Abort what is pending and ``ray.shutdown()`` if this executor started or joined Ray."""
        self.abort()
        if self._started:
            self._started = False
            with contextlib.suppress(Exception):
                self._ray.shutdown()


__all__ = [
    "RAY_MAX_RETRIES",
    "Executor",
    "LocalExecutor",
    "RayExecutor",
    "Shared",
    "available_cpus",
    "check_address",
    "parent_gone",
    "worker_init",
]
