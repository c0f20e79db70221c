"""load_task takes files, PDDL text, problem specs and loaded tasks; errors in text name their position."""

from __future__ import annotations

import gc
import os
from pathlib import Path

import pytest

from paths import FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape import ConfigurationError, PDDLError, ProblemSpec, load_task, solve
from planshape.planning.plan import execute
from planshape.planning.readers import TEXT_LABELS, domain_name, is_pddl_text

DOMAIN_TEXT = FLAGS_DOMAIN.read_text()
PROBLEM_TEXT = FLAGS_PROBLEM.read_text()


def _same_task(a, b) -> None:
    assert a.actions.keys() == b.actions.keys()
    assert (a.init, a.goal, a.fluents, a.objects) == (b.init, b.goal, b.fluents, b.objects)


@pytest.mark.parametrize("reader", ["up", "tarski"])
def test_text_gives_the_same_task_as_the_files(flags_task, reader):
    _same_task(load_task(DOMAIN_TEXT, PROBLEM_TEXT, reader=reader), flags_task)
    _same_task(load_task(FLAGS_DOMAIN, PROBLEM_TEXT, reader=reader), flags_task)  # a Path and text
    _same_task(load_task(str(FLAGS_DOMAIN), PROBLEM_TEXT, reader=reader), flags_task)


@pytest.mark.parametrize("planner", ["bfs", "fast-downward-opt"])
def test_planners_solve_a_task_read_from_text(flags_task, planner):
    task = load_task(DOMAIN_TEXT, PROBLEM_TEXT)
    plan = solve(task, planner)
    states = execute(task, [task.actions[a] for a in plan.actions])  # replayed to the goal
    assert task.is_goal(states[-1]) and plan.length == 16


def test_the_temporary_files_live_as_long_as_the_task():
    task = load_task(DOMAIN_TEXT, PROBLEM_TEXT)
    folder = Path(task.domain_path).parent
    assert folder.is_dir() and not folder.is_relative_to(Path.cwd())
    del task
    gc.collect()
    assert not folder.exists()


@pytest.mark.parametrize("text", [
    "(define (domain d))",
    "  \n; a comment\n;; another\n  (define (problem p))",
    "; only a comment, then\n(define (problem p) (:domain d))",
    "junk before (define (domain d))",
])
def test_text_is_recognised(text):
    assert is_pddl_text(text)


@pytest.mark.parametrize("path", ["pddl/flags/domain.pddl", "domain", "/tmp/x(1).pddl", Path("(odd).pddl")])
def test_paths_are_not_text(path):
    assert not is_pddl_text(path)


def test_an_error_in_problem_text_names_line_and_column():
    bad = PROBLEM_TEXT.replace("(:goal (and", "(:goal (and (flag-at flagA)", 1)
    line = next(i for i, t in enumerate(bad.splitlines(), start=1) if "(flag-at flagA)" in t)
    with pytest.raises(PDDLError) as info:
        load_task(FLAGS_DOMAIN, bad)
    err = info.value
    assert err.path == TEXT_LABELS["problem"] == "<problem text>"
    assert err.line == line and err.column is not None
    assert str(err).startswith(f"<problem text>:{line}:") and "flag-at" in str(err)


def test_a_reader_error_in_domain_text_names_the_text_not_a_temporary_file():
    bad = DOMAIN_TEXT.replace("(:action", "(:actoin", 1)
    with pytest.raises(PDDLError) as info:
        load_task(bad, PROBLEM_TEXT)
    err = info.value
    assert err.path == "<domain text>" and err.line is not None
    assert "planshape-pddl-" not in str(err) and "/tmp" not in str(err)


def test_unbalanced_text_reports_where_the_open_parenthesis_is():
    with pytest.raises(PDDLError, match=r"^<problem text>:\d+:\d+: expected '\)'"):
        load_task(FLAGS_DOMAIN, PROBLEM_TEXT.rstrip()[:-2])


def test_long_text_that_is_no_pddl_is_refused_without_dumping_it():
    junk = "x" * 5000
    with pytest.raises(PDDLError, match="neither a file path nor PDDL text") as info:
        load_task(FLAGS_DOMAIN, junk)
    assert len(str(info.value)) < 300 and "File name too long" not in str(info.value)
    with pytest.raises(PDDLError, match="neither a file path nor PDDL text"):
        load_task("hello\nworld", FLAGS_PROBLEM)


def test_a_missing_file_is_still_file_not_found(tmp_path):
    with pytest.raises(PDDLError, match="file not found"):
        load_task(tmp_path / "nope.pddl", FLAGS_PROBLEM)


def test_a_task_is_returned_as_it_is(flags_task):
    assert load_task(flags_task) is flags_task
    with pytest.raises(ConfigurationError, match="already a loaded Task"):
        load_task(flags_task, FLAGS_PROBLEM)
    with pytest.raises(ConfigurationError, match="needs a problem"):
        load_task(FLAGS_DOMAIN)


def test_other_objects_are_refused_with_what_to_do(fig5_plan):
    with pytest.raises(ConfigurationError, match=r"Plan .*shape_env\(plan=\.\.\.\)"):
        load_task(FLAGS_DOMAIN, fig5_plan)
    with pytest.raises(ConfigurationError, match="got int 42"):
        load_task(42, FLAGS_PROBLEM)


def test_a_problem_spec_gives_the_file_problem(flags_task):
    spec = ProblemSpec({o: t for o, t in flags_task.objects.items()}, flags_task.init, flags_task.goal, name="same")
    _same_task(load_task(FLAGS_DOMAIN, spec), flags_task)
    as_dict = {"objects": dict(spec.objects), "init": spec.init, "goal": spec.goal}
    _same_task(load_task(FLAGS_DOMAIN, as_dict), flags_task)
    assert spec.to_pddl("flags").startswith("(define (problem same)\n  (:domain flags)")


def test_problem_specs_compare_on_content_not_name():
    a = ProblemSpec(["a", "b"], ["(at A)"], [("at", "b")], name="one")
    b = ProblemSpec({"b": "object", "a": "object"}, {"at(a)"}, ["AT(b)"], name="two")
    assert a == b and hash(a) == hash(b) and a.name != b.name
    assert a != ProblemSpec(["a", "b"], ["at(a)"], ["at(a)"])


def test_problem_spec_refuses_bad_fields():
    with pytest.raises(ConfigurationError, match="unknown: \\['goals'\\]"):
        ProblemSpec.from_dict({"objects": [], "init": [], "goals": []})
    with pytest.raises(ConfigurationError, match="empty goal"):
        ProblemSpec([], [], [])
    with pytest.raises(ConfigurationError, match="collections of atoms"):
        ProblemSpec([], "at(a)", ["at(a)"])
    with pytest.raises(ConfigurationError, match="PDDL name"):
        ProblemSpec([], [], ["at(a)"], name="two words")


def test_domain_name_of_text_and_file():
    assert domain_name(DOMAIN_TEXT) == domain_name(FLAGS_DOMAIN) == "flags"
    assert not [f for f in os.listdir(Path.cwd()) if f.startswith("planshape-pddl-")]
