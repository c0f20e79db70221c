"""The compiled engine against the generic path on the real pipeline.

Generic path: ``gymnasium.make`` of a registered flag-maze world + :class:`planshape.ShapeReward`
with a potential built from the PDDL knowledge + the Python learners of :mod:`planshape.agents`.
Compiled path: the same potential tabulated for :mod:`planshape.experiments.compiled.engine`.
For one seed, both give identical episode returns, step counts, Q tables, Fig. 1 ``Max``
tables and numbers of random draws.

Cases, all data driven:

* every registered potential (and the paper's raw terminal potential) on the ``correct`` pair;
* every pair of :data:`planshape.envs.PAIRS` (hence every built-in map) with the composed
  potential over that pair's own knowledge and plan;
* the cost-aware plans (:func:`planshape.envs.flag_costs.cost_aware_plan`), whose integer
  step values are low-level costs, not step indices;
* a small hand-written map with a flag on the start cell (taken at reset).
"""

from __future__ import annotations

import functools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit

from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape import POTENTIALS, ShapeReward, build_potential, load_task, read_plan, shape_env, solve
from planshape.agents import DynaQ, Sarsa, train
from planshape.envs import PAIRS, FlagMazeEnv, abstract_state, builtin_map_names, flag_maze_abstraction, parse_map
from planshape.envs.flag_costs import cost_aware_plan
from planshape.experiments.compiled.engine import Learner, World, run_engine
from planshape.experiments.compiled.revise import run_with_revision
from planshape.experiments.compiled.tabulate import abstract_atoms, tabulate
from planshape.planning.revision import Revision
from planshape.potentials import PlanPotential, WeightedSum, potential_options
from planshape.resources import pddl_path

EPISODES = 150
MAX_STEPS = 400  # short episodes keep the generic path fast and exercise truncation
GAMMA = 0.99
KINDS = ["sarsa", "dyna_q"]
PREDICATES = flag_maze_abstraction.predicates

# One set of options for every potential; each gets the ones it declares.
OPTIONS = {"count_predicates": ["taken"], "end_atoms": ["robot-in(roomd)"], "reward_per_atom": 100.0}


def _build(name, task, plan):
    if name == "none":
        return None
    options = {k: v for k, v in OPTIONS.items() if k in potential_options(name)}
    return build_potential(name, task, plan, scale="auto", max_return=600, predicates=PREDICATES, **options)


def _plan_terms(potential):
    """The Fig. 1 terms of a potential (itself, or inside a weighted sum)."""
    terms = potential.terms if isinstance(potential, WeightedSum) else [(1.0, potential)]
    return [p for _, p in terms if isinstance(p, PlanPotential) and not p.strict]


def _agent(kind, n_states, n_actions, rng, options):
    if kind == "sarsa":
        return Sarsa(n_states, n_actions, rng=rng, **options)
    return DynaQ(n_states, n_actions, planning_steps=3, rng=rng, **options)


def assert_engine_equals_generic(env, potential, kind, episodes, *, task=None, zero_terminal=True, seed=7,
                                 expect_truncation=True, expect_shaping=True, options=None):
    """Train on ``env`` shaped by ``potential`` in Python and in the engine; assert bit-identical results.

    ``expect_truncation`` and ``expect_shaping`` assert that some episode hit the step limit and
    that F changed some return, so that those code paths were compared at all; a fast learner
    (Dyna-Q on a small map) may avoid both, and its caller says so. ``options`` are learner
    options (``q_init``, ``tie_break``) given to both paths.

    Returns the engine result and the tabulated shaping, for further checks by the caller.
    """
    base = env.unwrapped
    max_steps = env.spec.max_episode_steps if env.spec is not None else env._max_episode_steps
    if potential is not None:
        potential.reset_memory()
        # Without a task (the cost-aware and hand-written plans), the atoms go unchecked on purpose.
        env = ShapeReward(env, potential, GAMMA, abstraction=flag_maze_abstraction, task=task,
                          zero_terminal=zero_terminal, check_atoms=task is not None)
    rng = np.random.default_rng(seed)
    options = options or {}
    agent = _agent(kind, base.observation_space.n, base.action_space.n, rng, options)
    ref = train(env, agent, episodes, seed=0)

    # tabulate reads only the potential's tables (step_of and static values), not its memory.
    shaping = tabulate(potential, base, GAMMA, zero_terminal=zero_terminal) if potential is not None else None
    world = World.from_env(base, max_episode_steps=max_steps)
    eng_rng = np.random.default_rng(seed)
    res = run_engine(world, shaping, Learner(kind, planning_steps=3, **options), episodes, eng_rng)

    np.testing.assert_array_equal(res.steps, ref.steps)
    np.testing.assert_array_equal(res.env_return, ref.env_return)
    np.testing.assert_array_equal(res.shaped_return, ref.shaped_return)
    np.testing.assert_array_equal(res.flags, ref.flags)
    np.testing.assert_array_equal(res.q, agent.q)
    assert eng_rng.random() == rng.random()  # the same number of draws
    if kind == "dyna_q":
        assert res.state.n_seen == agent.n_seen
    if expect_truncation:
        assert (res.steps == max_steps).any()  # truncation happened
    if potential is not None:
        if expect_shaping:
            assert not np.array_equal(res.shaped_return, res.env_return)  # shaping was active
        plans = _plan_terms(potential)
        if plans:
            # Fig. 1's Max table, kept across episodes, is the same in both paths.
            (plan,) = plans
            zs = abstract_atoms(base.map.area_names, base.map.flag_names)
            expected = np.array([plan.max.get(plan.view(z), 0.0) for z in zs])
            np.testing.assert_array_equal(res.state.max_table, expected)
    return res, shaping


