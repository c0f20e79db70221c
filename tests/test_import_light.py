"""The core install needs neither torch nor minigrid nor stable-baselines3 (they come with the envs extra)."""

import json
import subprocess
import sys
import textwrap

import pytest

HEAVY = ("torch", "minigrid", "stable_baselines3")

# Every module an ordinary user imports without asking for the envs extra: the package, its
# subpackages and the CLI. planshape.wrappers.sb3 and the MiniGrid envs import the extra when used.
CORE = ["planshape", "planshape.planning", "planshape.potentials", "planshape.wrappers", "planshape.envs",
        "planshape.agents", "planshape.experiments", "planshape.cli.main"]


def _loaded_after(code: str) -> list[str]:
    script = code + textwrap.dedent(f"""
        import json, sys
        print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] in {HEAVY!r})))
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    out = done.stdout
    return json.loads(out.strip().splitlines()[-1])


def test_import_planshape_loads_no_heavy_dependency():
    assert _loaded_after("import " + ", ".join(CORE)) == []


def test_make_and_shape_a_flag_maze_without_them():
    code = textwrap.dedent("""
        import gymnasium as gym
        import planshape
        from planshape.envs import flag_maze_abstraction
        from planshape.resources import pddl_path
        env = planshape.shape_env(gym.make("planshape/FlagMaze-v0"), pddl_path("flags/domain.pddl"),
                                  pddl_path("flags/problem.pddl"), abstraction=flag_maze_abstraction,
                                  gamma=0.99, planner="bfs")
        env.reset(seed=0)
        env.step(0)
    """)
    assert _loaded_after(code) == []


def test_the_check_sees_a_heavy_import():
    # The check itself can fail: importing the SB3 callback does load stable_baselines3 (and torch).
    pytest.importorskip("stable_baselines3")
    loaded = _loaded_after("import planshape.wrappers.sb3")
    assert "stable_baselines3" in loaded and "torch" in loaded
