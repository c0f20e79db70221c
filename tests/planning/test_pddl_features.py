"""PDDL beyond STRIPS: each feature is read, ground, planned and shaped, or refused at its line.

One small task per feature lives in tests/data/pddl-features/ (a variation of base-domain.pddl);
docs/pddl-features.md states what this file tests.
"""

import warnings
from pathlib import Path

import pytest

from paths import CORPUS, CORPUS_REQUIRED, ROOT
from planshape import PlanshapeError, UnsupportedPDDLError, load_task, solve
from planshape.errors import PDDLError, UnsolvableError
from planshape.planning.plan import execute
from planshape.potentials.registry import build_potential

DATA = ROOT / "tests" / "data" / "pddl-features"
BASE = DATA / "base-domain.pddl"
BASE_PROBLEM = DATA / "base-problem.pddl"
# Planshape's own breadth-first search and Fast Downward, both run on every supported feature.
BACKENDS = ("bfs", "fast-downward")


def _pair(stem):
    return DATA / f"{stem}-domain.pddl", DATA / f"{stem}-problem.pddl"


def _solve(task, backend):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a backend's deprecation or credits notes are not the point here
        return solve(task, backend, timeout=60)


def _replayed_to_goal(task, plan):
    states = execute(task, [task.actions[a] for a in plan.actions])
    assert task.is_goal(states[-1])
    assert task.goal <= states[-1] | task.static


# (feature stem, reader, optimal plan length). 8 is the STRIPS base task's optimum; the features
# keep the same task, so a plan of another length means a feature was read wrongly.
SUPPORTED = [
    ("negative-preconditions", "up", 8),
    ("negative-preconditions", "tarski", 8),
    ("disjunctive-preconditions", "up", 8),
    ("existential-preconditions", "up", 8),
    ("universal-preconditions", "up", 8),
    ("universal-goal", "up", 8),
    ("conditional-effects", "up", 4),  # kick moves the robot and a ball along: 4 kicks
]


@pytest.mark.parametrize("stem,reader,length", SUPPORTED, ids=lambda x: str(x))
def test_supported_feature_is_planned_replayed_and_shaped(stem, reader, length):
    task = load_task(*_pair(stem), reader=reader)
    lengths = set()
    for backend in BACKENDS:
        plan = _solve(task, backend)
        _replayed_to_goal(task, plan)
        lengths.add(len(plan))
    # bfs is optimal in length; Fast Downward (lama-first) may be longer but never shorter.
    assert min(lengths) == length
    plan = _solve(task, "bfs")
    phi = build_potential("plan", task, plan)
    assert phi(plan.states[-1]) > phi(plan.states[0])
    assert build_potential("goal-count", task)(plan.states[-1]) > build_potential("goal-count", task)(plan.states[0])


def test_negative_precondition_is_kept_not_dropped():
    task = load_task(*_pair("negative-preconditions"), reader="up")
    pick = task.actions["pick(b1,ra)"]
    assert pick.pre_neg == frozenset({"busy()"})
    busy = task.init | {"busy()"}
    assert not pick.applicable(busy) and pick.applicable(task.init)
    assert pick not in task.applicable(busy)


def test_compiled_variants_are_the_up_problems_actions():
    # unified-planning's compilers split an action per case; the task and the UP problem the
    # backends plan on name them alike, so every backend's plan resolves in the task.
    task = load_task(*_pair("conditional-effects"))
    schemas = {a.schema for a in task.actions.values()}
    assert {"kick", "kick_0"} <= schemas
    assert {a.name for a in task.up_problem.actions} >= schemas


# (feature stem, reader, text in the message, line of the construct)
REFUSED = [
    ("derived-predicates", "up", "derived predicates (:derived", 7),
    ("derived-predicates", "tarski", "derived predicates (:derived", 7),
    ("disjunctive-goal", "up", "disjunctive goal", 6),
    ("disjunctive-goal", "tarski", "disjunctive goal", 6),
    ("disjunctive-preconditions", "tarski", "disjunctive condition (or/imply) in the precondition", 9),
    ("existential-preconditions", "tarski", "existential condition (exists ...) in the precondition", 13),
    ("universal-preconditions", "tarski", "universal condition (forall ...) in the precondition", 13),
    ("universal-goal", "tarski", "universal condition (forall ...) in the goal", 6),
    ("conditional-effects", "tarski", "conditional effect (when ...)", 14),
]


@pytest.mark.parametrize("stem,reader,what,line", REFUSED, ids=lambda x: str(x))
def test_refused_feature_names_the_feature_and_its_line(stem, reader, what, line):
    domain, problem = _pair(stem)
    with pytest.raises(UnsupportedPDDLError) as info:
        load_task(domain, problem, reader=reader)
    err = info.value
    assert what in err.reason
    assert err.line == line and err.column is not None
    src = Path(err.path).read_text().splitlines()[line - 1]
    assert src[err.column - 1] == "("
    if reader == "tarski" and "goal" not in what and "derived" not in what:
        assert "use reader='up'" in err.reason
        load_task(domain, problem, reader="up")  # the advice holds


@pytest.mark.parametrize("reader", ["up", "tarski"])
def test_negative_goal_is_refused_at_its_line(tmp_path, reader):
    problem = tmp_path / "p.pddl"
    problem.write_text(BASE_PROBLEM.read_text().replace("(in b2 rc)))", "(not (holding b2))))"))
    with pytest.raises(UnsupportedPDDLError, match="negative goal") as info:
        load_task(BASE, problem, reader=reader)
    assert (info.value.path, info.value.line) == (str(problem), 6)


# ----------------------------------------------------------------------------- equality


