"""One PreparedShaping made in the parent, shared by vector-env workers that never parse or plan.

Each vector env (gymnasium Sync/Async with fork and spawn, stable-baselines3 Dummy/Subproc with
fork and spawn) runs 4 envs; its shaped rewards must equal those of single envs wrapped by the
same prepared object with the same seeds and actions. Every env factory disables reading PDDL
and every planner backend before it wraps its env, so a worker that read or planned anything
would fail the run.
"""

from __future__ import annotations

import dataclasses
import multiprocessing

import gymnasium as gym
import numpy as np
import pytest

import planshape
from paths import FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape.envs import flag_maze_abstraction
from planshape.envs.taxi import taxi_abstraction, taxi_domain_path, taxi_problem
from planshape.planning import backends, readers

N_ENVS = 4
STEPS = 40
SEEDS = ([11, 12, 13, 14], [31, 32, 33, 34])  # two rounds of resets: new Taxi problems in the second


class PlanningForbidden(AssertionError):
    """Raised by a worker that tried to read PDDL or plan."""


def _forbidden(*args, **kwargs):
    raise PlanningForbidden("a vector-env worker tried to read PDDL or run a planner")


def forbid_planning() -> None:
    """Make every PDDL read and every planner backend fail in this process."""
    readers._load_paths = _forbidden
    for name, backend in list(backends._REGISTRY.items()):
        backends._REGISTRY[name] = dataclasses.replace(backend, solver=_forbidden)


class ShapedEnvFactory:
    """A picklable env factory: make the env, forbid planning, wrap it with the prepared shaping."""

    def __init__(self, prepared: planshape.PreparedShaping, env_id: str) -> None:
        self.prepared = prepared
        self.env_id = env_id

    def __call__(self) -> gym.Env:
        env = gym.make(self.env_id)
        forbid_planning()
        shaped = self.prepared.wrap(env)
        return shaped


@pytest.fixture
def restore_planning(monkeypatch):
    """Factories called in this process (in-process vector envs, and the env AsyncVectorEnv makes
    here to read the spaces) forbid planning here: put everything back afterwards."""
    monkeypatch.setattr(readers, "_load_paths", readers._load_paths)
    monkeypatch.setattr(backends, "_REGISTRY", dict(backends._REGISTRY))


def _actions(n_actions: int) -> np.ndarray:
    return np.random.default_rng(7).integers(n_actions, size=(len(SEEDS), STEPS, N_ENVS))


def _reference(prepared: planshape.PreparedShaping, env_id: str, actions: np.ndarray) -> np.ndarray:
    """Shaped rewards of each env run alone, rounds × steps × envs."""
    out = np.zeros(actions.shape)
    for i in range(N_ENVS):
        env = prepared.wrap(gym.make(env_id))
        for k, seeds in enumerate(SEEDS):
            env.reset(seed=seeds[i])
            for t in range(STEPS):
                _, r, terminated, truncated, _ = env.step(int(actions[k, t, i]))
                assert not (terminated or truncated), "the comparison needs episodes longer than the steps run"
                out[k, t, i] = r
    return out


def _run_gymnasium(vec: gym.vector.VectorEnv, actions: np.ndarray) -> tuple[np.ndarray, list]:
    out = np.zeros(actions.shape)
    infos = []
    try:
        for k, seeds in enumerate(SEEDS):
            vec.reset(seed=seeds)
            for t in range(STEPS):
                _, r, terminated, truncated, info = vec.step(actions[k, t])
                assert not (terminated.any() or truncated.any())
                out[k, t] = r
                infos.append(info)
    finally:
        vec.close()
    return out, infos


def _run_sb3(vec, actions: np.ndarray) -> tuple[np.ndarray, list]:
    out = np.zeros(actions.shape)
    infos = []
    try:
        for k, seeds in enumerate(SEEDS):
            vec.seed(seeds[0])  # env i gets seeds[0] + i, as the reference
            vec.reset()
            for t in range(STEPS):
                _, r, dones, info = vec.step(actions[k, t])
                assert not dones.any()
                out[k, t] = r
                infos.extend(info)
    finally:
        vec.close()
    return out, infos


def _flag_prepared() -> planshape.PreparedShaping:
    return planshape.prepare_shaping(FLAGS_DOMAIN, FLAGS_PROBLEM, abstraction=flag_maze_abstraction, gamma=0.99,
                                     planner="bfs")


def _taxi_starts() -> list:
    env = gym.make("Taxi-v4")
    return [taxi_problem(env.reset(seed=s)[0], {}) for seeds in SEEDS for s in seeds]


def _taxi_prepared() -> planshape.PreparedShaping:
    # Planned in the parent: every start problem the workers will meet.
    return planshape.prepare_shaping(taxi_domain_path(), taxi_problem, abstraction=taxi_abstraction, gamma=0.99,
                                     planner="bfs", reader="tarski", precompute=_taxi_starts())


