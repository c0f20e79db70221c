"""The compiled engine against the generic path on the real pipeline.

Generic path: ``gymnasium.make`` of the flag maze + :class:`planshape.ShapeReward` with a
potential built from the PDDL knowledge + the Python learners of :mod:`planshape.agents`.
Compiled path: the same potential tabulated for :mod:`planshape.experiments.compiled.engine`.
For one seed, both give identical episode returns, step counts and Q tables.
"""

import gymnasium as gym
import numpy as np
import pytest

from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape import POTENTIALS, ShapeReward, build_potential, load_task, read_plan
from planshape.agents import DynaQ, Sarsa, train
from planshape.envs import flag_maze_abstraction
from planshape.experiments.compiled.engine import Learner, World, run_engine
from planshape.experiments.compiled.tabulate import tabulate

EPISODES = 150
MAX_STEPS = 400  # short episodes keep the generic path fast and exercise truncation
PREDICATES = flag_maze_abstraction.predicates


@pytest.fixture(scope="module")
def knowledge():
    task = load_task(FLAGS_DOMAIN, FLAGS_PROBLEM)
    return task, read_plan(task, FIG5)


def _potential(name, knowledge):
    task, plan = knowledge
    if name == "none":
        return None
    extra = {"end_atoms": ["robot-in(roomd)"], "reward_per_atom": 100.0} if name == "mdp-return" else {}
    return build_potential(name, task, plan, scale="auto", max_return=600, predicates=PREDICATES,
                           count_predicates=["taken"], **extra)


# Every registered potential with Φ(terminal) = 0, and the paper's raw terminal potential on two of them.
CASES = [(n, True) for n in ["none", *POTENTIALS]] + [("plan", False), ("composed", False)]


@pytest.mark.parametrize("kind", ["sarsa", "dyna_q"])
@pytest.mark.parametrize("name,zero_terminal", CASES)
def test_engine_equals_generic_path(knowledge, kind, name, zero_terminal):
    gamma = 0.99
    env = gym.make("planshape/FlagMaze-v0", max_episode_steps=MAX_STEPS)
    pot = _potential(name, knowledge)
    if pot is not None:
        env = ShapeReward(env, pot, gamma, abstraction=flag_maze_abstraction, task=knowledge[0],
                          zero_terminal=zero_terminal)
    base = env.unwrapped
    rng = np.random.default_rng(7)
    n_s, n_a = base.observation_space.n, base.action_space.n
    agent = Sarsa(n_s, n_a, rng=rng) if kind == "sarsa" else DynaQ(n_s, n_a, planning_steps=3, rng=rng)
    ref = train(env, agent, EPISODES, seed=0)

    fresh = _potential(name, knowledge)  # a new Max table for the engine run
    shaping = tabulate(fresh, base, gamma, zero_terminal=zero_terminal) if fresh is not None else None
    world = World.from_env(base, max_episode_steps=MAX_STEPS)
    eng_rng = np.random.default_rng(7)
    res = run_engine(world, shaping, Learner(kind, planning_steps=3), EPISODES, eng_rng)

    np.testing.assert_array_equal(res.steps, ref.steps)
    np.testing.assert_array_equal(res.env_return, ref.env_return)
    np.testing.assert_array_equal(res.shaped_return, ref.shaped_return)
    np.testing.assert_array_equal(res.flags, ref.flags)
    np.testing.assert_array_equal(res.q, agent.q)
    assert eng_rng.random() == rng.random()  # the same number of draws
    assert (res.steps == MAX_STEPS).any()  # truncation happened
    if name != "none":
        assert not np.array_equal(res.shaped_return, res.env_return)  # shaping was active
