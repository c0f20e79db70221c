"""The MiniGrid abstractions on real DoorKey and UnlockPickup envs, driven by a scripted agent."""

from __future__ import annotations

import copy
from collections import deque

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("minigrid")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from planshape import ShapeReward  # noqa: E402
from planshape.envs.minigrid import (  # noqa: E402
    DOORKEY_PREDICATES,
    doorkey_abstraction,
    knowledge_for,
    knowledge_plan,
    make_minigrid_env,
    unlockpickup_abstraction,
)
from planshape.errors import ConfigurationError  # noqa: E402
from planshape.planning.plan import execute  # noqa: E402
from planshape.potentials import build_potential  # noqa: E402

LEFT, RIGHT, FORWARD, PICKUP, DROP, TOGGLE = 0, 1, 2, 3, 4, 5
DIRS = [(1, 0), (0, 1), (-1, 0), (0, -1)]  # MiniGrid's agent_dir 0..3


def _passable(base, cell) -> bool:
    obj = base.grid.get(*cell)
    return obj is None or obj.can_overlap()


def path_to_face(base, target) -> list[int]:
    """Turn/forward actions that bring the agent to face ``target`` (BFS over position and direction)."""
    start = (tuple(int(v) for v in base.agent_pos), int(base.agent_dir))
    prev = {start: None}
    queue = deque([start])
    while queue:
        state = queue.popleft()
        (x, y), d = state
        if (x + DIRS[d][0], y + DIRS[d][1]) == tuple(target):
            actions = []
            while prev[state] is not None:
                state, a = prev[state]
                actions.append(a)
            return actions[::-1]
        nexts = [(((x, y), (d - 1) % 4), LEFT), (((x, y), (d + 1) % 4), RIGHT)]
        fwd = (x + DIRS[d][0], y + DIRS[d][1])
        if _passable(base, fwd):
            nexts.append(((fwd, d), FORWARD))
        for s, a in nexts:
            if s not in prev:
                prev[s] = (state, a)
                queue.append(s)
    raise AssertionError(f"no path to face {target}")


