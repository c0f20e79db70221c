"""Knowledge revision (planshape.planning.revision) on real PDDL: the flag maze and a 1-D corridor."""

from __future__ import annotations

from pathlib import Path

import pytest

from planshape.errors import ConfigurationError
from planshape.planning import get_backend, load_task, solve
from planshape.planning.revision import (
    DEFAULT_ATTEMPTS,
    EndStats,
    Revision,
    TransitionLog,
    explain,
    goal_proposals,
    problem_text,
    proposals,
    refuted,
    replan,
    revise,
    revised_task,
    write_problem,
)

ROOT = Path(__file__).resolve().parents[2]
FLAGS = ROOT / "pddl" / "flags"
DATA = ROOT / "tests" / "data" / "revision"


@pytest.fixture(scope="module")
def correct():
    """plan-too-long knowledge: the correct problem, which lacks the world's door roomE-roomB."""
    return load_task(FLAGS / "domain.pddl", FLAGS / "problem.pddl")


@pytest.fixture(scope="module")
def impossible():
    """impossible-transition knowledge: a door roomE-roomB that the world lacks."""
    return load_task(FLAGS / "domain.pddl", FLAGS / "problem-impossible-transition.pddl")


@pytest.fixture(scope="module")
def corridor():
    return load_task(DATA / "domain.pddl", DATA / "problem-wrong.pddl")


def z(*atoms):
    return frozenset(atoms)


def record_plan(log, task, plan, episode=0, times=1):
    """Record every transition of the plan (as if the agent had followed it)."""
    for a, b in zip(plan.states, plan.states[1:]):
        log.record(episode, a, b, count=times)


# ----------------------------------------------------------------------------- the log


def test_log_counts_visits_and_episodes(correct):
    log = TransitionLog.for_task(correct)
    a, b = z("robot-in(halla)"), z("robot-in(hallb)")
    log.record(0, a, a)
    log.record(0, a, b)
    log.record(2, ["(robot-in hallA)"], ["robot-in(hallb)", "next-to(halla,hallb)"])  # any spelling; statics dropped
    assert log.count(a, b) == 2 and log.count(a, b, episode=0) == 1 and log.count(a, b, episode=1) == 0
    assert log.visits(a) == 3 and log.visits(b) == 0
    assert log.successors(a) == {b: 2}
    assert log.transitions() == {(a, b): 2} and log.transitions(changes_only=False)[(a, a)] == 1
    assert log.first_episode(a, b) == 0 and log.first_episode(b, a) is None
    assert log.episodes == [0, 2] and log.last_episode == 2 and len(log) == 3
    with pytest.raises(ConfigurationError):
        log.record(-1, a, b)


# ----------------------------------------------------------------------------- explain


def test_explain_known_missing_and_unexplained(correct):
    e = z("robot-in(roome)", "taken(flagc)")
    # Known: a door of the knowledge.
    [known] = explain(correct, e, z("robot-in(roomc)", "taken(flagc)"))
    assert known.action == "move(roome,roomc)" and known.known
    # The door the knowledge lacks: exactly one fact, one direction (move needs only next-to(?from, ?to)).
    [door] = explain(correct, e, z("robot-in(roomb)", "taken(flagc)"))
    assert door.action == "move(roome,roomb)"
    assert door.missing == {"next-to(roome,roomb)"}
    # take is explained through its fluent preconditions.
    [take] = explain(correct, z("robot-in(roome)", "flag-in(flage,roome)"), z("robot-in(roome)", "taken(flage)"))
    assert take.action == "take(flage,roome)" and take.known
    # Unexplained, never guessed: a flag taken in another room, two moves at once, a self-transition.
    assert explain(correct, z("robot-in(roome)", "flag-in(flaga,rooma)"), z("robot-in(roome)", "taken(flaga)")) == []
    assert explain(correct, z("robot-in(roome)", "flag-in(flage,roome)"), z("robot-in(roomb)", "taken(flage)")) == []
    assert explain(correct, e, e) == []


