"""Knowledge revision for several envs: ``prepare_shaping(...).wrap(env, revise=...)``, alone and in vector envs.

Real envs and real PDDL: the flag maze's "plan-too-long" pair (the knowledge lacks the door roomE-roomB)
and the corridor world of test_revise.py. One env walks through the unknown door; the others do not,
and must not revise: each env revises from its own experience.
"""

from __future__ import annotations

import json
import pickle

import gymnasium as gym
import numpy as np
import pytest

import planshape
from paths import PDDL
from planshape.envs import flag_maze_abstraction, get_pair
from planshape.errors import ConfigurationError
from planshape.planning.revision import Revision
from planshape.potentials.plan import PlanPotential
from wrappers.test_revise import CORRIDOR_DOMAIN, CORRIDOR_WRONG, LEFT, RIGHT, Cells, _run, _through_the_unknown_door
from wrappers.test_revise import cells_abstraction as _cells_abstraction

PAIR = get_pair("plan-too-long")
ADDED = ["next-to(roome,roomb)"]
#: 20 steps in c0, then the real corridor to c4: adds adj(c2,c3), removes adj(c0,c4) (with attempts=20)
CORRIDOR_WALK = [RIGHT, LEFT] + [LEFT] * 18 + [RIGHT] * 4


@pytest.fixture(scope="module")
def maze_prepared() -> planshape.PreparedShaping:
    """The plan-too-long knowledge, read and planned once (its 16-step plan)."""
    return planshape.prepare_shaping(PDDL / PAIR.domain, PDDL / PAIR.problem, abstraction=flag_maze_abstraction,
                                     gamma=0.99, planner="bfs")


@pytest.fixture(scope="module")
def door_walk(maze_prepared) -> list[int]:
    """The actions from the start, by way of roomC, through the door into roomB that the knowledge lacks."""
    return _through_the_unknown_door(maze_prepared.wrap(gym.make(PAIR.env_id)))


def _corridor_prepared(**kw) -> planshape.PreparedShaping:
    return planshape.prepare_shaping(CORRIDOR_DOMAIN, CORRIDOR_WRONG, abstraction=_cells_abstraction, gamma=0.9,
                                     planner="bfs", **kw)


def _scripted(walk: list[int], walkers: set[int], n_envs: int, seed: int = 0) -> np.ndarray:
    """Actions steps × envs: ``walk`` for the envs in ``walkers``, random moves for the others."""
    actions = np.random.default_rng(seed).integers(4, size=(len(walk), n_envs))
    for i in walkers:
        actions[:, i] = walk
    return actions


# ----------------------------------------------------------------------------- single envs


def test_each_wrapped_env_revises_from_its_own_experience(maze_prepared, door_walk):
    walker = maze_prepared.wrap(gym.make(PAIR.env_id), revise=True)
    other = maze_prepared.wrap(gym.make(PAIR.env_id), revise=True)
    plain = maze_prepared.wrap(gym.make(PAIR.env_id))
    assert walker.revision is not other.revision and plain.revision is None
    assert walker.revision.planner == "bfs" and walker.revision.timeout == 60.0  # prepare_shaping's
    for env in (walker, other):
        env.reset(seed=0)
    _run(walker, door_walk)
    _run(other, [LEFT, RIGHT] * 10)
    _, info = walker.reset(seed=0)
    assert info["planshape"]["revision"]["added"] == ADDED and len(walker.plan) == 14
    _, info = other.reset(seed=0)
    assert "revision" not in info["planshape"] and other.revisions == () and len(other.plan) == 16
    # The prepared object and the envs wrapped later keep the knowledge as it was read.
    assert len(maze_prepared.plan) == 16 and ADDED[0] not in maze_prepared.task.init
    assert len(maze_prepared.wrap(gym.make(PAIR.env_id), revise=True).plan) == 16


def test_revision_log_is_one_file_per_wrap_call(tmp_path):
    prepared = _corridor_prepared()
    envs = [prepared.wrap(Cells(), revise=Revision(attempts=20), revision_log=tmp_path / f"env-{i}.jsonl")
            for i in range(2)]
    for env in envs:
        env.reset(seed=0)
    _run(envs[1], CORRIDOR_WALK)
    for env in envs:
        env.reset()
    assert not (tmp_path / "env-0.jsonl").exists()  # env 0 saw nothing new: no event, no file
    [event] = [json.loads(line) for line in (tmp_path / "env-1.jsonl").read_text().splitlines()]
    assert event["added"] == ["adj(c2,c3)"] and event["removed"] == ["adj(c0,c4)"]


def test_a_potential_without_a_plan_is_planned_once_for_revision():
    prepared = _corridor_prepared(potential="goal-count")
    assert prepared.plan is None and prepared.plans_made == 0
    first, second = (prepared.wrap(Cells(), revise=Revision(attempts=20)) for _ in range(2))
    assert first.revision.plan is second.revision.plan is prepared.revision_plan()
    assert first.revision.plan.actions == ("step(c0,c4)",)
    first.reset(seed=0)
    _run(first, CORRIDOR_WALK)
    first.reset()
    assert len(first.plan) == 4 and second.revisions == () and len(second.plan) == 1


def test_a_pickled_prepared_shaping_wraps_with_revision():
    prepared = _corridor_prepared()
    env = pickle.loads(pickle.dumps(prepared)).wrap(Cells(), revise=Revision(attempts=20))
    env.reset(seed=0)
    _run(env, CORRIDOR_WALK)
    _, info = env.reset()
    assert info["planshape"]["revision"]["plan_length"] == 4


