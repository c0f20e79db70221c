"""Problems that follow the episode: EpisodePotential on Taxi-v4, its cache, and shape_env's inputs."""

from __future__ import annotations

import copy
import pickle
import warnings

import gymnasium as gym
import pytest

import planshape
from paths import FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape import (
    Abstraction,
    AbstractionError,
    ConfigurationError,
    EpisodePotential,
    PlanValidationError,
    ProblemSpec,
    shape_env,
)
from planshape.envs import flag_maze_abstraction
from planshape.envs.taxi import (
    taxi_abstraction,
    taxi_domain_path,
    taxi_problem,
    taxi_problem_spec,
)
from planshape.planning.plan import execute
from planshape.resources import pddl_path

FAST = dict(planner="bfs", reader="tarski")
MOVES = {(1, 0): 0, (-1, 0): 1, (0, 1): 2, (0, -1): 3}


def _taxi(**kw) -> planshape.ShapeReward:
    return shape_env(gym.make("Taxi-v4"), taxi_domain_path(), taxi_problem, abstraction=taxi_abstraction,
                     gamma=0.99, **{**FAST, **kw})


def _env_action(name: str) -> int:
    schema, _, args = name.partition("(")
    if schema != "drive":
        return 4 if schema == "pickup" else 5
    a, b = args.rstrip(")").split(",")
    return MOVES[(int(b[1]) - int(a[1]), int(b[2]) - int(a[2]))]


def test_each_episode_follows_its_own_plan_to_the_delivery():
    env = _taxi()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "reset state is not the plan's start" warning: each start is planned
        for seed in (0, 1, 2):
            obs, info = env.reset(seed=seed)
            pot = env.potential
            task, plan = pot.current.task, pot.current.plan
            assert pot.current.task.name == taxi_problem(obs, {}).name
            assert env.start_matched and info["planshape"]["plan_step"] == 0
            assert pot.start_state() == taxi_abstraction(obs, {})
            assert task.is_goal(execute(task, [task.actions[a] for a in plan.actions])[-1])
            # Following the plan in the env climbs one plan step per action; the last step delivers.
            for k, name in enumerate(plan.actions, start=1):
                _, reward, terminated, _, info = env.step(_env_action(name))
                facts = info["planshape"]
                omega = pot.current.potential.scale
                assert facts["plan_step"] == k and facts["potential"] == k * omega
                phi_next = 0.0 if terminated else k * omega  # Φ(terminal) = 0
                assert facts["shaping"] == pytest.approx(0.99 * phi_next - (k - 1) * omega)
                assert reward == pytest.approx(facts["env_reward"] + facts["shaping"])
            assert terminated and facts["env_reward"] == 20


def test_auto_scale_is_per_plan():
    env = _taxi(scale="auto", max_return=20.0)
    env.reset(seed=0)
    pot = env.potential.current
    assert pot.potential.scale == pytest.approx(20.0 / pot.plan.length)


def test_each_start_case_is_planned_once_and_counted():
    env = _taxi()
    for seed in (5, 6, 5, 5, 6):
        _, info = env.reset(seed=seed)
    pot = env.potential
    assert (pot.hits, pot.misses, pot.plans_made, pot.cached_problems) == (3, 2, 2, 2)
    facts = info["planshape"]
    assert (facts["episode_cache_hits"], facts["episode_cache_misses"], facts["episode_plans_made"]) == (3, 2, 2)


def test_the_memory_of_each_problem_is_its_own():
    env = _taxi()
    env.reset(seed=5)
    first = env.potential.current.potential
    first.max[frozenset({"taxi-at(c44)"})] = 3.0
    env.reset(seed=6)
    assert env.potential.current.potential is not first and not env.potential.current.potential.max
    env.reset(seed=5)
    assert env.potential.current.potential is first and first.max  # Fig. 1's Max is kept per problem
    env.potential.reset_memory()
    assert not first.max


def test_the_cache_is_bounded_least_recently_used_first():
    env = _taxi(cache_size=2)
    for seed in (5, 6, 7):  # three different start cases
        env.reset(seed=seed)
    pot = env.potential
    assert pot.cached_problems == 2 and pot.store.evictions == 1 and pot.plans_made == 3
    env.reset(seed=5)  # dropped, so planned again
    assert pot.plans_made == 4 and pot.misses == 4


def _starts(*seeds: int) -> list[ProblemSpec]:
    e = gym.make("Taxi-v4")
    return [taxi_problem(e.reset(seed=s)[0], {}) for s in seeds]


def test_precompute_then_refuse_to_plan():
    pot = EpisodePotential(taxi_problem, taxi_domain_path(), predicates=taxi_abstraction.predicates,
                           allow_planning=False, **FAST)
    assert pot.precompute(_starts(5, 6, 5)) == 2 and pot.plans_made == 2
    assert pot.precompute(_starts(5)) == 0
    env = planshape.ShapeReward(gym.make("Taxi-v4"), pot, 0.99, abstraction=taxi_abstraction, check_atoms=False)
    env.reset(seed=6)
    assert (pot.hits, pot.misses, pot.plans_made) == (0, 1, 2)
    with pytest.raises(ConfigurationError, match="not planned ahead and allow_planning=False"):
        env.reset(seed=7)