def test_explain_with_fewer_observed_predicates(correct):
    # An abstraction reporting only robot-in and taken: take's flag-in precondition is not observed.
    preds = {"robot-in", "taken"}
    [take] = explain(correct, z("robot-in(rooma)"), z("robot-in(rooma)", "taken(flaga)"), predicates=preds)
    assert take.known and take.action == "take(flaga,rooma)"


# ----------------------------------------------------------------------------- plan too long: adding a door


def test_plan_too_long_discovers_the_missing_door(correct):
    plan = solve(correct, "bfs")
    assert len(plan) == 16
    log = TransitionLog.for_task(correct)
    record_plan(log, correct, plan)
    assert revise(correct, log, plan) is None  # everything observed is explained
    # The agent walks from roomE (flags C, E, F taken) through the unknown door into roomB.
    taken = ("taken(flagc)", "taken(flage)", "taken(flagf)", "flag-in(flaga,rooma)", "flag-in(flagb,roomb)",
             "flag-in(flagd,roomd)")
    log.record(3, {"robot-in(roome)", *taken}, {"robot-in(roomb)", *taken})
    event = revise(correct, log, plan, episode=3)
    assert event is not None and event.episode == 3
    assert event.added == {"next-to(roome,roomb)"} and not event.removed and not event.restored
    assert event.evidence == {"next-to(roome,roomb)": 1}
    assert "next-to(roome,roomb)" in event.task.init and "next-to(roomb,roome)" not in event.task.init
    assert event.plan is not None and len(event.plan) < len(plan)
    assert "move(roome,roomb)" in event.plan.actions
    # The optimal planner agrees on the length of the revised task's optimal plan, where it is installed.
    if not get_backend("fast-downward-opt").available():
        pytest.skip("fast-downward-opt is not installed here")
    assert len(solve(event.task, "fast-downward-opt")) == len(event.plan)


def test_add_false_adds_nothing(correct):
    plan = solve(correct, "bfs")
    log = TransitionLog.for_task(correct)
    log.record(0, z("robot-in(roome)"), z("robot-in(roomb)"))
    assert revise(correct, log, plan, Revision(add=False)) is None
    assert revise(correct, log, plan, Revision(min_count=2)) is None
    log.record(1, z("robot-in(roome)"), z("robot-in(roomb)"))
    assert revise(correct, log, plan, Revision(min_count=2)).added == {"next-to(roome,roomb)"}


# ----------------------------------------------------------------------------- impossible transition: removing one


def _stuck_at(log, plan, step, steps, episode=0, other=None):
    """``steps`` time steps in the plan state before ``step``: self-transitions and one move elsewhere."""
    here = plan.states[step]
    log.record(episode, here, other)
    if steps > 1:
        log.record(episode, here, here, count=steps - 1)


