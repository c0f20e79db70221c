import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import planshape
from corridor_env import Corridor, corridor_atoms
from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape import (
    POTENTIALS,
    Abstraction,
    AbstractionError,
    ConfigurationError,
    ShapeReward,
    StateLimitError,
    build_potential,
    shape_env,
    solve,
)
from planshape.envs import flag_maze_abstraction
from planshape.potentials import PlanPotential, enumerate_abstract_states

ABS = Abstraction(corridor_atoms, predicates=["in", "has-key"])


def _optimal_policy(gamma, phi=None):
    """Value iteration on the corridor with reward R + γΦ(s') − Φ(s), Φ(terminal) = 0."""
    states = [(c, k) for c in range(6) for k in (0, 1)]
    q = {(s, a): 0.0 for s in states for a in (0, 1)}
    for _ in range(500):
        new = {}
        for s in states:
            for a in (0, 1):
                c2, k2, r, done = Corridor.transition(*s, a)
                if phi is not None:
                    r = r + gamma * (0.0 if done else phi[(c2, k2)]) - phi[s]
                new[(s, a)] = r + (0.0 if done else gamma * max(q[((c2, k2), b)] for b in (0, 1)))
        q = new
    return {s: int(np.argmax([q[(s, 0)], q[(s, 1)]])) for s in states if s[0] != 0}


@pytest.mark.parametrize("name", list(POTENTIALS))
def test_static_potentials_keep_the_optimal_policy(corridor_task, name):
    plan = solve(corridor_task, "bfs")
    extra = {"end_atoms": ["in(left)"], "count_predicates": ["has-key"]} if name == "mdp-return" else {}
    pot = build_potential(name, corridor_task, plan, scale=3.0, predicates=ABS.predicates, **extra)
    if not pot.is_static:
        pytest.skip(f"{name} has memory (Fig. 1); Ng et al.'s guarantee is for static potentials")
    phi = {(c, k): pot(ABS(None, {"cell": c, "key": k})) for c in range(6) for k in (0, 1)}
    assert len(set(phi.values())) > 1  # the potential is not constant, so the test can fail
    gamma = 0.9
    assert _optimal_policy(gamma, phi) == _optimal_policy(gamma)


def test_value_iteration_checker_detects_a_non_potential_bonus():
    # Guard: a reward bonus that is not potential-based changes the optimal policy here.
    gamma = 0.9
    bonus = {(c, k): (5.0 if c == 1 else 0.0) for c in range(6) for k in (0, 1)}
    states = [(c, k) for c in range(6) for k in (0, 1)]
    q = {(s, a): 0.0 for s in states for a in (0, 1)}
    for _ in range(300):
        q = {(s, a): (lambda c2, k2, r, d: r + bonus[(c2, k2)] + (0 if d else gamma * max(q[((c2, k2), b)]
                                                                                            for b in (0, 1))))(
            *Corridor.transition(*s, a)) for s in states for a in (0, 1)}
    policy = {s: int(np.argmax([q[(s, 0)], q[(s, 1)]])) for s in states if s[0] != 0}
    assert policy != _optimal_policy(gamma)


def _flag_env(potential="plan", **kw):
    env = gym.make("planshape/FlagMaze-v0")
    return shape_env(env, FLAGS_DOMAIN, FLAGS_PROBLEM, abstraction=flag_maze_abstraction, gamma=0.99,
                     plan_file=FIG5, potential=potential, **kw)


def _route_to_goal(maze):
    from collections import deque

    parent = {maze.start_cell: None}
    queue = deque([maze.start_cell])
    while queue:
        c = queue.popleft()
        for a, n in enumerate(maze.next_cell[c]):
            n = int(n)
            if n not in parent:
                parent[n] = (c, a)
                queue.append(n)
    route, c = [], maze.goal_cell
    while parent[c] is not None:
        c, a = parent[c]
        route.append(a)
    return route[::-1]


