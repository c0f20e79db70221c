"""observe_info on real shaped flag-maze envs: the log the knowledge revision reads from ShapeReward's info."""

from __future__ import annotations

from collections import deque

import gymnasium as gym
import numpy as np

import planshape
from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape.envs import flag_maze_abstraction
from planshape.planning.revision import TransitionLog, explain, observe_info, revise


def _shaped(env_id, max_steps=100):
    return planshape.shape_env(gym.make(env_id, max_episode_steps=max_steps), FLAGS_DOMAIN, FLAGS_PROBLEM,
                               abstraction=flag_maze_abstraction, gamma=0.99, plan_file=FIG5)


def test_random_steps_feed_the_log_and_are_explained_by_correct_knowledge():
    env = _shaped("planshape/FlagMaze-v0", max_steps=100)
    task = planshape.load_task(FLAGS_DOMAIN, FLAGS_PROBLEM)
    log = TransitionLog(flag_maze_abstraction.predicates)
    rng = np.random.default_rng(0)
    episode, steps = 0, 400
    _, prev = env.reset(seed=0)
    assert not observe_info(log, episode, None, prev)  # nothing before a reset
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(int(rng.integers(env.action_space.n)))
        assert observe_info(log, episode, prev, info)
        prev = info
        if terminated or truncated:
            episode += 1
            _, prev = env.reset()
    assert len(log) == steps and log.episodes[0] == 0 and log.last_episode <= episode
    changes = log.transitions()
    assert changes  # the agent left hallA at least once
    for (z, z_next), _ in changes.items():
        exps = explain(task, z, z_next, predicates=log.predicates)
        assert exps and all(e.known for e in exps), (z, z_next)
    assert not observe_info(log, 0, {"other": 1}, prev)  # an info without planshape facts is skipped


def _walk_to(env, target_cells, blocked=()):
    """A shortest action sequence from the start cell to one of ``target_cells`` in the maze (its real moves).

    Moves from a cell of ``blocked[0]`` to a cell of ``blocked[1]`` are not taken.
    """
    base = env.unwrapped
    start = int(base.start_cell)
    parents = {start: None}
    queue = deque([start])
    while queue:
        cell = queue.popleft()
        if cell in target_cells:
            path = []
            while parents[cell] is not None:
                cell, action = parents[cell]
                path.append(action)
            return path[::-1], cell
        for action, nxt in enumerate(base.next_cell[cell].tolist()):
            if blocked and cell in blocked[0] and nxt in blocked[1]:
                continue
            if nxt not in parents:
                parents[nxt] = (cell, action)
                queue.append(nxt)
    raise AssertionError("no route")


def _area_cells(base, name):
    area = [a.lower() for a in base.area_names].index(name)
    return {c for c in range(base.n_cells) if int(base.area_of_cell[c]) == area}


def test_plan_too_long_world_reveals_the_door_through_the_shaped_env():
    env = _shaped("planshape/FlagMaze-PlanTooLong-v0", max_steps=10_000)
    base = env.unwrapped
    room_e, room_b = _area_cells(base, "roome"), _area_cells(base, "roomb")
    # A cell of roomE with a move into roomB: the door the knowledge lacks.
    doors = {(c, a) for c in room_e for a, n in enumerate(base.next_cell[c].tolist()) if n in room_b}
    assert doors
    # Through roomC, not through the door itself (that would reveal its other direction too).
    path, _ = _walk_to(env, {c for c, _ in doors}, blocked=(room_b, room_e))
    task = planshape.load_task(FLAGS_DOMAIN, FLAGS_PROBLEM)
    log = TransitionLog(flag_maze_abstraction.predicates)
    _, prev = env.reset(seed=0)
    for action in path:
        _, _, _, _, info = env.step(action)
        observe_info(log, 0, prev, info)
        prev = info
    cell = int(base.cell)
    action = next(a for c, a in sorted(doors) if c == cell)
    _, _, _, _, info = env.step(action)
    observe_info(log, 0, prev, info)
    assert "robot-in(roomb)" in info["planshape"]["abstract_state"]
    plan = planshape.solve(task, "bfs")
    event = revise(task, log, plan, episode=0, predicates=log.predicates)
    assert event is not None and event.added == {"next-to(roome,roomb)"} and not event.removed
    assert len(event.plan) < len(plan)
