"""The local executor's process pool: a dead worker fails its own task only, nothing is left running."""

from __future__ import annotations

import os
import signal
import threading

import psutil
import pytest

from planshape.errors import ConfigurationError, ExecutorError
from planshape.experiments.executors import LocalExecutor, RemoteTraceback


def _task(k: int) -> object:
    if k == 1:
        os.kill(os.getpid(), signal.SIGKILL)  # as the OOM killer would
    if k == 2:
        return lambda: k  # cannot be pickled back
    if k == 3:
        raise ValueError(f"bad {k}")
    return k * 10


def _own_children() -> list[psutil.Process]:
    # Only new ones count: what earlier tests started may end while these run.
    return [c for c in psutil.Process().children() if c.status() != psutil.STATUS_ZOMBIE]


def test_each_task_gets_its_own_result_or_error_and_the_others_go_on():
    before = {c.pid for c in _own_children()}
    threads = set(threading.enumerate())
    got = dict(LocalExecutor(2).map_unordered(_task, [(k,) for k in range(8)]))
    assert sorted(got) == list(range(8))
    assert [got[k] for k in (0, 4, 5, 6, 7)] == [0, 40, 50, 60, 70]
    assert isinstance(got[1], ExecutorError) and "killed by SIGKILL" in str(got[1])
    assert "run out of memory" in str(got[1])
    assert isinstance(got[2], ExecutorError) and "result could not be sent back" in str(got[2])
    assert isinstance(got[3], ValueError) and str(got[3]) == "bad 3"
    assert isinstance(got[3].__cause__, RemoteTraceback) and "raise ValueError" in str(got[3].__cause__)
    # No worker and no thread outlives the map.
    assert not {c.pid for c in _own_children()} - before
    assert not set(threading.enumerate()) - threads  # and the parent started no thread


def test_arguments_that_cannot_be_sent_fail_their_task_only():
    got = dict(LocalExecutor(2).map_unordered(pow, [(2, 3), (lambda: 0, 1), (3, 2)]))
    assert got[0] == 8 and got[2] == 9
    assert isinstance(got[1], Exception) and "pickle" in str(got[1]).lower()


def test_a_consumer_that_stops_early_stops_the_workers():
    before = {c.pid for c in _own_children()}
    results = LocalExecutor(2).map_unordered(pow, [(2, k) for k in range(50)])
    next(results)
    results.close()
    assert not {c.pid for c in _own_children()} - before


@pytest.mark.parametrize("workers", [1, 2])
def test_results_come_with_their_index(workers):
    got = dict(LocalExecutor(workers).map_unordered(pow, [(3, k) for k in range(7)]))
    assert got == {k: 3**k for k in range(7)}


_SETTING: list[str] = []


def _set(value: str) -> None:
    _SETTING.append(value)


def _setting(_k: int) -> tuple[list[str], str]:
    import multiprocessing

    return list(_SETTING), multiprocessing.get_start_method()


def _refuse(_value: str) -> None:
    raise RuntimeError("cannot set up")


def test_initializer_and_start_method_apply_in_every_worker():
    ex = LocalExecutor(2, start_method="spawn", initializer=_set, initargs=("on",))
    got = dict(ex.map_unordered(_setting, [(k,) for k in range(4)]))
    assert all(v == (["on"], "spawn") for v in got.values()), got
    assert _SETTING == []  # not in this process
    # One worker is still a worker process when it must be set up.
    assert dict(LocalExecutor(1, initializer=_set, initargs=("one",)).map_unordered(_setting, [(0,)]))[0][0] == ["one"]


def test_a_failing_initializer_fails_each_task_with_its_error():
    got = dict(LocalExecutor(2, initializer=_refuse, initargs=("x",)).map_unordered(pow, [(2, k) for k in range(3)]))
    assert all(isinstance(v, RuntimeError) and str(v) == "cannot set up" for v in got.values()), got


def test_bad_settings_are_refused_up_front():
    with pytest.raises(ConfigurationError, match="start_method must be one of .* got 'thread'"):
        LocalExecutor(2, start_method="thread")
    with pytest.raises(ConfigurationError, match="got 0"):
        LocalExecutor(0)
    assert LocalExecutor(10**4, cap=False).workers == 10**4
    assert LocalExecutor(10**4).workers == len(os.sched_getaffinity(0))
