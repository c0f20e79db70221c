import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import planshape.envs  # noqa: F401  (registers the ids)
from planshape.abstraction import Abstraction
from planshape.envs import ACTION_NAMES, MAX_EPISODE_STEPS, PAIRS
from planshape.envs.flag_maze import FlagMazeEnv, flag_maze_abstraction
from planshape.errors import ConfigurationError

ENV_IDS = sorted({p.env_id for p in PAIRS.values()})


def act(name):
    return ACTION_NAMES.index(name)


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_checker(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    check_env(env, skip_render_check=True)
    assert env.spec.max_episode_steps == MAX_EPISODE_STEPS


@pytest.mark.parametrize("render_mode", ["ansi", "rgb_array"])
def test_env_checker_with_render(render_mode):
    check_env(gym.make("planshape/FlagMaze-v0", render_mode=render_mode).unwrapped)


def test_registration_is_idempotent():
    planshape.envs.register_envs()
    planshape.envs.register_envs()
    assert all(pid in gym.registry for pid in ENV_IDS)
    assert gym.registry["planshape/FlagMaze-v0"].entry_point == "planshape.envs.flag_maze:FlagMazeEnv"


def test_same_seed_same_trajectory():
    actions = np.random.default_rng(3).integers(0, 8, size=400)

    def run(seed):
        env = gym.make("planshape/FlagMaze-v0")
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in actions:
            obs, r, term, trunc, info = env.step(int(a))
            out.append((obs, r, term, trunc, info["position"], info["flags"]))
            if term or trunc:
                obs, _ = env.reset()
                out.append(obs)
        return out

    assert run(7) == run(7)


def test_spaces_and_encoding():
    env = FlagMazeEnv()
    assert env.observation_space.n == 234 * 64
    assert env.action_space.n == 8
    obs, info = env.reset(seed=0)
    assert obs == (5 * 18 + 4) * 64
    assert info == {"position": (5, 4), "area": "hallA", "flags": ()}
    assert env.decode(obs) == (94, 0)
    assert env.encode(94, 0b100101) == 94 * 64 + 37
    assert env.info_of(env.encode(env.map.cell(0, 5), 0b010100)) == {
        "position": (0, 5),
        "area": "roomA",
        "flags": ("flagC", "flagE"),
    }


def test_arrays_exposed_for_compiled_engine():
    env = FlagMazeEnv()
    assert env.next_cell is env.map.next_cell
    assert env.next_cell.dtype == np.int32 and env.next_cell.shape == (234, 8)
    assert env.flag_of_cell.shape == (234,) and env.area_of_cell.shape == (234,)
    assert (env.start_cell, env.goal_cell, env.n_flags) == (94, 199, 6)
    assert env.flag_names[0] == "flaga" and "halla" in env.area_names
    assert env.area_names[env.area_of_cell[env.start_cell]] == "halla"


def test_bfs_over_the_env_arrays(bfs_steps):
    env = FlagMazeEnv()
    args = (env.next_cell, env.flag_of_cell, env.start_cell, env.goal_cell, env.n_flags)
    assert bfs_steps(*args, all_flags=False) == 8
    assert bfs_steps(*args, all_flags=True) == 74


def test_bfs_over_step():
    """The same numbers from step() itself, so step and the arrays agree."""
    env = FlagMazeEnv()
    obs0, _ = env.reset(seed=0)
    seen, frontier, depth = {obs0}, [obs0], 0
    first_goal = {}  # number of flags carried in -> steps of the first such episode
    while frontier and 6 not in first_goal:
        depth += 1
        nxt = []
        for obs in frontier:
            for a in range(8):
                env.cell, env.flagmask = env.decode(obs)
                o, r, term, _, info = env.step(a)
                if term:
                    assert r == 100.0 * len(info["flags"])
                    first_goal.setdefault(len(info["flags"]), depth)
                    continue  # the episode is over
                assert r == 0.0
                if o not in seen:
                    seen.add(o)
                    nxt.append(o)
        frontier = nxt
    assert min(first_goal.values()) == first_goal[0] == 8
    assert first_goal[6] == 74


def test_flags_rewards_and_termination():
    env = FlagMazeEnv()
    env.reset(seed=0)
    # to flag D at (8,3) through the door (6,1)/(7,1)
    path = ["SW", "W", "W", "S", "SE", "E"]
    for name in path:
        obs, r, term, trunc, info = env.step(act(name))
        assert r == 0.0 and not term and not trunc
    assert info["position"] == (8, 3) and info["flags"] == ("flagD",) and info["area"] == "roomD"
    # to G at (11,1)
    for name in ["SW", "SW", "S"]:
        obs, r, term, trunc, info = env.step(act(name))
    assert info["position"] == (11, 1)
    assert term and not trunc and r == 100.0


def test_blocked_move_stays():
    env = FlagMazeEnv()
    env.reset(seed=0)
    for _ in range(5):
        env.step(act("W"))
    obs, r, term, _, info = env.step(act("W"))
    assert info["position"] == (5, 0)
    obs2, *_ = env.step(act("W"))
    assert obs2 == obs


def test_time_limit_truncates():
    env = gym.make("planshape/FlagMaze-v0", max_episode_steps=5)
    env.reset(seed=0)
    for _ in range(5):
        *_, term, trunc, _ = env.step(act("N"))
    assert trunc and not term


def test_bad_arguments():
    with pytest.raises(ConfigurationError, match="'human'"):
        FlagMazeEnv(render_mode="human")
    with pytest.raises(ConfigurationError, match="'atlantis'"):
        FlagMazeEnv(map_name="atlantis")
    with pytest.raises(ConfigurationError, match="42"):
        FlagMazeEnv(map_name=42)
    env = FlagMazeEnv()
    env.reset(seed=0)
    with pytest.raises(ConfigurationError, match="8"):
        env.step(8)
    with pytest.raises(ConfigurationError, match="-1"):
        env.step(-1)


def test_render_ansi_shows_agent():
    env = FlagMazeEnv(render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    lines = text.splitlines()
    assert lines[1 + 2 * 5 + 1][4 + 2 * 4] == "@"
    assert "S" not in text
    for name in ["N", "N", "N", "N", "NE", "N"]:  # towards flag A at (0,5)
        env.step(act(name))
    text = env.render()
    row0 = text.splitlines()[2]
    assert row0[4 + 2 * 5] == "@"
    assert "S" in text and "A" not in row0
    env.step(act("W"))
    assert env.render().splitlines()[2][4 + 2 * 5] == "a"  # taken flags are lower case


def test_render_rgb_shows_agent():
    env = FlagMazeEnv(render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    s = img.shape[0] // 13
    red = (img[..., 0] > 200) & (img[..., 1] < 60) & (img[..., 2] < 60)
    ys, xs = np.nonzero(red)
    assert (ys.mean() // s, xs.mean() // s) == (5, 4)
    env.step(act("E"))
    ys, xs = np.nonzero((env.render()[..., 0] > 200) & (env.render()[..., 1] < 60))
    assert (ys.mean() // s, xs.mean() // s) == (5, 5)
    assert FlagMazeEnv().render() is None


def test_abstraction():
    assert isinstance(flag_maze_abstraction, Abstraction)
    assert flag_maze_abstraction.predicates == frozenset({"robot-in", "taken"})
    env = FlagMazeEnv()
    obs, info = env.reset(seed=0)
    assert flag_maze_abstraction(obs, info) == frozenset({"robot-in(halla)"})
    atoms = flag_maze_abstraction(0, {"area": "roomB", "flags": ("flagE", "flagF")})
    assert atoms == frozenset({"robot-in(roomb)", "taken(flage)", "taken(flagf)"})


@pytest.mark.parametrize(("map_name", "direct", "all_flags"), [("plan-too-long", 8, 58), ("merged-hall", 8, 73)])
def test_bfs_variants(bfs_steps, map_name, direct, all_flags):
    env = FlagMazeEnv(map_name=map_name)
    args = (env.next_cell, env.flag_of_cell, env.start_cell, env.goal_cell, env.n_flags)
    assert bfs_steps(*args, all_flags=False) == direct
    assert bfs_steps(*args, all_flags=True) == all_flags


def test_make_with_custom_map(tmp_path):
    from planshape.resources import domains_path

    path = tmp_path / "mine.map"
    path.write_text(domains_path("flag_maze/correct.map").read_text().replace("start 5,4", "start 5,3"))
    env = gym.make("planshape/FlagMaze-v0", map_name=str(path))
    _, info = env.reset(seed=0)
    assert info["position"] == (5, 3)