def test_impossible_transition_is_refuted_after_the_budget_and_restored(impossible):
    plan = solve(impossible, "bfs")
    door = next(i for i, a in enumerate(plan.actions) if a in ("move(roomb,roome)", "move(roome,roomb)"))
    here = plan.states[door]
    log = TransitionLog.for_task(impossible)
    for a, b in zip(plan.states[:door], plan.states[1 : door + 1]):  # the plan up to the door
        log.record(0, a, b)
    # From the door's room the agent only ever goes back to hallB (the other successor).
    back = (here - {a for a in here if a.startswith("robot-in")}) | {"robot-in(hallb)"}
    _stuck_at(log, plan, door, DEFAULT_ATTEMPTS - 1, other=back)
    log_visits = log.visits(here)
    assert log_visits < DEFAULT_ATTEMPTS
    assert refuted(impossible, log, plan) == [] and revise(impossible, log, plan) is None
    log.record(1, here, here)  # the budget is reached
    [r] = refuted(impossible, log, plan)
    fact = "next-to(" + ",".join(impossible.actions[plan.actions[door]].args) + ")"
    assert r.step == door and r.proposal == fact and r.others == 1 and r.visits == DEFAULT_ATTEMPTS
    assert r.suspects == ((fact, 0),)
    event = revise(impossible, log, plan, episode=1)
    assert event.removed == {fact} and not event.added and event.evidence == {fact: DEFAULT_ATTEMPTS}
    assert fact not in event.task.init and event.plan is not None
    assert plan.actions[door] not in event.plan.actions
    # A second round removes the other direction of the door when it is refuted in turn: the plan is Fig. 5's 16.
    plan2, task2 = event.plan, event.task
    door2 = next((i for i, a in enumerate(plan2.actions) if a in ("move(roomb,roome)", "move(roome,roomb)")), None)
    assert door2 is not None
    history = [event]
    if door2 is not None:
        here2 = plan2.states[door2]
        other2 = (here2 - {a for a in here2 if a.startswith("robot-in")}) | {"robot-in(roomc)"}
        _stuck_at(log, plan2, door2, DEFAULT_ATTEMPTS, episode=2, other=other2)
        event2 = revise(task2, log, plan2, history=history, episode=2)
        assert event2 is not None and len(event2.removed) == 1 and not event2.added
        assert len(event2.plan) == 16
        history.append(event2)
        task2, plan2 = event2.task, event2.plan
    # The world turns out to have the door after all: the removal is undone.
    log.record(3, here, (here - {a for a in here if a.startswith("robot-in")})
               | {"robot-in(" + impossible.actions[plan.actions[door]].args[1] + ")"})
    undo = revise(task2, log, plan2, history=history, episode=3)
    assert undo is not None and fact in undo.added and fact in undo.restored
    assert fact in undo.task.init


def test_no_refutation_when_the_agent_never_leaves(impossible):
    plan = solve(impossible, "bfs")
    log = TransitionLog.for_task(impossible)
    log.record(0, plan.states[0], plan.states[0], count=DEFAULT_ATTEMPTS * 2)
    assert refuted(impossible, log, plan) == []  # stuck, not refuted
    log.record(0, plan.states[0], plan.states[1])
    assert refuted(impossible, log, plan) == []  # the plan's transition was observed


def test_supported_suspects_are_not_removed(correct):
    plan = solve(correct, "bfs")
    assert plan.actions[:2] == ("move(halla,hallb)", "move(hallb,roomb)")
    hallb = plan.states[1]
    log = TransitionLog.for_task(correct)
    log.record(0, plan.states[0], hallb)
    log.record(0, hallb, plan.states[0])  # the agent moves, just never into roomB from this state
    log.record(0, hallb, hallb, count=DEFAULT_ATTEMPTS)
    [r] = refuted(correct, log, plan)
    assert r.proposal == "next-to(hallb,roomb)" and r.suspects == (("next-to(hallb,roomb)", 0),)
    # From hallB with flag C taken, the agent did walk into roomB: the door was seen to hold, so it is kept.
    later = (hallb - {"flag-in(flagc,roomc)"}) | {"taken(flagc)"}
    log.record(1, later, (later - {"robot-in(hallb)"}) | {"robot-in(roomb)"})
    [r] = refuted(correct, log, plan)
    assert r.proposal is None and r.suspects == (("next-to(hallb,roomb)", 1),)
    assert revise(correct, log, plan, episode=1) is None


# ----------------------------------------------------------------------------- budget, K, min_episodes


def test_budget_and_k_and_min_episodes(corridor):
    plan = solve(corridor, "bfs")
    assert plan.actions == ("step(c0,c4)",)
    log = TransitionLog.for_task(corridor)
    log.record(0, z("at(c0)"), z("at(c1)"))
    log.record(0, z("at(c0)"), z("at(c0)"), count=98)
    params = Revision(attempts=100, min_episodes=3, max_revisions=1)
    assert revise(corridor, log, plan, params) is None  # 99 < 100 steps in at(c0)
    log.record(0, z("at(c0)"), z("at(c0)"))
    log.record(0, z("at(c2)"), z("at(c3)"))
    event = revise(corridor, log, plan, params, episode=5)
    assert event is not None and event.removed == {"adj(c0,c4)"} and event.added == {"adj(c2,c3)"}
    # K = 1: no second revision; min_episodes = 3: none at episodes 6 and 7, one at 8.
    again = Revision(attempts=100, min_episodes=3, max_revisions=2)
    log.record(6, z("at(c3)"), z("at(c2)"))
    assert revise(event.task, log, event.plan, params, history=[event], episode=9) is None
    assert revise(event.task, log, event.plan, again, history=[event], episode=6) is None
    assert revise(event.task, log, event.plan, again, history=[event], episode=7) is None
    later = revise(event.task, log, event.plan, again, history=[event], episode=8)
    assert later is not None and later.added == {"adj(c3,c2)"}
    with pytest.raises(ConfigurationError):
        Revision(attempts=0)
    with pytest.raises(ConfigurationError):
        Revision(min_episodes=-1)