@pytest.mark.parametrize("zero_terminal", [True, False])
@pytest.mark.parametrize("ending", ["terminated", "truncated"])
def test_shaping_telescopes(zero_terminal, ending):
    gamma = 0.99
    env = gym.make("planshape/FlagMaze-v0", max_episode_steps=10_000 if ending == "terminated" else 40)
    env = shape_env(env, FLAGS_DOMAIN, FLAGS_PROBLEM, abstraction=flag_maze_abstraction, gamma=gamma,
                    plan_file=FIG5, potential="composed", scale=2.0, count_predicates=["taken"],
                    zero_terminal=zero_terminal)
    # S -> G by the shortest route (BFS on the env's own transitions); a random walk for truncation.
    route = _route_to_goal(env.unwrapped) if ending == "terminated" else list(
        np.random.default_rng(1).integers(0, 8, 40))
    _, info = env.reset(seed=0)
    phi0 = info["planshape"]["potential"]
    total, discount, phis = 0.0, 1.0, [phi0]
    for a in route:
        _, r, term, trunc, info = env.step(int(a))
        total += discount * info["planshape"]["shaping"]
        assert r == info["planshape"]["env_reward"] + info["planshape"]["shaping"]
        phis.append(info["planshape"]["potential"])
        discount *= gamma
        if term or trunc:
            break
    assert (term if ending == "terminated" else trunc)
    last = 0.0 if (term and zero_terminal) else phis[-1]
    assert total == pytest.approx(discount * last - phi0, abs=1e-9)
    if ending == "terminated":
        assert len(route) == 8
        assert info["planshape"]["env_reward"] == 100.0 * len(info["flags"])


def test_fig1_dynamics_through_the_wrapper_across_episodes():
    env = _flag_env(scale=1.0)
    # Episode 1: hallA (step 0) -> hallB (step 1) via the door (5,5)/(5,6), then up into roomA via (3,6)/(3,5).
    _, info = env.reset(seed=0)
    assert info["planshape"]["potential"] == 0 and info["planshape"]["plan_step"] == 0
    for a in [2]:  # E: (5,4) -> (5,5)
        _, _, _, _, info = env.step(a)
    _, _, _, _, info = env.step(2)  # (5,6): hallB
    assert info["area"] == "hallB" and info["planshape"]["plan_step"] == 1 and info["planshape"]["potential"] == 1
    for a in [0, 0]:  # N, N: (3,6)
        _, _, _, _, info = env.step(a)
    _, _, _, _, info = env.step(6)  # W through the door to (3,5): roomA, no flags: not a plan state
    assert info["area"] == "roomA" and info["planshape"]["plan_step"] == -1
    assert info["planshape"]["potential"] == 1  # last = 1 > Max = 0: Max(roomA, {}) = 1
    pot = env.potential
    key = frozenset({"robot-in(rooma)"})
    assert pot.max[key] == 1
    # Episode 2: straight into roomA through (4,4)/(3,4): Max(roomA) = 1 > last = 0.
    _, info = env.reset()
    assert info["planshape"]["potential"] == 0
    _, _, _, _, info = env.step(0)  # N: (4,4) still hallA
    _, r, _, _, info = env.step(0)  # N: (3,4) roomA
    assert info["area"] == "roomA" and info["planshape"]["potential"] == 1
    assert info["planshape"]["shaping"] == pytest.approx(0.99 * 1 - 0)
    assert pot.last == 1


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped")
def test_check_env_and_vector_env():
    env = _flag_env(scale="auto", max_return=600)
    check_env(env.unwrapped)
    check_env(env, skip_render_check=True)
    vec = gym.vector.SyncVectorEnv([lambda: _flag_env(scale="auto", max_return=600) for _ in range(2)])
    obs, infos = vec.reset(seed=[1, 2])
    obs, rewards, term, trunc, infos = vec.step(np.array([2, 2]))
    assert rewards.shape == (2,)
    assert "shaping" in infos["planshape"]


def test_spec_records_constructor_args():
    env = _flag_env()
    wrappers = env.spec.additional_wrappers
    assert wrappers[-1].name == "ShapeReward"
    assert wrappers[-1].kwargs["gamma"] == 0.99
    again = gym.make(env.spec)
    assert isinstance(again, ShapeReward)


