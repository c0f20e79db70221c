"""docs/tutorial.md runs as written: its files, copied into an empty folder, train and plot (short budget)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"
FILE_BLOCK = re.compile(r"<!-- file: (\S+) -->\n```\w+\n(.*?)```", flags=re.S)


def tutorial_files() -> dict[str, str]:
    return dict(FILE_BLOCK.findall((DOCS / "tutorial.md").read_text(encoding="utf-8")))


def write_tutorial(folder: Path) -> None:
    for name, text in tutorial_files().items():
        (folder / name).write_text(text, encoding="utf-8")


def test_the_tutorial_has_its_three_files():
    assert sorted(tutorial_files()) == ["domain.pddl", "knowledge.py", "train.py"]


def test_tutorial_runs_from_an_empty_folder(tmp_path):
    write_tutorial(tmp_path)
    env = dict(os.environ, TUTORIAL_EPISODES="12", MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "train.py"], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stdout.splitlines() if "mean env return" in ln]
    assert [ln.split(":")[0] for ln in lines] == ["none", "plan"]
    assert (tmp_path / "learning-curve.png").stat().st_size > 1000
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith("__")) == [
        "domain.pddl", "knowledge.py", "learning-curve.png", "train.py"]


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_tutorial_knowledge_matches_taxi(tmp_path, monkeypatch):
    import gymnasium as gym

    from planshape import load_task, shape_env, solve
    from planshape.agents import Sarsa, train
    from planshape.planning.plan import execute

    write_tutorial(tmp_path)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    import knowledge

    base = gym.make("Taxi-v4").unwrapped
    for obs in range(500):
        assert knowledge.decode(obs) == tuple(base.decode(obs))
    # The roads are gymnasium's: every road is a move the env makes, and no other move is.
    roads = set(knowledge.roads())
    for r in range(5):
        for c in range(5):
            for action, (dr, dc) in ((0, (1, 0)), (1, (-1, 0)), (2, (0, 1)), (3, (0, -1))):
                state = base.encode(r, c, 0, 1)
                nr, nc, _, _ = base.decode(base.P[state][action][0][1])
                moved = (nr, nc) != (r, c)
                assert moved == ((knowledge.cell(r, c), knowledge.cell(r + dr, c + dc)) in roads)
    # An episode's problem plans, and its plan replays to the goal.
    Path("p.pddl").write_text(knowledge.taxi_problem(base.encode(4, 4, 0, 3), {}))
    task = load_task("domain.pddl", "p.pddl")
    plan = solve(task, "pyperplan")
    states = execute(task, [task.action(a) for a in plan.actions])
    assert task.is_goal(states[-1]) and plan.actions[-1] == "dropoff(c43)"
    # train() records the env's own return beside the shaped one (Taxi's rewards are integers).
    env = shape_env(gym.make("Taxi-v4"), "domain.pddl", knowledge.taxi_problem, abstraction=knowledge.abstraction,
                    gamma=0.99, potential="plan", planner="bfs", reader="tarski", scale=1.0)
    res = train(env, Sarsa(500, 6, gamma=0.99, rng=0), 3, seed=0)
    assert np.array_equal(res.env_return, np.round(res.env_return))
    assert not np.array_equal(res.env_return, res.shaped_return)