# ----------------------------------------------------------------------------- corridor: both revisions; unsolvable


def test_corridor_adds_the_missing_link_and_removes_the_invented_one(corridor):
    plan = solve(corridor, "bfs")
    log = TransitionLog.for_task(corridor)
    for i in range(4):  # the agent walks c0 -> c4 along the real corridor, several episodes
        for a, b in (("c0", "c1"), ("c1", "c2"), ("c2", "c3"), ("c3", "c4")):
            log.record(i, z(f"at({a})"), z(f"at({b})"))
    [e] = explain(corridor, z("at(c2)"), z("at(c3)"))
    assert e.missing == {"adj(c2,c3)"}
    log.record(4, z("at(c0)"), z("at(c0)"), count=DEFAULT_ATTEMPTS)
    log.record(4, z("at(c1)"), z())  # the robot vanishes: no schema explains it, nothing is guessed for it
    event = revise(corridor, log, plan, episode=4)
    assert event.unexplained == ((z("at(c1)"), z()),) and event.ambiguous == ()
    assert event.added == {"adj(c2,c3)"} and event.removed == {"adj(c0,c4)"}
    assert event.evidence == {"adj(c2,c3)": 4, "adj(c0,c4)": DEFAULT_ATTEMPTS + 4}
    assert event.plan.actions == ("step(c0,c1)", "step(c1,c2)", "step(c2,c3)", "step(c3,c4)")
    assert "4 step(s)" in event.message


def test_unsolvable_revision_keeps_the_last_plan(corridor):
    plan = solve(corridor, "bfs")
    log = TransitionLog.for_task(corridor)
    log.record(0, z("at(c0)"), z("at(c1)"))
    log.record(0, z("at(c0)"), z("at(c0)"), count=DEFAULT_ATTEMPTS)
    cache: dict = {}
    event = revise(corridor, log, plan, episode=0, cache=cache)
    assert event.removed == {"adj(c0,c4)"} and not event.added
    assert event.plan is None and not event.solvable
    assert event.kept_plan is plan and event.current_plan is plan
    assert "no plan" in event.message and "last solvable plan" in event.message
    assert len(cache) == 1  # the unsolvable answer is cached


def test_a_dead_end_is_not_proposed_again(corridor):
    """A removal whose task had no plan is not retried at later boundaries (it used up max_revisions before)."""
    plan = solve(corridor, "bfs")
    log = TransitionLog.for_task(corridor)
    log.record(0, z("at(c0)"), z("at(c1)"))
    log.record(0, z("at(c0)"), z("at(c0)"), count=DEFAULT_ATTEMPTS)
    first = revise(corridor, log, plan, episode=0)
    assert first.plan is None and first.removed == {"adj(c0,c4)"}
    log.record(1, z("at(c0)"), z("at(c1)"))  # more of the same evidence
    assert revise(corridor, log, plan, history=[first], episode=1) is None
    # New evidence changes the revised task: the missing link, seen now, is added and the removal made with it.
    for a, b in (("c1", "c2"), ("c2", "c3"), ("c3", "c4")):
        log.record(2, z(f"at({a})"), z(f"at({b})"))
    second = revise(corridor, log, plan, history=[first], episode=2)
    assert second.added == {"adj(c2,c3)"} and second.removed == {"adj(c0,c4)"} and len(second.plan) == 4
    assert not second.restored  # the failed removal never took effect, so nothing is restored