def test_mdp_enumeration_on_flags(flags_task):
    space = enumerate_abstract_states(flags_task, predicates=["robot-in", "taken"])
    assert len(space) == 448
    pot = build_potential("mdp", flags_task, scale=2.5, predicates=["robot-in", "taken"])
    goal = frozenset({"robot-in(roomd)"} | {f"taken(flag{x})" for x in "abcdef"})
    assert pot(goal) == 16 * 2.5
    assert pot(frozenset({"robot-in(halla)"})) == 0
    with pytest.raises(StateLimitError, match="more than 100 states"):
        enumerate_abstract_states(flags_task, max_states=100)


def test_mdp_return_values(flags_task):
    preds = ["robot-in", "taken"]
    pot = build_potential("mdp-return", flags_task, scale="auto", max_return=600, predicates=preds,
                          end_atoms=["robot-in(roomd)"], count_predicates=["taken"], reward_per_atom=100.0)
    everything = frozenset({"robot-in(roomd)"} | {f"taken(flag{x})" for x in "abcdef"})
    assert pot(everything) == 600 and pot.scale == 1.0
    # From z0 the best is to collect all six flags in 16 abstract steps, then end: 0.99**16 * 600.
    assert pot(frozenset({"robot-in(halla)"})) == pytest.approx(0.99**16 * 600)
    # Ending at once with flag D only (100) is worse than going on from roomD.
    assert pot(frozenset({"robot-in(roomd)", "taken(flagd)"})) > 100
    with pytest.raises(ConfigurationError, match="end_atoms"):
        build_potential("mdp-return", flags_task, predicates=preds)


def test_mdp_path_is_a_valid_optimal_plan(flags_task):
    pot = build_potential("mdp-path", flags_task, scale="auto", max_return=600, predicates=["robot-in", "taken"])
    from planshape.planning import make_plan

    plan = make_plan(flags_task, pot.actions, backend="mdp", status="optimal", wall_time=0)
    assert plan.length == 16
    assert pot.scale == 600 / 16


def test_auto_scale(flags_task, fig5_plan):
    preds = ["robot-in", "taken"]
    assert build_potential("plan", flags_task, fig5_plan, scale="auto", max_return=600).scale == 37.5
    gc = build_potential("goal-count", flags_task, scale="auto", max_return=600, count_predicates=["taken"],
                         predicates=preds)
    assert gc.scale == 100 and gc(frozenset({"taken(flaga)", "robot-in(roomd)"})) == 100
    comp = build_potential("composed", flags_task, fig5_plan, scale="auto", max_return=600,
                           count_predicates=["taken"], predicates=preds)
    assert [p.scale for _, p in comp.terms] == [600 / 22, 600 / 22]
    with pytest.raises(ConfigurationError, match="max_return"):
        build_potential("plan", flags_task, fig5_plan, scale="auto")


def test_weighted_combination_and_potential_object(flags_task, fig5_plan):
    env = _flag_env(potential={"plan": 1.0, "goal-count": 0.5}, count_predicates=["taken"])
    assert len(env.potential.terms) == 2
    pot = PlanPotential(fig5_plan.states, predicates=["robot-in", "taken"])
    env2 = _flag_env(potential=pot)
    assert env2.potential is pot


def test_combination_gives_each_potential_its_options_and_refuses_the_rest():
    env = _flag_env(potential={"plan": 1.0, "goal-count": 0.5}, count_predicates=["taken"])
    (_, plan), (_, goals) = env.potential.terms
    assert goals.n_atoms == 6  # only the taken(...) goal atoms are counted, not robot-in(roomd)
    with pytest.raises(ConfigurationError, match=r"count_predicate'.*their options are: count_predicates"):
        _flag_env(potential={"plan": 1.0, "goal-count": 0.5}, count_predicate=["taken"])
    with pytest.raises(ConfigurationError, match="did you mean 'count_predicates'"):
        _flag_env(potential="goal-count", count_predicate=["taken"])
    with pytest.raises(ConfigurationError, match="does not take option 'count_predicates'"):
        _flag_env(potential="plan", count_predicates=["taken"])


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped")
def test_shape_env_on_frozenlake_from_gymnasium():
    from planshape.resources import pddl_path

    env = gym.make("FrozenLake-v1", is_slippery=False)
    rows = Abstraction(lambda obs, info: [("at", f"row{int(obs) // 4}")], predicates=["at"])
    env = shape_env(env, pddl_path("frozenlake/domain.pddl"), pddl_path("frozenlake/problem.pddl"),
                    abstraction=rows, gamma=0.95, planner="fast-downward-opt")
    assert env.plan.length == 3
    env.reset(seed=0)
    _, r, _, _, info = env.step(1)  # down: row 1, plan step 1
    assert info["planshape"]["plan_step"] == 1 and r == pytest.approx(0.95 * 1 - 0)
    check_env(env, skip_render_check=True)


