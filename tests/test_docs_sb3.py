"""docs/sb3.md runs as written: each python block after the first, with the first (the setup), as a script.

A ```text block right after a python block is that block's output: each of its lines must be printed.
Each script runs in an empty current folder, which must stay empty (nothing is written there implicitly).
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

PAGE = Path(__file__).resolve().parent.parent / "docs" / "sb3.md"
BLOCK = re.compile(r"```(python|text)\n(.*?)```", flags=re.S)


def _examples() -> list[tuple[str, str | None]]:
    """(setup + block, expected output or None) for each python block after the first."""
    blocks = BLOCK.findall(PAGE.read_text())
    pythons = [i for i, (kind, _) in enumerate(blocks) if kind == "python"]
    setup = blocks[pythons[0]][1]
    out = []
    for i in pythons[1:]:
        expected = blocks[i + 1][1] if i + 1 < len(blocks) and blocks[i + 1][0] == "text" else None
        out.append((setup + "\n" + blocks[i][1], expected))
    return out


EXAMPLES = _examples()


def _run(script: str, tmp_path: Path) -> str:
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    path = tmp_path / "example.py"  # a file, not -c: spawn's workers import the main script
    path.write_text(script)
    # One torch thread: the short runs are many times slower with more on a loaded machine.
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, str(path)], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert sorted(p.name for p in cwd.iterdir()) == [], "the example wrote into the current folder"
    return done.stdout


def test_the_page_has_its_examples():
    assert len(EXAMPLES) == 3
    assert [e is not None for _, e in EXAMPLES] == [True, False, True]


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(EXAMPLES)))
def test_example_runs_and_prints_what_the_page_shows(tmp_path, index):
    script, expected = EXAMPLES[index]
    out = _run(script, tmp_path)
    printed = out.splitlines()
    for line in (expected or "").splitlines():
        assert line in printed, f"the page shows {line!r}; the example printed:\n{out}"
    if index == 1:  # the training run: its numbers depend on torch, their relations do not
        values = dict(line.rsplit(" ", 1) for line in printed)
        assert float(values["rollout/ep_rew_mean"]) == pytest.approx(float(values["planshape/ep_env_return_mean"]))
        assert float(values["planshape/episodes"]) == 4
        assert 0 <= float(values["planshape/ep_plan_step_max_mean"]) <= 16