def test_removals_that_leave_no_plan_are_left_out_of_an_addition(corridor):
    """Observed additions are made alone when the removals proposed with them leave the task without a plan."""
    blocked = revised_task(corridor, remove=["adj(c1,c2)"])  # the corridor's real c1-c2 link is unknown too
    plan = solve(blocked, "bfs")  # c0 -> c4 by the invented link
    log = TransitionLog.for_task(blocked)
    log.record(0, z("at(c0)"), z("at(c1)"))
    log.record(0, z("at(c0)"), z("at(c0)"), count=DEFAULT_ATTEMPTS)  # c0 -> c4 refuted: no plan without it
    log.record(0, z("at(c2)"), z("at(c3)"))  # ... but c2 -> c3 was seen: adj(c2,c3) is added
    event = revise(blocked, log, plan, episode=0)
    assert event.added == {"adj(c2,c3)"} and not event.removed and event.plan is not None
    assert "not removed adj(c0,c4)" in event.message and "adj(c0,c4)" in event.task.init


def test_replan_cache_is_keyed_on_the_init(corridor):
    cache: dict = {}
    a = revised_task(corridor, add=["adj(c2,c3)"])
    b = revised_task(corridor, add=["adj(c2,c3)"])
    p = replan(a, "bfs", cache=cache)
    assert replan(b, "bfs", cache=cache) is p and len(cache) == 1
    replan(corridor, "bfs", cache=cache)
    assert len(cache) == 2


def test_revised_task_checks_its_facts(corridor):
    with pytest.raises(ConfigurationError, match="only static"):
        revised_task(corridor, add=["at(c3)"])
    with pytest.raises(ConfigurationError, match="unknown object"):
        revised_task(corridor, add=["adj(c2,c9)"])
    with pytest.raises(ConfigurationError, match="both"):
        revised_task(corridor, add=["adj(c2,c3)"], remove=["adj(c2,c3)"])


# ----------------------------------------------------------------------------- write_problem


@pytest.mark.parametrize("reader", ["up", "tarski"])
def test_write_problem_round_trips(tmp_path, correct, reader):
    task = revised_task(correct, add=["next-to(roome,roomb)"], remove=["next-to(halla,roomd)"])
    path = write_problem(task, tmp_path / "sub" / "revised.pddl")
    back = load_task(FLAGS / "domain.pddl", path, reader=reader)
    assert back.init == task.init and back.goal == task.goal and back.objects == task.objects
    assert set(back.actions) == set(task.actions)
    assert not list(tmp_path.glob("sub/.*.tmp"))


def test_write_problem_round_trips_costs(tmp_path):
    domain = ROOT / "pddl" / "flags-costs" / "domain.pddl"
    task = load_task(domain, ROOT / "pddl" / "flags-costs" / "problem.pddl")
    back = load_task(domain, write_problem(task, tmp_path / "p.pddl"))
    assert back.init == task.init and back.lifted.numeric_init == task.lifted.numeric_init
    assert back.uses_costs and {a: g.cost for a, g in back.actions.items()} == {
        a: g.cost for a, g in task.actions.items()}
    assert problem_text(back) == problem_text(task)


AMBIGUOUS_DOMAIN = """
(define (domain corridor-jumps)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates (at ?c - cell) (adj ?a - cell ?b - cell) (far ?a - cell ?b - cell))
  (:action step
    :parameters (?from - cell ?to - cell)
    :precondition (and (at ?from) (adj ?from ?to))
    :effect (and (not (at ?from)) (at ?to)))
  (:action jump
    :parameters (?from - cell ?to - cell)
    :precondition (and (at ?from) (far ?from ?to))
    :effect (and (not (at ?from)) (at ?to))))
"""

AMBIGUOUS_PROBLEM = """
(define (problem jumps)
  (:domain corridor-jumps)
  (:objects c0 c1 c2 - cell)
  (:init (at c0) (adj c0 c1) (adj c1 c2) (far c1 c0))
  (:goal (at c2)))
"""


