"""A forked planner child (pyperplan, which ignores UP's timeout) dies with its parent."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from paths import FLAGS_DOMAIN
from planshape.envs.generate import generate_flags_problem

psutil = pytest.importorskip("psutil")

# The corpus tasks are solved by pyperplan in about a second; a 300-area, 150-flag problem is
# not solved in 60 s, so the child is still searching when its parent is killed.
DOMAIN = FLAGS_DOMAIN

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")


def _wait_for(predicate, seconds: float):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    return predicate()


def _alive(proc) -> bool:
    try:
        return proc.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_child_dies_when_the_parent_is_killed(sig, tmp_path):
    PROBLEM = tmp_path / "big.pddl"
    PROBLEM.write_text(generate_flags_problem(300, 150, 0))
    code = (
        "import sys\n"
        "from planshape import load_task, solve\n"
        f"task = load_task({str(DOMAIN)!r}, {str(PROBLEM)!r})\n"
        "print('solving', flush=True)\n"
        "solve(task, 'pyperplan', timeout=60)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert parent.stdout.readline().strip() == "solving"
        me = psutil.Process(parent.pid)
        children = _wait_for(lambda: [c for c in me.children() if _alive(c)], 30)
        assert children, "the forked pyperplan child never appeared"
        child = children[0]
        os.kill(parent.pid, sig)
        parent.wait(timeout=30)
        _wait_for(lambda: not _alive(child), 10)
        assert not _alive(child), f"the planner child {child.pid} outlived its parent"
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