def test_unknown_atoms_are_errors_with_closest_match():
    env = gym.make("planshape/FlagMaze-v0")
    typo = Abstraction(lambda o, i: ["robot-in(roomZ)"], predicates=["robot-in"])
    env = shape_env(env, FLAGS_DOMAIN, FLAGS_PROBLEM, abstraction=typo, gamma=0.99, plan_file=FIG5)
    with pytest.raises(AbstractionError, match=r"'robot-in\(roomz\)'.*no object 'roomz' \(did you mean 'room"):
        env.reset()
    undeclared = Abstraction(lambda o, i: ["robot-in(halla)", "taken(flaga)"], predicates=["robot-in"])
    env = shape_env(gym.make("planshape/FlagMaze-v0"), FLAGS_DOMAIN, FLAGS_PROBLEM, abstraction=undeclared,
                    gamma=0.99, plan_file=FIG5)
    with pytest.raises(AbstractionError, match="not one the abstraction declared"):
        env.reset()
    with pytest.raises(AbstractionError, match="does not define"):
        shape_env(gym.make("planshape/FlagMaze-v0"), FLAGS_DOMAIN, FLAGS_PROBLEM, gamma=0.99, plan_file=FIG5,
                  abstraction=Abstraction(lambda o, i: [], predicates=["robot-at"]))


def test_ignore_unknown_atoms_warns_once():
    extra = Abstraction(lambda o, i: [f"robot-in({i['area']})", "robot-in(attic)"], predicates=["robot-in"])
    env = shape_env(gym.make("planshape/FlagMaze-v0"), FLAGS_DOMAIN, FLAGS_PROBLEM, abstraction=extra, gamma=0.99,
                    plan_file=FIG5, ignore_unknown_atoms=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _, info = env.reset(seed=0)
        for _ in range(3):
            env.step(2)
    assert len([w for w in caught if "ignoring atoms" in str(w.message)]) == 1
    assert info["planshape"]["abstract_state"] == {"robot-in(halla)"}


@pytest.mark.parametrize("gamma", [0, 1.5, "0.99", None, True])
def test_gamma_is_validated(gamma):
    with pytest.raises(ConfigurationError, match="gamma"):
        ShapeReward(gym.make("planshape/FlagMaze-v0"), PlanPotential([{"a()"}]), gamma,
                    abstraction=flag_maze_abstraction)


def test_bad_potential_arguments():
    with pytest.raises(ConfigurationError, match="did you mean 'plan'"):
        _flag_env(potential="plna")
    with pytest.raises(ConfigurationError, match="Potential"):
        ShapeReward(gym.make("planshape/FlagMaze-v0"), "plan", 0.99, abstraction=flag_maze_abstraction)
    with pytest.raises(ConfigurationError, match="weighted combination"):
        _flag_env(potential=[("plan", 1.0)])
    with pytest.raises(ConfigurationError, match="gymnasium.Env"):
        shape_env("not an env", FLAGS_DOMAIN, FLAGS_PROBLEM, abstraction=flag_maze_abstraction, gamma=0.9)


def test_from_info_helper():
    abst = planshape.from_info(robot_in="area", taken="flags")
    atoms = abst(None, {"area": "roomB", "flags": ("flagE", "flagF")})
    assert atoms == {"robot-in(roomb)", "taken(flage)", "taken(flagf)"}
    assert abst.predicates == {"robot-in", "taken"}
    with pytest.raises(ConfigurationError, match="no key 'area'"):
        abst(None, {})
