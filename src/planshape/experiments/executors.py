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
import multiprocessing
import multiprocessing.connection
import os
import re
import signal
import socket
import sys
import threading
import time
import traceback
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator, Sequence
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

    A KeyboardInterrupt raised at an arbitrary bytecode can land in the middle of reading a result
    from a worker (or inside Ray's own locking), and leave a pipe with half a message or a lock
    held. So while tasks run, the handlers only record the signal; :meth:`check` (called between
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


class RemoteTraceback(Exception):
    """The traceback of an exception a task raised in a worker process (set as that exception's ``__cause__``)."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text

    def __str__(self) -> str:
        return self.text


def _run_task(task: Any) -> tuple[bool, Any, str | None]:
    try:
        return True, _call_local(*task), None
    except BaseException as exc:  # noqa: BLE001 - a task's SystemExit is its result too
        return False, exc, traceback.format_exc()


def _serve(conn: multiprocessing.connection.Connection, parent_pid: int,
           initializer: Callable[..., Any] | None, initargs: Sequence[Any]) -> None:
    """A pool worker's loop: receive ``(fn, args)``, send back ``(ok, result or exception, traceback)``."""
    worker_init(parent_pid)
    failed: tuple[bool, Any, str | None] | None = None
    if initializer is not None:
        try:
            initializer(*initargs)
        except BaseException as exc:  # noqa: BLE001 - every task this worker gets fails with it
            failed = (False, exc, traceback.format_exc())
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):  # the parent closed its end or died
            return
        except Exception as exc:  # noqa: BLE001 - the task could not be unpickled here: its error
            reply: tuple[bool, Any, str | None] = (False, exc, traceback.format_exc())
        else:
            if task is None:
                return
            reply = failed if failed is not None else _run_task(task)
        try:
            conn.send(reply)  # pickled in full before a byte is written
        except (EOFError, OSError):
            return
        except Exception as exc:  # noqa: BLE001 - the result or exception cannot be pickled
            what = "result" if reply[0] else f"exception ({type(reply[1]).__name__}: {reply[1]})"
            conn.send((False, ExecutorError(f"the task's {what} could not be sent back from its worker "
                                            f"process: {type(exc).__name__}: {exc}"), reply[2]))


class _Worker:
    """One pool process with its own pipe, running at most one task at a time."""

    def __init__(self, context: Any, initializer: Callable[..., Any] | None, initargs: Sequence[Any]) -> None:
        self.conn, child = context.Pipe()
        # Not daemonic, as concurrent.futures' workers: a task may start processes of its own.
        self.process = context.Process(target=_serve, args=(child, os.getpid(), initializer, tuple(initargs)),
                                       name="planshape-worker")
        self.process.start()
        child.close()  # the parent's copy; without it a dead worker's pipe would never read as closed
        self.task: int | None = None

    def start(self, index: int, fn: Callable[..., Any], args: Sequence[Any]) -> BaseException | None:
        """Send task ``index``; the exception if it cannot be sent (this worker stays idle then)."""
        try:
            self.conn.send((fn, args))
        except (EOFError, OSError):
            return self.died()
        except Exception as exc:  # noqa: BLE001 - unpicklable arguments: nothing was written
            return exc
        self.task = index
        return None

    def ready(self) -> list[Any]:
        """What to wait on: the pipe (a result) and the process (its death)."""
        return [self.conn, self.process.sentinel]

    def receive(self) -> Any:
        """The running task's result, the exception it raised, or :class:`ExecutorError` if the worker died."""
        self.task = None
        try:
            ok, value, tb = self.conn.recv()
        except (EOFError, OSError):
            return self.died()
        except Exception as exc:  # noqa: BLE001 - read in full, but cannot be unpickled here
            return ExecutorError(f"a task's result could not be read from its worker process: "
                                 f"{type(exc).__name__}: {exc}")
        if not ok and tb is not None and isinstance(value, BaseException):
            value.__cause__ = RemoteTraceback(tb)
        return value

    def died(self) -> ExecutorError:
        self.process.join(1.0)
        code = self.process.exitcode
        how = (f"was killed by {signal.Signals(-code).name}" if code is not None and code < 0
               and -code in signal.valid_signals() else f"exited with code {code}")
        hint = " (the system may have run out of memory)" if code == -signal.SIGKILL else ""
        self.task = None
        return ExecutorError(f"the worker process (pid {self.process.pid}) running this task {how}{hint}")

    def alive(self) -> bool:
        return self.process.is_alive()


def _stop_workers(workers: list[_Worker], grace: float) -> None:
    """Ask idle workers to exit, give them ``grace`` seconds, then terminate (and kill) what is left."""
    for w in workers:
        if w.task is None:
            with contextlib.suppress(Exception):
                w.conn.send(None)
    deadline = time.monotonic() + grace
    for w in workers:
        w.process.join(max(0.0, deadline - time.monotonic()))
    for w in workers:
        if w.process.is_alive():
            w.process.terminate()
    deadline = time.monotonic() + 2.0
    for w in workers:
        w.process.join(max(0.0, deadline - time.monotonic()))
        if w.process.is_alive():
            w.process.kill()
            w.process.join(1.0)
        w.conn.close()


class LocalExecutor(Executor):
    """Tasks in a pool of processes on this machine, or in this process when ``workers`` is 1.

    The pool is made for each :meth:`map_unordered` call with at most as many processes as there
    are tasks, and its workers die with this process (:func:`worker_init`). Each worker has its own
    pipe and runs one task at a time, and the parent has no threads: so an interrupt, which kills
    the workers, can leave nothing waiting (concurrent.futures' pool could hang this process's exit
    when a worker was killed while it sent a result). A worker that dies makes its task fail with
    :class:`~planshape.errors.ExecutorError`; a new worker takes its place. Shared objects are sent
    with each task (a pool has no object store); in this process they are not copied.

    Args:
        workers: processes (default: the CPUs available); capped at the CPUs available unless
            ``cap`` is false (tasks that mostly wait, e.g. on a planner's own process).
        start_method: how workers start (``"fork"``, ``"spawn"``, ``"forkserver"``; default the
            platform's): ``"spawn"`` for tasks that fork children of their own, which must not
            inherit this process's threads.
        initializer: called with ``initargs`` in each worker before its first task.
        initargs: its arguments.
        cap: cap ``workers`` at the CPUs available.

    With one worker (or one task), tasks run in this process, unless ``start_method`` or
    ``initializer`` asks for a process of their own.

    Raises:
        ConfigurationError: ``workers`` is not a positive integer, or ``start_method`` is not one
            this platform has.
    """

    name = "local"

    def __init__(self, workers: int | None = None, *, start_method: str | None = None,
                 initializer: Callable[..., Any] | None = None, initargs: Sequence[Any] = (),
                 cap: bool = True) -> None:
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise ConfigurationError(f"workers must be a positive integer, got {workers!r}")
        methods = multiprocessing.get_all_start_methods()
        if start_method is not None and start_method not in methods:
            raise ConfigurationError(f"start_method must be one of {methods} here, got {start_method!r}")
        self._workers = workers or available_cpus()
        if cap:
            self._workers = min(self._workers, available_cpus())
        self._start_method = start_method
        self._initializer = initializer
        self._initargs = tuple(initargs)
        self._pool: list[_Worker] = []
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
        if n == 1 and self._start_method is None and self._initializer is None:
            for i, args in enumerate(items):
                try:
                    result = _call_local(fn, args)
                except Exception as exc:  # noqa: BLE001 - reported to the caller with the task's index
                    result = exc
                yield i, result
            return
        signals = _DeferredSignals()
        try:
            self._pool = []
            for _ in range(n):  # one at a time, so that abort() stops those started if one cannot start
                self._pool.append(self._new_worker())
            with signals:
                queue = iter(enumerate(items))
                idle = list(self._pool)
                while True:
                    while idle:  # the next tasks, in order, to the idle workers
                        nxt = next(queue, None)
                        if nxt is None:
                            break
                        worker = idle.pop()
                        failed = worker.start(nxt[0], fn, nxt[1])
                        if failed is not None:
                            idle.append(self._usable(worker))
                            yield nxt[0], failed
                            signals.check()
                    busy = [w for w in self._pool if w.task is not None]
                    if not busy:
                        break
                    signals.check()
                    ready = set(multiprocessing.connection.wait([r for w in busy for r in w.ready()],
                                                                timeout=_POLL_SECONDS))
                    for worker in busy:
                        if worker.conn in ready or worker.process.sentinel in ready:
                            index = worker.task
                            # A dead worker's pipe reads as closed (after any result it sent first).
                            result = worker.receive()
                            idle.append(self._usable(worker))
                            yield index, result
                            signals.check()
        except BaseException:
            self.abort()
            raise
        pool, self._pool = self._pool, []
        _stop_workers(pool, grace=5.0)

    def _new_worker(self) -> _Worker:
        return _Worker(multiprocessing.get_context(self._start_method), self._initializer, self._initargs)

    def _usable(self, worker: _Worker) -> _Worker:
        """``worker``, or a new worker in its place in the pool if it died."""
        if worker.alive():
            return worker
        _stop_workers([worker], grace=0.0)
        new = self._new_worker()
        self._pool[self._pool.index(worker)] = new
        return new

    def abort(self) -> None:
        """See :meth:`Executor.abort`."""
        pool, self._pool = self._pool, []
        _stop_workers(pool, grace=0.0)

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