def test_precompute_refuses_more_problems_than_the_cache_holds():
    pot = EpisodePotential(taxi_problem, taxi_domain_path(), cache_size=1, **FAST)
    with pytest.raises(ConfigurationError, match="2 distinct problems .* cache_size is 1"):
        pot.precompute(_starts(5, 6))
    assert pot.plans_made == 0  # refused before planning anything


def test_copies_share_plans_but_not_memory_and_pickles_carry_the_plans():
    prepared = planshape.prepare_shaping(taxi_domain_path(), taxi_problem, abstraction=taxi_abstraction, gamma=0.99,
                                         precompute=_starts(5), **FAST)
    a, b = prepared.wrap(gym.make("Taxi-v4")), prepared.wrap(gym.make("Taxi-v4"))
    a.reset(seed=5)
    b.reset(seed=6)  # new to the store: planned once, for both copies
    a.reset(seed=6)
    assert a.potential.store is b.potential.store is prepared.potential.store
    assert (a.potential.plans_made, b.potential.plans_made, prepared.potential.store.plans_made) == (0, 1, 2)
    assert a.potential.current.plan is b.potential.current.plan
    assert a.potential.current.potential is not b.potential.current.potential
    deep = copy.deepcopy(a.potential)
    assert deep.store is a.potential.store and deep.current.potential is not a.potential.current.potential
    clone = pickle.loads(pickle.dumps(a.potential))
    assert clone.cached_problems == 2 and clone.current.plan == a.potential.current.plan
    assert clone.current.task.up_problem is None  # the UP problem stays behind
    z = a.potential.current.plan.states[3]
    a.potential.reset()
    clone.reset()
    assert clone(z) == a.potential(z) == 3.0


def test_start_state_and_calls_before_an_episode():
    pot = EpisodePotential(taxi_problem, taxi_domain_path(), **FAST)
    assert pot.start_state() is None and pot.info()["plan_step"] == -1
    with pytest.raises(ConfigurationError, match="call begin_episode"):
        pot(frozenset({"taxi-at(c00)"}))


def test_unknown_atoms_are_errors_against_the_episodes_task():
    def off_grid(obs, info):
        return [*taxi_abstraction.fn(obs, info), "taxi-at(c55)"]

    bad = Abstraction(off_grid, predicates=taxi_abstraction.predicates)
    env = shape_env(gym.make("Taxi-v4"), taxi_domain_path(), taxi_problem, abstraction=bad, gamma=0.99, **FAST)
    with pytest.raises(AbstractionError, match=r"'taxi-at\(c55\)'.*no object 'c55'"):
        env.reset(seed=0)
    env = shape_env(gym.make("Taxi-v4"), taxi_domain_path(), taxi_problem, abstraction=bad, gamma=0.99,
                    ignore_unknown_atoms=True, **FAST)
    with pytest.warns(UserWarning) as caught:
        _, info = env.reset(seed=0)
    messages = [str(w.message) for w in caught]
    assert any("ignoring atoms the episode's task does not know" in m for m in messages)
    assert any("unexpected ['taxi-at(c55)']" in m for m in messages)  # the wrapper's start check sees it too
    assert info["planshape"]["plan_step"] == 0


@pytest.mark.parametrize("kind", ["text", "path", "dict"])
def test_problem_functions_may_return_text_paths_and_dicts(kind, tmp_path):
    spec = taxi_problem_spec(2, 2, 0, 3)
    text = spec.to_pddl("taxi")
    (tmp_path / "p.pddl").write_text(text)
    answer = {"text": text, "path": tmp_path / "p.pddl",
              "dict": {"objects": dict(spec.objects), "init": spec.init, "goal": spec.goal}}[kind]
    pot = EpisodePotential(lambda obs, info: answer, taxi_domain_path(), **FAST)
    pot.begin_episode(0, {})
    pot.begin_episode(1, {})
    assert (pot.misses, pot.hits) == (1, 1) and pot.current.plan.length == 13


def test_a_problem_function_returning_something_else_is_named():
    pot = EpisodePotential(lambda obs, info: 42, taxi_domain_path(), **FAST)
    with pytest.raises(ConfigurationError, match="returned int 42"):
        pot.begin_episode(0, {})