def test_a_change_two_fact_sets_explain_is_ambiguous_and_not_added():
    task = load_task(AMBIGUOUS_DOMAIN, AMBIGUOUS_PROBLEM)
    exps = explain(task, z("at(c0)"), z("at(c2)"))
    assert [e.missing for e in exps] == [{"far(c0,c2)"}, {"adj(c0,c2)"}]  # jump before step: by name
    plan = solve(task, "bfs")
    log = TransitionLog.for_task(task)
    log.record(0, z("at(c0)"), z("at(c2)"))
    assert revise(task, log, plan) is None  # nothing to add: which fact is missing is not known
    found = proposals(task, log, plan)
    assert found["ambiguous"] == [(z("at(c0)"), z("at(c2)"))] and not found["add"] and not found["unexplained"]


# ----------------------------------------------------------------------------- goal revision


@pytest.fixture(scope="module")
def missing_goal():
    """missing-goal knowledge: the correct problem whose goal lacks taken(flagb)."""
    return load_task(FLAGS / "domain.pddl", FLAGS / "problem-missing-goal.pddl")


FLAG_OBSERVED = ("robot-in", "taken")
GOALS = Revision(goals=True)


def _end(*flags, area="roomd"):
    return z(f"robot-in({area})", *(f"taken(flag{f})" for f in flags))


def test_log_records_terminal_states_apart_from_steps(correct):
    log = TransitionLog(FLAG_OBSERVED)
    log.record_end(3, ["(robot-in roomD)", "taken(flagA)", "next-to(halla,hallb)"], 2.0)  # restricted, any spelling
    log.record_end(1, _end("a"), 1.0, count=2)
    log.record_end(5, _end("a"), 4)
    assert log.ends() == {_end("a"): EndStats(count=4, min_return=1.0, max_return=4.0, first_episode=1)}
    assert len(log) == 0 and log.episodes == [] and log.last_episode is None  # no time steps
    for bad in ({"episode": -1}, {"count": 0}, {"env_return": float("nan")}, {"env_return": "1"}):
        args = {"episode": 0, "z": _end(), "env_return": 1.0, **bad}
        with pytest.raises(ConfigurationError):
            log.record_end(**args)


def test_a_goal_atom_is_proposed_when_every_pair_says_higher(missing_goal):
    log = TransitionLog(FLAG_OBSERVED)
    log.record_end(0, _end("a", "c"), 2.0)
    log.record_end(1, _end("a", "b", "c"), 3.0)
    log.record_end(2, _end(), 0.0, count=3)
    log.record_end(3, _end("b"), 1.0)
    log.record_end(4, _end("a"), 1.0)  # no pair for taken(flagb): _end("a", "b") never ended an episode
    assert goal_proposals(missing_goal, log, GOALS) == {"taken(flagb)": 1 + 1 + 3 + 1}
    # Atoms already in the goal and excluded ones are never proposed; other goal predicates only when asked.
    assert goal_proposals(missing_goal, log, GOALS, exclude=["taken(flagB)"]) == {}
    assert goal_proposals(missing_goal, log, Revision(goals=True, goal_predicates=("robot-in",))) == {}
    with pytest.raises(ConfigurationError, match="not predicates"):
        goal_proposals(missing_goal, log, Revision(goals=True, goal_predicates=("carried",)))


def test_a_goal_atom_is_not_proposed_when_one_pair_says_not_higher(missing_goal):
    log = TransitionLog(FLAG_OBSERVED)
    log.record_end(0, _end("a", "c"), 2.0)
    log.record_end(1, _end("a", "b", "c"), 3.0)
    log.record_end(2, _end(), 1.0)
    log.record_end(3, _end("b"), 1.0)  # equal, not higher
    assert goal_proposals(missing_goal, log, GOALS) == {}
    # Min above max: one low return with flag b among high ones is enough to refuse.
    log = TransitionLog(FLAG_OBSERVED)
    log.record_end(0, _end("a"), 2.0)
    log.record_end(1, _end("a", "b"), 3.0)
    log.record_end(2, _end("a", "b"), 1.5)
    assert goal_proposals(missing_goal, log, GOALS) == {}