CASES = {
    "flags": ("planshape/FlagMaze-v0", _flag_prepared),
    "taxi": ("Taxi-v4", _taxi_prepared),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    env_id, make = CASES[request.param]
    prepared = make()
    actions = _actions(gym.make(env_id).action_space.n)
    return request.param, env_id, prepared, actions, _reference(prepared, env_id, actions)


def _check(name: str, prepared, got: np.ndarray, expected: np.ndarray, plans_in_parent: int) -> None:
    np.testing.assert_array_equal(got, expected)
    assert prepared.plans_made == plans_in_parent


def _float32(rewards: np.ndarray) -> np.ndarray:
    # stable-baselines3's DummyVecEnv hands rewards over as float32 (SubprocVecEnv as float64).
    return rewards.astype(np.float32).astype(np.float64)


def _plans_per_worker(name: str, infos: list, vectorised: bool) -> list:
    if name != "taxi":
        return []
    if vectorised:
        return [int(x) for info in infos for x in info["planshape"]["episode_plans_made"]]
    return [int(info["planshape"]["episode_plans_made"]) for info in infos]


def test_the_reference_is_shaped(case):
    name, env_id, prepared, actions, expected = case
    env = gym.make(env_id)
    env_only = np.zeros(actions.shape)
    for i in range(N_ENVS):
        for k, seeds in enumerate(SEEDS):
            env.reset(seed=seeds[i])
            for t in range(STEPS):
                env_only[k, t, i] = env.step(int(actions[k, t, i]))[1]
    # The comparisons below see the shaping at work, not only the env's own reward.
    assert np.count_nonzero(expected != env_only) >= 5
    if name == "taxi":
        starts = set(_taxi_starts())
        assert len(starts) == 2 * N_ENVS  # every env starts a new problem in the second round
        assert prepared.potential.cached_problems == prepared.plans_made == len(starts)


@pytest.mark.usefixtures("restore_planning")
def test_sync_vector_env(case):
    name, env_id, prepared, actions, expected = case
    factory = ShapedEnvFactory(prepared, env_id)
    got, infos = _run_gymnasium(gym.vector.SyncVectorEnv([factory] * N_ENVS), actions)
    _check(name, prepared, got, expected, prepared.plans_made)
    assert set(_plans_per_worker(name, infos, True)) <= {0}


@pytest.mark.usefixtures("restore_planning")
@pytest.mark.parametrize("context", ["fork", "spawn"])
def test_async_vector_env(case, context):
    if context not in multiprocessing.get_all_start_methods():
        pytest.skip(f"no {context} start method here")
    name, env_id, prepared, actions, expected = case
    factory = ShapedEnvFactory(prepared, env_id)
    got, infos = _run_gymnasium(gym.vector.AsyncVectorEnv([factory] * N_ENVS, context=context), actions)
    _check(name, prepared, got, expected, prepared.plans_made)
    assert set(_plans_per_worker(name, infos, True)) <= {0}


@pytest.mark.usefixtures("restore_planning")
def test_sb3_dummy_vec_env(case):
    from stable_baselines3.common.vec_env import DummyVecEnv

    name, env_id, prepared, actions, expected = case
    got, infos = _run_sb3(DummyVecEnv([ShapedEnvFactory(prepared, env_id)] * N_ENVS), actions)
    _check(name, prepared, _float32(got), _float32(expected), prepared.plans_made)
    assert set(_plans_per_worker(name, infos, False)) <= {0}


@pytest.mark.usefixtures("restore_planning")
@pytest.mark.parametrize("start_method", ["fork", "spawn"])
def test_sb3_subproc_vec_env(case, start_method):
    from stable_baselines3.common.vec_env import SubprocVecEnv

    if start_method not in multiprocessing.get_all_start_methods():
        pytest.skip(f"no {start_method} start method here")
    name, env_id, prepared, actions, expected = case
    vec = SubprocVecEnv([ShapedEnvFactory(prepared, env_id)] * N_ENVS, start_method=start_method)
    got, infos = _run_sb3(vec, actions)
    _check(name, prepared, _float32(got), _float32(expected), prepared.plans_made)
    assert set(_plans_per_worker(name, infos, False)) <= {0}


@pytest.mark.usefixtures("restore_planning")
def test_a_worker_that_plans_fails():
    # The guard of the tests above is real: a problem not planned ahead makes a worker plan, and fails.
    prepared = planshape.prepare_shaping(taxi_domain_path(), taxi_problem, abstraction=taxi_abstraction, gamma=0.99,
                                         planner="bfs", reader="tarski")
    env = ShapedEnvFactory(prepared, "Taxi-v4")()
    with pytest.raises(PlanningForbidden):
        env.reset(seed=0)


def test_each_env_gets_its_own_potential():
    prepared = _flag_prepared()
    a, b = prepared.wrap(gym.make("planshape/FlagMaze-v0")), prepared.wrap(gym.make("planshape/FlagMaze-v0"))
    assert a.potential is not b.potential and a.potential is not prepared.potential
    assert a.plan is b.plan is prepared.plan and a.task is prepared.task
    a.reset(seed=0)
    pa = a.potential
    on_plan = pa.view(prepared.plan.states[3])
    off_plan = frozenset({"robot-in(roomb)", "taken(flagf)"})  # a flag the plan takes much later
    assert pa.step_of(on_plan) == 3 and pa.step_of(off_plan) is None
    pa(on_plan)
    assert pa(off_plan) == 3.0  # Fig. 1: Max(off_plan) = 3 now, in a's table only
    assert pa.max and not b.potential.max and not prepared.potential.max
    assert prepared.wrapped == 2
