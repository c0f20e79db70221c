"""Deeply nested PDDL is refused with its position, never a RecursionError."""

import pytest

from paths import FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape import load_task
from planshape.errors import PDDLError
from planshape.planning.sexpr import MAX_DEPTH, parse_sexpr


def _nested_goal(tmp_path, depth):
    text = FLAGS_PROBLEM.read_text().replace("(:goal (and", "(:goal " + "(and " * depth + "(and")
    text = text.rstrip().removesuffix("))") + ")" * depth + "))\n"
    path = tmp_path / "deep.pddl"
    path.write_text(text)
    return path


@pytest.mark.parametrize("reader", ["up", "tarski"])
def test_deep_nesting_is_a_pddl_error_with_position(tmp_path, reader):
    path = _nested_goal(tmp_path, 5000)
    with pytest.raises(PDDLError) as info:
        load_task(FLAGS_DOMAIN, path, reader=reader)
    assert (info.value.line, str(MAX_DEPTH)) == (20, str(MAX_DEPTH))
    assert f"deep.pddl:20:{info.value.column}: expressions nest deeper than {MAX_DEPTH}" in str(info.value)


def test_nesting_below_the_limit_still_reads_and_solves(tmp_path):
    # (define (problem (:goal (and ... : 3 levels above the nested ands, 1 for the atom.
    path = _nested_goal(tmp_path, MAX_DEPTH - 6)
    assert parse_sexpr(path).head() == "define"
    from planshape import solve

    plan = solve(load_task(FLAGS_DOMAIN, path), "bfs", timeout=60)
    assert load_task(FLAGS_DOMAIN, path).goal <= plan.states[-1]