def find(base, kind):
    for i, obj in enumerate(base.grid.grid):
        if obj is not None and obj.type == kind:
            return (i % base.grid.width, i // base.grid.width)
    raise AssertionError(f"no {kind}")


def shaped(env_id: str, potential: str = "plan", **kw) -> gym.Env:
    return make_minigrid_env(env_id, potential=potential, observation="dict", **kw)


def atoms_of(info) -> frozenset[str]:
    inner = info.get("planshape", info)
    return inner["abstract_state"]


def plan_step_of(info):
    inner = info.get("planshape", info)
    return inner["plan_step"]


class Driver:
    """Steps a shaped env with scripted actions, recording the abstract states."""

    def __init__(self, env: gym.Env, seed: int) -> None:
        self.env = env
        self.base = env.unwrapped
        _, info = env.reset(seed=seed)
        self.states = [atoms_of(info)]
        self.steps = [plan_step_of(info)]
        self.rewards: list[float] = []
        self.env_rewards: list[float] = []
        self.terminated = False

    def act(self, actions) -> None:
        for a in actions:
            assert not self.terminated
            _, r, term, trunc, info = self.env.step(a)
            self.terminated = term
            self.rewards.append(float(r))
            self.env_rewards.append(float(info.get("planshape", info)["env_reward"]))
            z = atoms_of(info)
            if z != self.states[-1]:
                self.states.append(z)
                self.steps.append(plan_step_of(info))

    def face(self, target) -> None:
        self.act(path_to_face(self.base, target))


def solve_doorkey(driver: Driver) -> None:
    base = driver.base
    key, door, goal = find(base, "key"), find(base, "door"), find(base, "goal")
    driver.face(key)
    driver.act([PICKUP])
    driver.face(door)
    driver.act([TOGGLE])
    driver.face(goal)
    driver.act([FORWARD])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_doorkey_atoms_follow_the_scripted_agent(seed):
    driver = Driver(shaped("MiniGrid-DoorKey-8x8-v0"), seed)
    assert driver.states[0] == {"agent-in(keyroom)", "key-in(keyroom)"}
    solve_doorkey(driver)
    assert driver.terminated and driver.rewards[-1] > 0
    seen = driver.states
    # Picking up the key and opening the door each change the atoms, in that order.
    i_key = next(i for i, z in enumerate(seen) if "has-key()" in z)
    i_door = next(i for i, z in enumerate(seen) if "door-open()" in z)
    assert "facing-key()" in seen[i_key - 1] and "key-in(keyroom)" not in seen[i_key]
    assert "facing-door()" in seen[i_door - 1] and "has-key()" in seen[i_door - 1]
    assert i_key < i_door
    assert "agent-in(goalroom)" in seen[-1] and "at-goal()" in seen[-1]
    # The scripted run visits every state of the plan, in the plan's order.
    task, plan = knowledge_plan("doorkey")
    assert [s for s in driver.steps if s >= 0] == list(range(plan.length + 1))


@pytest.mark.parametrize("name", ["doorkey", "unlockpickup"])
def test_plans_replay_to_the_goal(name):
    task, plan = knowledge_plan(name)
    states = execute(task, [task.action(a) for a in plan.actions])
    assert task.is_goal(states[-1])
    assert tuple(task.abstract(s) for s in states) == tuple(plan.states)
    assert plan.length == {"doorkey": 6, "unlockpickup": 8}[name]


def test_unlockpickup_atoms_and_plan():
    env = shaped("MiniGrid-UnlockPickup-v0")
    driver = Driver(env, 3)
    base = driver.base
    driver.face(find(base, "key"))
    driver.act([PICKUP])
    assert "has-key()" in driver.states[-1] and "hand-empty()" not in driver.states[-1]
    driver.face(find(base, "door"))
    driver.act([TOGGLE])
    assert "door-open()" in driver.states[-1]
    door = find(base, "door")
    driver.act(path_to_face(base, door) + [FORWARD, FORWARD])  # through the doorway
    assert "agent-in(boxroom)" in driver.states[-1]
    # Drop the key in front (the cell there is free right after the doorway) ...
    driver.act([DROP])
    assert {"key-in(boxroom)", "hand-empty()", "facing-key()"} <= driver.states[-1]
    driver.face(tuple(int(v) for v in base.obj.cur_pos))
    driver.act([PICKUP])
    assert driver.terminated and driver.rewards[-1] > 0
    assert "has-box()" in driver.states[-1]
    task, plan = knowledge_plan("unlockpickup")
    assert plan.length == 8
    assert [s for s in driver.steps if s >= 0] == list(range(plan.length + 1))


def test_shaping_telescopes_to_minus_phi0():
    # With Φ(terminal) = 0 the discounted shaping of an episode sums to -Φ(s0) = 0.
    env = shaped("MiniGrid-DoorKey-8x8-v0", gamma=0.9)
    driver = Driver(env, 5)
    solve_doorkey(driver)
    shaping = np.asarray(driver.rewards) - np.asarray(driver.env_rewards)
    assert np.any(shaping > 0)
    assert abs(sum(0.9**t * f for t, f in enumerate(shaping))) < 1e-9


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")
def test_check_env_on_the_shaped_env():
    env = shaped("MiniGrid-DoorKey-5x5-v0")
    check_env(env, skip_render_check=True)
    # ImgObsWrapper cannot be re-made from its spec, which check_env tries; the image is checked directly.
    img = make_minigrid_env("MiniGrid-DoorKey-5x5-v0", observation="image")
    obs, _ = img.reset(seed=0)
    assert obs.shape == (7, 7, 3) and img.observation_space.contains(obs)


def test_copies_read_their_own_env():
    env = shaped("MiniGrid-DoorKey-5x5-v0")
    env.reset(seed=0)
    twin = copy.deepcopy(env)
    d = Driver(twin, 0)
    d.face(find(d.base, "key"))
    d.act([PICKUP])
    assert "has-key()" in d.states[-1]
    # The original's env was not touched by the copy's steps.
    _, _, _, _, info = env.step(LEFT)
    assert "has-key()" not in atoms_of(info)


def test_unshaped_env_and_errors():
    env = make_minigrid_env("MiniGrid-DoorKey-5x5-v0", potential=None, observation="dict")
    assert not isinstance(env, ShapeReward)
    with pytest.raises(ConfigurationError, match="MiniGrid-Empty-5x5-v0"):
        knowledge_for("MiniGrid-Empty-5x5-v0")
    with pytest.raises(ConfigurationError, match="'pixels'"):
        make_minigrid_env("MiniGrid-DoorKey-5x5-v0", observation="pixels")
    # The doorkey abstraction on an env without a door says which objects are missing.
    import minigrid  # noqa: F401

    empty = gym.make("MiniGrid-Empty-5x5-v0")
    empty.reset(seed=0)
    with pytest.raises(ConfigurationError, match="no door, key"):
        doorkey_abstraction()(None, {}, empty.unwrapped)
    assert sorted(doorkey_abstraction().predicates) == sorted(DOORKEY_PREDICATES)
    assert "box-in" in unlockpickup_abstraction().predicates


def test_potential_values_rise_along_the_plan():
    task, plan = knowledge_plan("doorkey")
    pot = build_potential("plan", task, plan, scale="auto", max_return=1.0, predicates=DOORKEY_PREDICATES)
    values = [pot(z) for z in plan.states]
    assert np.allclose(values, np.arange(7) / 6)