@pytest.mark.parametrize(("kwargs", "match", "shown"), [
    ({"revise": "yes"}, "revise must be", "'yes'"),
    ({"revise": {"attempts": 3}}, "revise must be", "{'attempts': 3}"),
    ({"switch": "step"}, "options of revise", "'step'"),
    ({"revise": True, "switch": "now"}, "switch must be", "'now'"),
    ({"revise": True, "revision_log": 3}, "revision_log must be", "3"),
])
def test_bad_revision_options_are_refused_before_wrapping(kwargs, match, shown):
    prepared = _corridor_prepared()
    with pytest.raises(ConfigurationError, match=match) as err:
        prepared.wrap(Cells(), **kwargs)
    assert shown in str(err.value) and prepared.wrapped == 0


def _fixed_problem(observation, info):
    return CORRIDOR_WRONG


def test_shaping_that_cannot_be_revised_is_refused_before_wrapping():
    episode = planshape.prepare_shaping(CORRIDOR_DOMAIN, _fixed_problem, abstraction=_cells_abstraction, gamma=0.9,
                                        planner="bfs")
    with pytest.raises(ConfigurationError, match="problem function") as err:
        episode.wrap(Cells(), revise=True)
    assert "_fixed_problem" in str(err.value)
    obj = PlanPotential([["at(c0)"], ["at(c4)"]], predicates=["at"])
    for potential in (obj, {obj: 1.0, "goal-count": 0.5}):
        prepared = _corridor_prepared(potential=potential)
        with pytest.raises(ConfigurationError, match="not a Potential object") as err:
            prepared.wrap(Cells(), revise=True)
        assert "PlanPotential" in str(err.value)
        assert prepared.wrapped == 0
    # shape_env refuses the combination holding an object too, before it reads or plans anything.
    with pytest.raises(ConfigurationError, match="not a Potential object"):
        planshape.shape_env(Cells(), CORRIDOR_DOMAIN, CORRIDOR_WRONG, abstraction=_cells_abstraction, gamma=0.9,
                            planner="no-such-planner", potential={obj: 1.0, "goal-count": 0.5}, revise=True)
    # A PreparedShaping made by hand has no recipe to rebuild its potential from.
    by_hand = planshape.PreparedShaping(obj, abstraction=_cells_abstraction, gamma=0.9)
    with pytest.raises(ConfigurationError, match="not a Potential object"):
        by_hand.wrap(Cells(), revise=True)
    assert episode.wrapped == by_hand.wrapped == 0


# ----------------------------------------------------------------------------- vector envs


def test_sync_vector_env_returns_the_revision_in_its_infos(maze_prepared, door_walk):
    n = 3

    def make() -> gym.Env:
        # Episodes end at the door step, so the next step resets: the boundary where revision happens.
        return maze_prepared.wrap(gym.make(PAIR.env_id, max_episode_steps=len(door_walk)), revise=True)

    # Env 0 revises; the next test has the revising env after one that does not.
    vec = gym.vector.SyncVectorEnv([make] * n)
    _, infos = vec.reset(seed=0)
    assert "revision" not in infos["planshape"]  # no env has had an event
    for actions in _scripted(door_walk, {0}, n):
        _, _, terminated, truncated, infos = vec.step(actions)
    assert truncated.all() and not terminated.any()
    # gymnasium's default autoreset (next step): this step resets every env and returns the reset infos.
    _, _, _, _, infos = vec.step(np.zeros(n, dtype=int))
    rev = infos["planshape"]["revision"]
    assert isinstance(rev, dict)  # env 0's event, merged key by key into arrays over the envs
    assert rev["added"][0] == ADDED and rev["plan_length"][0] == 14 and rev["episode"][0] == 0
    assert list(infos["planshape"]["_revision"]) == [True, False, False]  # only env 0 has an event
    shaped = [vec.envs[i] for i in range(n)]
    assert [len(e.plan) for e in shaped] == [14, 16, 16] and [len(e.revisions) for e in shaped] == [1, 0, 0]
    vec.close()


def test_sync_vector_env_with_the_revising_env_after_one_that_did_not_revise(maze_prepared, door_walk):
    def make() -> gym.Env:
        return maze_prepared.wrap(gym.make(PAIR.env_id, max_episode_steps=len(door_walk)), revise=True)

    vec = gym.vector.SyncVectorEnv([make] * 2)
    vec.reset(seed=0)
    for actions in _scripted(door_walk, {1}, 2):
        vec.step(actions)
    _, _, _, _, infos = vec.step(np.zeros(2, dtype=int))
    assert infos["planshape"]["revision"]["added"][1] == ADDED
    assert list(infos["planshape"]["_revision"]) == [False, True]
    vec.close()


def test_sb3_dummy_vec_env_returns_the_revision_in_the_infos(maze_prepared, door_walk):
    dummy = pytest.importorskip("stable_baselines3.common.vec_env").DummyVecEnv
    n = 3
    vec = dummy([lambda: maze_prepared.wrap(gym.make(PAIR.env_id, max_episode_steps=len(door_walk)), revise=True)]
                * n)
    vec.reset()
    for actions in _scripted(door_walk, {1}, n):
        _, _, dones, infos = vec.step(actions)
    assert dones.all()
    # DummyVecEnv resets an env as its episode ends: the reset's info, with the event, is in reset_infos ...
    assert ["revision" in i["planshape"] for i in vec.reset_infos] == [False, True, False]
    assert vec.reset_infos[1]["planshape"]["revision"]["added"] == ADDED
    # ... and every step's info carries the latest event from then on (one info dict per env).
    _, _, _, infos = vec.step(np.zeros(n, dtype=int))
    assert infos[1]["planshape"]["revision"]["added"] == ADDED and infos[1]["planshape"]["revision"]["episode"] == 0
    assert "revision" not in infos[0]["planshape"] and "revision" not in infos[2]["planshape"]
    assert [len(e.plan) for e in vec.envs] == [16, 14, 16]
    vec.close()