@pytest.fixture(scope="module")
def knowledge():
    task = load_task(FLAGS_DOMAIN, FLAGS_PROBLEM)
    return task, read_plan(task, FIG5)


# Every registered potential with Φ(terminal) = 0, and the paper's raw terminal potential on two of them.
CASES = [(n, True) for n in ["none", *POTENTIALS]] + [("plan", False), ("composed", False)]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name,zero_terminal", CASES)
def test_engine_equals_generic_path(knowledge, kind, name, zero_terminal):
    task, plan = knowledge
    env = gym.make("planshape/FlagMaze-v0", max_episode_steps=MAX_STEPS)
    assert_engine_equals_generic(env, _build(name, task, plan), kind, EPISODES, task=task,
                                 zero_terminal=zero_terminal)


# Learner options (the level-effect experiment's sensitivity rows): Q started away from 0 and
# greedy ties broken by the first index; both paths must still agree bit for bit.
LEARNER_OPTIONS = [{"q_init": 85.0}, {"q_init": -3.0}, {"tie_break": "first"}, {"q_init": 85.0, "tie_break": "first"}]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name", ["none", "plan"])
@pytest.mark.parametrize("options", LEARNER_OPTIONS, ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()))
def test_engine_equals_generic_path_with_learner_options(knowledge, kind, name, options):
    task, plan = knowledge
    env = gym.make("planshape/FlagMaze-v0", max_episode_steps=MAX_STEPS)
    # A greedy first-index learner may stay where the plan's Φ is 0, so F may sum to 0: not asserted here.
    res, shaping = assert_engine_equals_generic(env, _build(name, task, plan), kind, 60, task=task, options=options,
                                                expect_truncation=False, expect_shaping=False)
    # The options took effect: the same run with the defaults (engine only; the default path is compared above).
    world = World.from_env(env.unwrapped, max_episode_steps=MAX_STEPS)
    default = run_engine(world, shaping, Learner(kind, planning_steps=3), 60, np.random.default_rng(7))
    assert not np.array_equal(default.q, res.q)


# ---------------------------------------------------------------------------------------------- every pair


@functools.cache
def pair_knowledge(name):
    """The pair's task and plan: its fixed plan file, else the runner's default planner."""
    pair = PAIRS[name]
    task = load_task(pddl_path(pair.domain), pddl_path(pair.problem))
    plan = read_plan(task, pddl_path(pair.plan_file)) if pair.plan_file else solve(task, "fast-downward-opt")
    return task, plan


def test_pairs_cover_every_builtin_map():
    assert {p.map_name for p in PAIRS.values()} == set(builtin_map_names())


PAIR_EPISODES = 40


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("pair_name", list(PAIRS))
def test_engine_equals_generic_path_on_every_pair(pair_name, kind):
    pair = PAIRS[pair_name]
    task, plan = pair_knowledge(pair_name)
    env = gym.make(pair.env_id, max_episode_steps=MAX_STEPS)
    assert env.unwrapped.map.source.endswith(f"{pair.map_name}.map")  # the registered id is the pair's world
    res, _ = assert_engine_equals_generic(env, _build("composed", task, plan), kind, PAIR_EPISODES, task=task,
                                          expect_truncation=kind == "sarsa")
    assert res.env_return.max() > 0  # some episode reached the goal: terminal steps are compared too


# ---------------------------------------------------------------------------------------------- cost-aware


@functools.cache
def cost_plan(pair_name):
    return cost_aware_plan(pair_name)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("pair_name", ["correct", "wrong-sequence"])
def test_engine_equals_generic_path_with_cost_aware_step_values(pair_name, kind):
    cap = cost_plan(pair_name)
    # The step values are low-level costs, not 0, 1, 2, ...: the case this test is about.
    assert cap.step_values != tuple(float(i) for i in range(len(cap.states)))
    # The last value is the cost up to the last abstract state; the route's cost adds the walk to the goal cell.
    assert 0 < cap.step_values[-1] <= cap.cost
    env = gym.make(PAIRS[pair_name].env_id, max_episode_steps=MAX_STEPS)
    res, shaping = assert_engine_equals_generic(env, cap.potential, kind, PAIR_EPISODES,
                                                expect_truncation=kind == "sarsa")
    # The engine's table holds the costs themselves, weighted by the auto scale.
    assert shaping.plan_step.max() == cap.step_values[-1]
    assert sorted(set(shaping.plan_step[shaping.plan_step >= 0])) == sorted(set(int(v) for v in cap.step_values))
    assert shaping.plan_weight == cap.potential.scale == pytest.approx(600 / cap.step_values[-1])