def test_bad_arguments_fail_up_front():
    with pytest.raises(ConfigurationError, match="problem_fn must be a function"):
        EpisodePotential("not callable", taxi_domain_path())
    with pytest.raises(planshape.UnknownPlannerError):
        EpisodePotential(taxi_problem, taxi_domain_path(), planner="fast-downwrd")
    with pytest.raises(ConfigurationError, match="did you mean 'count_predicates'"):
        EpisodePotential(taxi_problem, taxi_domain_path(), potential="goal-count", count_predicate=["x"])
    with pytest.raises(ConfigurationError, match="cache_size must be a positive integer"):
        EpisodePotential(taxi_problem, taxi_domain_path(), cache_size=0)
    env = gym.make("Taxi-v4")
    kw = dict(abstraction=taxi_abstraction, gamma=0.99)
    with pytest.raises(ConfigurationError, match="not a loaded Task"):
        shape_env(env, planshape.load_task(FLAGS_DOMAIN, FLAGS_PROBLEM), taxi_problem, **kw)
    with pytest.raises(ConfigurationError, match="each episode is planned"):
        shape_env(env, taxi_domain_path(), taxi_problem, plan_file="x.plan", **kw)
    with pytest.raises(ConfigurationError, match="not a Potential object"):
        shape_env(env, taxi_domain_path(), taxi_problem, potential=planshape.PlanPotential([[]]), **kw)
    with pytest.raises(ConfigurationError, match="precompute= is for a problem function"):
        shape_env(env, taxi_domain_path(), pddl_path("taxi/problem.pddl"), precompute=[], **kw)


def test_a_combination_follows_the_episode_too():
    env = _taxi(potential={"plan": 1.0, "goal-count": 0.5})
    env.reset(seed=0)
    (w1, plan_pot), (w2, goals) = env.potential.current.potential.terms
    assert (w1, w2) == (1.0, 0.5) and goals.n_atoms == 1 and plan_pot.max_step == env.potential.current.plan.length


# ----------------------------------------------------------------------------- shape_env's inputs


def test_shape_env_takes_pddl_text_and_a_task(flags_task):
    env = shape_env(gym.make("planshape/FlagMaze-v0"), FLAGS_DOMAIN.read_text(), FLAGS_PROBLEM.read_text(),
                    abstraction=flag_maze_abstraction, gamma=0.99, planner="bfs")
    assert env.plan.length == 16 and env.task.goal == flags_task.goal
    env2 = shape_env(gym.make("planshape/FlagMaze-v0"), flags_task, abstraction=flag_maze_abstraction, gamma=0.99,
                     plan=env.plan)
    assert env2.task is flags_task and env2.plan.actions == env.plan.actions
    assert env2.potential.trajectory == env.potential.trajectory


def test_shape_env_replays_a_given_plan_on_its_task(flags_task):
    other = planshape.load_task(pddl_path("taxi/domain.pddl"), pddl_path("taxi/problem.pddl"))
    taxi_plan = planshape.solve(other, "bfs")
    with pytest.raises(PlanValidationError):
        shape_env(gym.make("planshape/FlagMaze-v0"), flags_task, abstraction=flag_maze_abstraction, gamma=0.99,
                  plan=taxi_plan)
    with pytest.raises(ConfigurationError, match="plan= or plan_file=, not both"):
        shape_env(gym.make("planshape/FlagMaze-v0"), flags_task, abstraction=flag_maze_abstraction, gamma=0.99,
                  plan=taxi_plan, plan_file="x.plan")


def test_the_docs_examples_run(capsys):
    import re

    from paths import ROOT

    page = (ROOT / "docs" / "episode-problems.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", page, flags=re.S)
    # The shape_env example, PDDL text and plan=; the 300-problem precompute, the spawned
    # workers, the measurement and revision in vec envs are run by the tests of their own (the
    # study; tests/test_docs.py).
    runnable = [b for b in blocks if not any(k in b for k in ("precompute(taxi_problems())", "SubprocVecEnv",
                                                             "run_taxi", "DummyVecEnv"))]
    assert len(runnable) == 3
    namespace: dict = {}
    for block in runnable:
        exec(block, namespace)
    length, misses = capsys.readouterr().out.split()  # printed by the first example
    assert int(misses) == 1 and int(length) > 0
    assert namespace["env"].plan == namespace["plan"] and namespace["plan"].length == 13


def test_a_problem_function_that_ignores_the_episode_is_warned_about():
    # start_state() is the episode's plan's first state, so ShapeReward's reset check sees a
    # problem function that returns a fixed start case.
    env = shape_env(gym.make("Taxi-v4"), taxi_domain_path(), lambda obs, info: taxi_problem_spec(2, 2, 0, 3),
                    abstraction=taxi_abstraction, gamma=0.99, **FAST)
    obs, _ = gym.make("Taxi-v4").reset(seed=0)
    assert taxi_problem(obs, {}) != taxi_problem_spec(2, 2, 0, 3)
    with pytest.warns(UserWarning, match="not the plan's start state"):
        env.reset(seed=0)
    assert env.start_matched is False
    assert env.potential.start_state() == frozenset({"taxi-at(c22)", "passenger-at(c00)"})
