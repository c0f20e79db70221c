from collections import deque

import pytest
import unified_planning.io as up_io

from planshape.envs import PAIRS, Pair, get_pair, load_map
from planshape.envs.flag_maze import FlagMazeEnv, flag_maze_abstraction
from planshape.errors import ConfigurationError
from planshape.planning import load_task
from planshape.potentials import enumerate_abstract_states
from planshape.resources import pddl_path


@pytest.fixture(scope="module")
def up_env():
    from unified_planning.shortcuts import get_environment

    env = get_environment()
    env.credits_stream = None
    return env


_PARSED = {}


def parse(domain, problem):
    key = (domain, problem)
    if key not in _PARSED:
        _PARSED[key] = up_io.PDDLReader().parse_problem(str(pddl_path(domain)), str(pddl_path(problem)))
    return _PARSED[key]


def true_facts(problem, fluent):
    out = set()
    for k, v in problem.initial_values.items():
        if k.fluent().name == fluent and v.bool_constant_value():
            out.add(tuple(str(a.object().name).lower() for a in k.args))
    return out


def replay(problem, plan_file):
    from unified_planning.shortcuts import SequentialSimulator

    plan = up_io.PDDLReader().parse_plan(problem, str(pddl_path(plan_file)))
    with SequentialSimulator(problem) as sim:
        state = sim.get_initial_state()
        for i, action in enumerate(plan.actions, start=1):
            assert sim.is_applicable(state, action), f"step {i}: {action} not applicable"
            state = sim.apply(state, action)
        return plan, sim.is_goal(state)


def reachable_abstract_states(problem):
    """(area, taken flags) reachable under MOVE and TAKE, from the problem's rigid facts."""
    next_to = true_facts(problem, "next-to")
    flag_in = true_facts(problem, "flag-in")
    (start,) = true_facts(problem, "robot-in")
    s0 = (start[0], frozenset())
    seen, queue = {s0}, deque([s0])
    while queue:
        area, taken = queue.popleft()
        succ = [(b, taken) for a, b in next_to if a == area]
        succ += [(area, taken | {f}) for f, a in flag_in if a == area and f not in taken]
        for s in succ:
            if s not in seen:
                seen.add(s)
                queue.append(s)
    return {frozenset({f"robot-in({a})"} | {f"taken({f})" for f in t}) for a, t in seen}


def reachable_low_level_abstractions(env):
    obs0, info0 = env.reset(seed=0)
    seen, queue = {obs0}, deque([obs0])
    while queue:
        obs = queue.popleft()
        cell, mask = env.decode(obs)
        if cell == env.goal_cell:
            continue
        for nxt in env.next_cell[cell]:
            o = env.encode(nxt, mask | (0 if env.flag_of_cell[nxt] < 0 else 1 << int(env.flag_of_cell[nxt])))
            if o not in seen:
                seen.add(o)
                queue.append(o)
    return {flag_maze_abstraction(o, env.info_of(o)) for o in seen}


def test_pairs_table():
    assert list(PAIRS) == ["correct", "correct-alt1", "correct-alt2", "plan-too-long", "impossible-transition",
                           "missing-goal", "wrong-sequence"]
    assert get_pair("correct") == Pair(
        name="correct",
        map_name="correct",
        domain="flags/domain.pddl",
        problem="flags/problem.pddl",
        plan_file="flags/plans/fig5.plan",
        env_id="planshape/FlagMaze-v0",
        description=get_pair("correct").description,
    )
    assert get_pair("impossible-transition").map_name == "correct"
    assert get_pair("wrong-sequence").env_id == "planshape/FlagMaze-WrongSequence-v0"
    assert get_pair("correct-alt2").env_id == "planshape/FlagMaze-Alt2-v0"
    with pytest.raises(ConfigurationError, match="'nope'.*correct, correct-alt1, correct-alt2, plan-too-long"):
        get_pair("nope")
    with pytest.raises(AttributeError):
        get_pair("correct").name = "x"