# ---------------------------------------------------------------------------------------------- start flag

START_FLAG_MAP = """\
area A halla
area B rooma
area C roomb
grid
AAAABB
AAAABB
AAAABB
CCCCCC
end
door 1,3 1,4
door 2,1 3,1
flag A 0,0
flag B 0,5
flag C 3,4
start 0,0
goal 3,0
"""


def test_engine_equals_generic_path_with_a_flag_on_the_start_cell():
    fmap = parse_map(START_FLAG_MAP)
    base = FlagMazeEnv(fmap)
    obs, _ = base.reset()
    assert base.decode(obs)[1] == 0b001  # flag A is taken at reset
    trajectory = [
        abstract_state("halla", ["flaga"]),
        abstract_state("rooma", ["flaga"]),
        abstract_state("rooma", ["flaga", "flagb"]),
        abstract_state("halla", ["flaga", "flagb"]),
        abstract_state("roomb", ["flaga", "flagb"]),
        abstract_state("roomb", ["flaga", "flagb", "flagc"]),
    ]
    potential = PlanPotential(trajectory, scale=2.5, predicates=PREDICATES, step_values=[0, 3, 4, 7, 9, 13])
    for kind in KINDS:
        env = TimeLimit(FlagMazeEnv(fmap), max_episode_steps=60)
        # Dyna-Q soon walks from the start straight to the goal area, off the plan: F is then 0.
        res, shaping = assert_engine_equals_generic(env, potential, kind, 80, expect_shaping=kind == "sarsa")
        assert res.flags.min() >= 1  # flag A counts in every episode, even one that never moves onto a flag
        assert shaping.plan_step.max() == 13


# ---------------------------------------------------------------------------------------------- revision

REVISION_EPISODES = 60


def _generic_revision_run(pair_name, kind, revision, episodes, seed):
    """Python SARSA / Dyna-Q on ``shape_env(..., revise=revision)``: per-episode results, events, agent."""
    pair = PAIRS[pair_name]
    task, plan = pair_knowledge(pair_name)
    env = shape_env(gym.make(pair.env_id, max_episode_steps=MAX_STEPS), task, plan=plan,
                    abstraction=flag_maze_abstraction, gamma=GAMMA, potential="plan", scale=1.0, zero_terminal=False,
                    planner="bfs", revise=revision)
    base = env.unwrapped
    agent = _agent(kind, base.observation_space.n, base.action_space.n, np.random.default_rng(seed), {})
    return train(env, agent, episodes, seed=0), env, agent


REVISION_CASES = [
    *[(k, "plan-too-long", Revision(attempts=150), REVISION_EPISODES) for k in KINDS],  # a door added
    *[(k, "impossible-transition", Revision(attempts=150), REVISION_EPISODES) for k in KINDS],  # doors removed
    # evidence that waits: min_count 2, and revisions at least 4 episodes apart
    *[(k, "impossible-transition", Revision(attempts=150, min_episodes=4, min_count=2), REVISION_EPISODES)
      for k in KINDS],
    # a goal atom added: it needs two terminated episodes whose last states differ only in flag B,
    # which Dyna-Q makes within 250 episodes of 400 steps and SARSA (measured on seeds 1-3, 11) not
    ("dyna_q", "missing-goal", Revision(attempts=150, goals=True), 250),
]


@pytest.mark.parametrize("kind,pair_name,revision,episodes", REVISION_CASES)
def test_revision_engine_equals_generic_path(pair_name, kind, revision, episodes):
    """Both paths revise the same facts after the same episodes and give the same episodes, bit for bit."""
    ref, env, agent = _generic_revision_run(pair_name, kind, revision, episodes, seed=11)
    run = run_with_revision(pair_name, Learner(kind, planning_steps=3), episodes, np.random.default_rng(11),
                            revision=revision, planner="bfs", scale=1.0, zero_terminal=False,
                            max_episode_steps=MAX_STEPS, knowledge=pair_knowledge(pair_name))
    generic = [(e.episode + 1, e.added, e.removed, e.goals_added, len(e.plan)) for e in env.revisions]
    engine = [(r.episode, r.added, r.removed, r.event.goals_added, r.plan_length) for r in run.events]
    assert engine == generic
    assert generic, "no revision happened: the comparison would not cover one"
    assert pair_name != "missing-goal" or any(e[3] for e in generic), "no goal revision to compare"
    res = run.result
    np.testing.assert_array_equal(res.steps, ref.steps)
    np.testing.assert_array_equal(res.env_return, ref.env_return)
    np.testing.assert_array_equal(res.shaped_return, ref.shaped_return)
    np.testing.assert_array_equal(res.flags, ref.flags)
    np.testing.assert_array_equal(res.q, agent.q)
    assert run.task.init == env.task.init and run.task.goal == env.task.goal
