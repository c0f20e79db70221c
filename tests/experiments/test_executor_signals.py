"""The local executor delivers Ctrl-C and SIGTERM between waits, not inside concurrent.futures' locking."""

from __future__ import annotations

import os
import signal
import time

import pytest

from planshape.experiments.executors import LocalExecutor


def _nap(k: int) -> int:
    time.sleep(0.3)
    return k


def test_ctrl_c_during_a_map_is_raised_at_a_safe_point_and_the_handler_restored():
    seen = []
    with pytest.raises(KeyboardInterrupt):
        for _i, result in LocalExecutor(2).map_unordered(_nap, [(k,) for k in range(6)]):
            seen.append(result)
            if len(seen) == 1:
                os.kill(os.getpid(), signal.SIGINT)  # recorded while the consumer works, raised next
    assert 1 <= len(seen) < 6
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_signal_with_the_last_result_is_not_lost():
    seen = []
    with pytest.raises(KeyboardInterrupt):
        for _i, result in LocalExecutor(2).map_unordered(_nap, [(0,), (1,)]):
            seen.append(result)
            if len(seen) == 2:  # after the last result: delivered when the map ends
                os.kill(os.getpid(), signal.SIGINT)
    assert sorted(seen) == [0, 1]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_ignored_signal_stays_ignored():
    previous = signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        results = []
        for _i, result in LocalExecutor(2).map_unordered(_nap, [(k,) for k in range(4)]):
            results.append(result)
            os.kill(os.getpid(), signal.SIGTERM)
        assert sorted(results) == [0, 1, 2, 3]
        assert signal.getsignal(signal.SIGTERM) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGTERM, previous)