@pytest.mark.parametrize("name", list(PAIRS))
def test_pair_files_exist_and_parse(up_env, name):
    pair = get_pair(name)
    load_map(pair.map_name)
    problem = parse(pair.domain, pair.problem)
    assert problem.kind is not None
    if pair.plan_file is not None:
        plan, at_goal = replay(problem, pair.plan_file)
        assert at_goal


def test_wrong_sequence_plan(up_env):
    pair = get_pair("wrong-sequence")
    plan, at_goal = replay(parse(pair.domain, pair.problem), pair.plan_file)
    assert at_goal
    takes = [str(a.actual_parameters[0]).lower() for a in plan.actions if a.action.name == "take"]
    assert takes == ["flagb", "flaga", "flagc", "flage", "flagf", "flagd"]


def test_missing_goal_problem(up_env):
    problem = parse("flags/domain.pddl", "flags/problem-missing-goal.pddl")
    goals = str(problem.goals).lower()
    assert "taken(flaga)" in goals and "flagb" not in goals
    assert ("flagb", "roomb") in true_facts(problem, "flag-in")


@pytest.mark.parametrize(
    ("name", "world_extra", "knowledge_extra"),
    [
        ("correct", set(), set()),
        ("correct-alt1", set(), set()),
        ("correct-alt2", set(), set()),
        ("plan-too-long", {("roomb", "roome"), ("roome", "roomb")}, set()),
        ("impossible-transition", set(), {("roomb", "roome"), ("roome", "roomb")}),
        ("missing-goal", set(), set()),
        ("wrong-sequence", set(), set()),
    ],
)
def test_area_adjacency_against_knowledge(up_env, name, world_extra, knowledge_extra):
    """The env's area graph (from its own next_cell) against the knowledge's next-to facts."""
    pair = get_pair(name)
    world = set(FlagMazeEnv(map_name=pair.map_name).map.area_adjacency())
    knowledge = true_facts(parse(pair.domain, pair.problem), "next-to")
    assert world - knowledge == world_extra
    assert knowledge - world == knowledge_extra


@pytest.mark.parametrize("name", list(PAIRS))
def test_flags_and_start_against_knowledge(up_env, name):
    pair = get_pair(name)
    m = load_map(pair.map_name)
    problem = parse(pair.domain, pair.problem)
    flag_in = {(m.flag_names[i], m.area_names[m.area_of_cell[m.cell(*f.position)]]) for i, f in enumerate(m.flags)}
    assert flag_in == true_facts(problem, "flag-in")
    assert true_facts(problem, "robot-in") == {(m.area_names[m.area_of_cell[m.start_cell]],)}
    goal_area = m.area_names[m.area_of_cell[m.goal_cell]]
    assert f"robot-in({goal_area})" in str(problem.goals).lower()


def test_low_level_abstractions_within_abstract_space_independent(up_env):
    pair = get_pair("correct")
    abstract = reachable_abstract_states(parse(pair.domain, pair.problem))
    assert len(abstract) == 448
    low = reachable_low_level_abstractions(FlagMazeEnv(map_name=pair.map_name))
    assert low <= abstract
    assert len(low) == 448  # every abstract state is realised in the maze


@pytest.mark.parametrize("name", ["correct", "correct-alt1", "correct-alt2"])
def test_low_level_abstractions_within_enumerated_abstract_space(name):
    """Against the enumeration the abstract-MDP potentials use (the other reconstructions realise all of it too)."""
    pair = get_pair(name)
    task = load_task(pddl_path(pair.domain), pddl_path(pair.problem))
    states = {frozenset(s) for s in enumerate_abstract_states(task, predicates=flag_maze_abstraction.predicates)}
    assert len(states) == 448
    low = reachable_low_level_abstractions(FlagMazeEnv(map_name=pair.map_name))
    assert low <= states
    assert low == states