@pytest.mark.parametrize("reader", ["up", "tarski"])
@pytest.mark.parametrize("stem", ["goal-equality-false", "goal-inequality-false"])
def test_false_goal_equality_is_kept_and_the_task_has_no_plan(reader, stem):
    task = load_task(BASE, DATA / f"{stem}-problem.pddl", reader=reader)
    assert "in(b1,rc)" in task.goal and len(task.goal) == 2  # the (in)equality is not dropped
    assert not task.is_goal(task.init | {"in(b1,rc)"})
    with pytest.raises(UnsolvableError):
        _solve(task, "bfs")
    with pytest.raises(PlanshapeError):  # fast-downward-opt proves it; no backend returns a plan
        _solve(task, "fast-downward-opt")


@pytest.mark.parametrize("reader", ["up", "tarski"])
@pytest.mark.parametrize("stem", ["goal-equality-true", "goal-inequality-true"])
def test_true_goal_equality_holds_in_every_state(reader, stem):
    task = load_task(BASE, DATA / f"{stem}-problem.pddl", reader=reader)
    assert task.goal == frozenset({"in(b1,rc)"})
    plan = _solve(task, "bfs")
    assert len(plan) == 4
    _replayed_to_goal(task, plan)


@pytest.mark.parametrize("reader", ["up", "tarski"])
def test_precondition_equality_and_inequality_are_ground_per_binding(tmp_path, reader):
    text = BASE.read_text().replace(
        "(and (at ?from) (door ?from ?to))", "(and (at ?from) (door ?from ?to) (not (= ?from ?to)))").replace(
        "  (:action pick", "  (:action wait\n    :parameters (?a ?b - room)\n"
                           "    :precondition (and (at ?a) (= ?a ?b))\n    :effect (and (at ?b)))\n  (:action pick")
    domain = tmp_path / "d.pddl"
    domain.write_text(text)
    problem = tmp_path / "p.pddl"
    problem.write_text(BASE_PROBLEM.read_text().replace("(door ra rb)", "(door ra rb) (door ra ra)"))
    task = load_task(domain, problem, reader=reader)
    moves = {a for a in task.actions if a.startswith("move(")}
    assert "move(ra,ra)" not in moves and "move(ra,rb)" in moves
    waits = {a for a in task.actions if a.startswith("wait(")}
    assert waits == {"wait(ra,ra)", "wait(rb,rb)", "wait(rc,rc)"}
    _replayed_to_goal(task, _solve(task, "bfs"))


# ----------------------------------------------------------------------------- (either ...)


EITHER_DOMAIN = """(define (domain either-balls)
  (:requirements :strips :typing)
  (:types room ball box)
  (:predicates (at ?r - room) (door ?a ?b - room)
               (in ?t - (either ball box) ?r - room))
  (:action move
    :parameters (?from ?to - room)
    :precondition (and (at ?from) (door ?from ?to))
    :effect (and (not (at ?from)) (at ?to)))
  (:action push
    :parameters (?t - (either ball box) ?from ?to - room)
    :precondition (and (at ?from) (in ?t ?from) (door ?from ?to))
    :effect (and (not (at ?from)) (at ?to) (not (in ?t ?from)) (in ?t ?to))))
"""
EITHER_PROBLEM = """(define (problem p) (:domain either-balls)
  (:objects ra rb - room b - ball x - box)
  (:init (at ra) (door ra rb) (door rb ra) (in b ra) (in x rb))
  (:goal (and (in b rb) (in x ra))))
"""


@pytest.mark.parametrize("reader", ["up", "tarski"])
def test_either_types_are_compiled_into_a_supertype(reader):
    task = load_task(EITHER_DOMAIN, EITHER_PROBLEM, reader=reader)
    assert task.lifted.type_parents["ball"] == task.lifted.type_parents["box"] == "either-ball-box"
    assert {a for a in task.actions if a.startswith("push(")} >= {"push(b,ra,rb)", "push(x,rb,ra)"}
    plan = _solve(task, "bfs")
    assert plan.actions == ("push(b,ra,rb)", "push(x,rb,ra)")  # a ball and a box, through one either-type
    _replayed_to_goal(task, plan)
    _replayed_to_goal(task, _solve(task, "fast-downward"))


def test_either_keeps_the_lines_of_errors():
    bad = EITHER_DOMAIN.replace("(in ?t ?from) (door", "(inn ?t ?from) (door")
    with pytest.raises(PDDLError) as info:
        load_task(bad, EITHER_PROBLEM)
    assert info.value.path == "<domain text>" and info.value.line == 12
    assert "did you mean 'in'" in info.value.reason


def test_either_that_cannot_be_compiled_names_either_and_the_line():
    # ball is in two different either-sets: one supertype per set cannot hold it.
    bad = EITHER_DOMAIN.replace("(at ?r - room)", "(at ?r - room) (near ?t - (either ball room))")
    with pytest.raises(UnsupportedPDDLError, match=r"either") as info:
        load_task(bad, EITHER_PROBLEM)
    assert info.value.line in (4, 5)
    assert "(either" in info.value.reason


@pytest.mark.skipif(not CORPUS.is_dir() and not CORPUS_REQUIRED, reason="../shared/pddl-corpus is absent")
@pytest.mark.parametrize("reader", ["up", "tarski"])
def test_zenotravel_loads_and_plans(reader):
    domain = CORPUS / "zenotravel" / "domain.pddl"
    for problem in sorted((CORPUS / "zenotravel").glob("task*.pddl")):
        task = load_task(domain, problem, reader=reader)
        assert task.domain_path != str(domain)  # read from the compiled copy
        _replayed_to_goal(task, _solve(task, "fast-downward"))
