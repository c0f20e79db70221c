"""The local executor delivers Ctrl-C and SIGTERM between waits, and an interrupted map never hangs the exit."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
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


_INTERRUPTED_WHILE_SENDING = """
import os, signal, sys, threading
from planshape.experiments.executors import LocalExecutor

def result(i):
    # 50 MB takes long enough to send back that a worker is still sending when the interrupt comes.
    return 0 if i == 0 else b"x" * 50_000_000

if __name__ == "__main__":
    ex = LocalExecutor(2)
    try:
        for i, r in ex.map_unordered(result, [(i,) for i in range(6)]):
            if i == 0:
                threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
    except KeyboardInterrupt:
        print("interrupted", flush=True)
    ex.close()
"""


def test_an_interrupt_while_a_worker_sends_its_result_does_not_hang_the_exit(tmp_path):
    # concurrent.futures' pool hung here at interpreter exit (joining its manager thread, which waited
    # for the rest of a message from a worker the abort had killed): `planshape reproduce` interrupted
    # then never exited (seen once in CI; 5 of 5 times with these 50 MB results).
    script = tmp_path / "interrupted.py"
    script.write_text(_INTERRUPTED_WHILE_SENDING)
    t0 = time.monotonic()
    try:
        p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail("the interrupted map did not let the process exit within 60 s")
    assert p.returncode == 0 and p.stdout.strip() == "interrupted", (p.returncode, p.stdout, p.stderr[-2000:])
    assert time.monotonic() - t0 < 30
