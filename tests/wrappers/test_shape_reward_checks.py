"""No silent Φ ≡ 0: what ShapeReward refuses or warns about, its info namespace, and the learners' discount check."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit

import planshape
from corridor_env import Corridor, corridor_atoms
from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape import Abstraction, AbstractionError, ConfigurationError, PlanPotential, ShapeReward, WeightedSum
from planshape.agents import Sarsa, train
from planshape.envs import flag_maze_abstraction
from planshape.potentials import Potential

PREDS = ("robot-in", "taken")


@pytest.fixture(scope="module")
def corridor_plan(corridor_task):
    plan = planshape.solve(corridor_task, "bfs")
    assert corridor_task.is_goal(plan.states[-1])  # replayed to the goal
    return plan


def _plan_potential(task, plan, predicates=PREDS):
    return planshape.build_potential("plan", task, plan, predicates=predicates)


# ------------------------------------------------------------------------------------------- refused


def test_an_abstraction_of_static_predicates_only_is_refused(flags_task, fig5_plan):
    static = Abstraction(lambda o, i: ["next-to(halla,hallb)"], predicates=["next-to"])
    with pytest.raises(AbstractionError, match=r"only predicates that no action .* changes \(\['next-to'\]\).*"
                                               r"fluent predicates: \['flag-in', 'robot-in', 'taken'\]"):
        ShapeReward(gym.make("planshape/FlagMaze-v0"), _plan_potential(flags_task, fig5_plan, ["next-to"]), 0.99,
                    abstraction=static, task=flags_task)
    with pytest.raises(AbstractionError, match="only predicates that no action"):
        planshape.shape_env(gym.make("planshape/FlagMaze-v0"), FLAGS_DOMAIN, FLAGS_PROBLEM, abstraction=static,
                            gamma=0.99, plan_file=FIG5)
    # One fluent predicate among static ones is enough.
    mixed = Abstraction(flag_maze_abstraction.fn, predicates=["robot-in", "taken", "next-to"])
    ShapeReward(gym.make("planshape/FlagMaze-v0"), _plan_potential(flags_task, fig5_plan), 0.99, abstraction=mixed,
                task=flags_task)


def test_a_plan_potential_without_a_task_is_refused(flags_task, fig5_plan):
    pot = _plan_potential(flags_task, fig5_plan)
    with pytest.raises(ConfigurationError, match=r"follows a plan.*pass task=.*check_atoms=False"):
        ShapeReward(gym.make("planshape/FlagMaze-v0"), pot, 0.99, abstraction=flag_maze_abstraction)
    composed = WeightedSum([(1.0, pot), (0.5, planshape.build_potential("goal-count", flags_task, predicates=PREDS))])
    with pytest.raises(ConfigurationError, match="follows a plan"):
        ShapeReward(gym.make("planshape/FlagMaze-v0"), composed, 0.99, abstraction=flag_maze_abstraction)


def test_check_atoms_false_is_the_explicit_opt_out(flags_task, fig5_plan):
    pot = PlanPotential(fig5_plan.states, predicates=PREDS)
    env = ShapeReward(gym.make("planshape/FlagMaze-v0"), pot, 0.99, abstraction=flag_maze_abstraction,
                      check_atoms=False)
    _, info = env.reset(seed=0)
    assert info["planshape"]["plan_step"] == 0
    with pytest.raises(ConfigurationError, match="check_atoms=False is for running without a task"):
        ShapeReward(gym.make("planshape/FlagMaze-v0"), pot, 0.99, abstraction=flag_maze_abstraction,
                    task=flags_task, check_atoms=False)
    with pytest.raises(ConfigurationError, match="check_atoms must be True or False, got 'no'"):
        ShapeReward(gym.make("planshape/FlagMaze-v0"), pot, 0.99, abstraction=flag_maze_abstraction,
                    check_atoms="no")


def test_a_potential_without_a_plan_needs_no_task(flags_task):
    goals = planshape.build_potential("goal-count", flags_task, predicates=PREDS, count_predicates=["taken"])
    env = ShapeReward(gym.make("planshape/FlagMaze-v0"), goals, 0.99, abstraction=flag_maze_abstraction)
    env.reset(seed=0)
    assert goals.start_state() is None and env.start_matched is None


def test_a_task_that_is_not_a_task_is_refused(flags_task):
    goals = planshape.build_potential("goal-count", flags_task, predicates=PREDS)
    with pytest.raises(ConfigurationError, match="task must be a planshape Task"):
        ShapeReward(gym.make("planshape/FlagMaze-v0"), goals, 0.99, abstraction=flag_maze_abstraction,
                    task="pddl/flags/problem.pddl")


def test_misspelt_options_on_the_shape_env_path_are_refused():
    with pytest.raises(ConfigurationError, match=r"has no option 'scael'"):
        planshape.shape_env(gym.make("planshape/FlagMaze-v0"), FLAGS_DOMAIN, FLAGS_PROBLEM,
                            abstraction=flag_maze_abstraction, gamma=0.99, plan_file=FIG5, scael=2.0)
    with pytest.raises(ConfigurationError, match=r"did you mean 'step_values'"):
        planshape.shape_env(gym.make("planshape/FlagMaze-v0"), FLAGS_DOMAIN, FLAGS_PROBLEM,
                            abstraction=flag_maze_abstraction, gamma=0.99, plan_file=FIG5, step_value=[0] * 17)


# ------------------------------------------------------------------------------------ start state


def test_start_state_of_potentials(flags_task, fig5_plan):
    pot = _plan_potential(flags_task, fig5_plan)
    assert pot.start_state() == {"robot-in(halla)"}  # z0 on the potential's predicates
    assert pot.start_state() < fig5_plan.states[0]  # which the plan's z0 (with flag-in atoms) contains
    goals = planshape.build_potential("goal-count", flags_task, predicates=PREDS)
    assert goals.start_state() is None
    assert WeightedSum([(1.0, goals), (1.0, pot)]).start_state() == pot.start_state()
    assert WeightedSum([(1.0, goals)]).start_state() is None


def test_a_fluent_the_abstraction_never_reports_warns_once_at_reset(corridor_task, corridor_plan):
    # No predicates declared: states are compared on every fluent, but the abstraction never reports key-in(right),
    # which holds in the problem's :init, so z0 never matches.
    pot = planshape.build_potential("plan", corridor_task, corridor_plan)
    env = ShapeReward(TimeLimit(Corridor(), 20), pot, 0.9, abstraction=corridor_atoms, task=corridor_task)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for seed in range(3):
            _, info = env.reset(seed=seed)
            assert env.start_matched is False
    starts = [w for w in caught if "not the plan's start state" in str(w.message)]
    assert len(starts) == 1 and starts[0].category is UserWarning
    message = str(starts[0].message)
    assert "['in(left)']" in message and "['in(left)', 'key-in(right)']" in message
    assert "missing ['key-in(right)']" in message and ":init" in message
    assert info["planshape"]["plan_step"] == -1


def test_a_reset_onto_a_later_plan_state_says_so(corridor_task, corridor_plan):
    # A MiniGrid agent may spawn facing the key: on the plan, but past its start. The warning must not say "off".
    preds = ["in", "has-key"]
    z0 = frozenset({"in(left)"})
    pot = PlanPotential([frozenset({"in(right)"}), z0, frozenset({"in(left)", "has-key()"})], predicates=preds)
    env = ShapeReward(TimeLimit(Corridor(), 20), pot, 0.9, abstraction=Abstraction(corridor_atoms, predicates=preds),
                      check_atoms=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _, info = env.reset(seed=0)
    (start,) = [str(w.message) for w in caught if "not the plan's start state" in str(w.message)]
    assert info["planshape"]["plan_step"] == 1
    assert "the episode starts at plan step 1" in start and "off the plan" not in start


def test_a_matching_start_does_not_warn(corridor_task, corridor_plan):
    pot = planshape.build_potential("plan", corridor_task, corridor_plan, predicates=["in", "has-key"])
    env = ShapeReward(TimeLimit(Corridor(), 20), pot, 0.9,
                      abstraction=Abstraction(corridor_atoms, predicates=["in", "has-key"]), task=corridor_task)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, info = env.reset(seed=0)
    assert env.start_matched is True and info["planshape"]["plan_step"] == 0


# ----------------------------------------------------------------------------------- info namespace


def _flag_env():
    return planshape.shape_env(gym.make("planshape/FlagMaze-v0"), FLAGS_DOMAIN, FLAGS_PROBLEM,
                               abstraction=flag_maze_abstraction, gamma=0.99, plan_file=FIG5)


class KeepInfos(gym.Wrapper):
    """Keeps the info dicts the env returned, to see whether an outer wrapper changes them."""

    def __init__(self, env):
        super().__init__(env)
        self.infos = []

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.infos.append(info)
        return obs, info

    def step(self, action):
        out = self.env.step(action)
        self.infos.append(out[4])
        return out


def test_facts_are_in_one_key_and_the_envs_info_is_left_alone(flags_task, fig5_plan):
    inner = KeepInfos(gym.make("planshape/FlagMaze-v0"))
    env = ShapeReward(inner, _plan_potential(flags_task, fig5_plan), 0.99, abstraction=flag_maze_abstraction,
                      task=flags_task)
    _, info0 = env.reset(seed=0)
    assert set(info0["planshape"]) == {"potential", "abstract_state", "plan_step"}
    _, r1, _, _, info1 = env.step(2)
    _, r2, _, _, info2 = env.step(2)
    assert set(info2) == set(inner.infos[-1]) | {"planshape"}  # the env's own keys, unchanged, and one more
    assert all("planshape" not in i for i in inner.infos)
    assert set(info2["planshape"]) == {"env_reward", "shaping", "potential", "abstract_state", "plan_step"}
    assert info1["planshape"]["plan_step"] == 0 and info2["planshape"]["plan_step"] == 1  # earlier infos kept
    assert r2 == info2["planshape"]["env_reward"] + info2["planshape"]["shaping"]


def test_an_info_that_already_has_the_key_is_an_error():
    twice = ShapeReward(_flag_env(), PlanPotential([{"robot-in(halla)"}], predicates=["robot-in"]), 0.99,
                        abstraction=flag_maze_abstraction, check_atoms=False)
    with pytest.raises(ConfigurationError, match="already has a 'planshape' key.*shaped twice"):
        twice.reset(seed=0)


class SameDict(Potential):
    """A potential whose info() hands back one dict every time."""

    def __init__(self):
        self.facts = {"calls": 0}

    def __call__(self, z):
        self.facts["calls"] += 1
        return float(len(z))

    def info(self):
        return self.facts


def test_a_potential_that_returns_the_same_info_dict_does_not_change_earlier_infos():
    pot = SameDict()
    env = ShapeReward(gym.make("planshape/FlagMaze-v0"), pot, 0.99, abstraction=flag_maze_abstraction)
    env.reset(seed=0)
    infos = [env.step(2)[4] for _ in range(3)]
    assert [i["planshape"]["calls"] for i in infos] == [2, 3, 4]
    assert "env_reward" not in pot.facts  # the wrapper wrote into copies


# ------------------------------------------------------------------------------------ discount check


def test_training_with_another_discount_warns_once(flags_task, fig5_plan):
    env = TimeLimit(_flag_env(), 300)  # the ShapeReward is found inside other wrappers
    agent = Sarsa(env.observation_space.n, env.action_space.n, gamma=0.9, rng=np.random.default_rng(0))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        train(env, agent, 3, seed=0)
    mismatch = [w for w in caught if "discounts with gamma=0.9" in str(w.message)]
    assert len(mismatch) == 1 and "gamma=0.99" in str(mismatch[0].message)
    same = Sarsa(env.observation_space.n, env.action_space.n, gamma=0.99, rng=np.random.default_rng(0))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = train(env, same, 3, seed=0)
    assert not [w for w in caught if "discounts with" in str(w.message)]
    assert not np.array_equal(result.env_return, result.shaped_return)  # the env's own reward is read from info