def test_no_goal_atom_without_a_pair_nor_with_goals_off_nor_below_min_count(missing_goal):
    plan = solve(missing_goal, "bfs")
    log = TransitionLog(FLAG_OBSERVED)
    log.record_end(0, _end("a", "b"), 3.0)
    log.record_end(1, _end("c"), 1.0)  # differs in more than flag b: not a pair
    assert goal_proposals(missing_goal, log, GOALS) == {}
    log.record_end(2, _end("a"), 2.0)
    assert goal_proposals(missing_goal, log, GOALS) == {"taken(flagb)": 2}
    assert revise(missing_goal, log, plan, Revision()) is None  # goals off by default
    assert proposals(missing_goal, log, plan)["goals"] == {}
    # min_count: both sides of a pair must have ended that many episodes.
    assert goal_proposals(missing_goal, log, Revision(goals=True, min_count=2)) == {}
    log.record_end(3, _end("a"), 2.0)
    assert goal_proposals(missing_goal, log, Revision(goals=True, min_count=2)) == {}
    log.record_end(4, _end("a", "b"), 3.5)
    assert goal_proposals(missing_goal, log, Revision(goals=True, min_count=2)) == {"taken(flagb)": 4}


def test_goal_revision_adds_the_atom_and_replans(missing_goal):
    plan = solve(missing_goal, "bfs")
    assert len(plan) == 13 and "take(flagb,roomb)" not in plan.actions
    log = TransitionLog(FLAG_OBSERVED)
    log.record_end(0, _end("a", "c", "d"), 3.0)
    log.record_end(1, _end("a", "b", "c", "d"), 4.0)
    event = revise(missing_goal, log, plan, GOALS)
    assert event.goals_added == {"taken(flagb)"} and event.goal_evidence == {"taken(flagb)": 2}
    assert event.added == event.removed == frozenset() and event.evidence == {}  # reported apart
    assert "taken(flagb)" in event.task.goal and event.task.goal > missing_goal.goal
    assert event.task.init == missing_goal.init
    assert "added to the goal taken(flagb)" in event.message and "16 step(s)" in event.message
    assert len(event.plan) == 16 and "take(flagb,roomb)" in event.plan.actions
    # Once added, an atom is not proposed again (also from a history whose task was not taken up).
    assert revise(event.task, log, event.plan, GOALS, history=[event], episode=2) is None
    assert revise(missing_goal, log, plan, GOALS, history=[event], episode=2) is None


def test_revised_task_with_a_goal_atom_is_solved_and_its_plan_reaches_it(missing_goal, tmp_path):
    task = revised_task(missing_goal, goals=["(taken flagB)"])
    assert task.goal == missing_goal.goal | {"taken(flagb)"}
    assert "(taken flagb)" in problem_text(task).split("(:goal")[1]
    plan = solve(task, "bfs")
    state = task.init
    for name in plan.actions:  # replay the plan on the revised task's own actions
        action = task.actions[name]
        assert action.applicable(state), name
        state = action.apply(state)
    assert "taken(flagb)" in state and task.is_goal(state) and not missing_goal.is_goal(missing_goal.init)
    again = load_task(FLAGS / "domain.pddl", write_problem(task, tmp_path / "p.pddl"))
    assert again.goal == task.goal
    with pytest.raises(ConfigurationError, match="no predicate"):
        revised_task(missing_goal, goals=["carried(flagb)"])
    with pytest.raises(ConfigurationError, match="unknown object"):
        revised_task(missing_goal, goals=["taken(flagz)"])


@pytest.mark.parametrize("bad", [{"goals": 1}, {"goals": "yes"}, {"goal_predicates": "taken"},
                                 {"goal_predicates": ()}, {"goal_predicates": ("taken", 3)}])
def test_revision_goal_parameters_are_checked(bad):
    with pytest.raises(ConfigurationError, match="Revision.goal"):
        Revision(**bad)
    assert Revision(goal_predicates=["Taken"]).goal_predicates == ("taken",)
