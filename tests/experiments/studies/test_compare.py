"""planshape compare: every backend on one task, failures as rows."""

import json

import numpy as np
import pytest

from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape.cli.main import main
from planshape.experiments.studies.compare import (
    compare_planners,
    default_planners,
    format_table,
    plan_flag_order,
)
from planshape.experiments.studies.learning import learning_summary
from planshape.planning import planners
from planshape.planning.backends import Backend, register_backend, unregister_backend

FAST = ["bfs", "pyperplan"]


@pytest.fixture
def fake_backend():
    def never(task, timeout, options):  # pragma: no cover - never called: the module is missing
        raise AssertionError("must not run")

    register_backend(Backend("no-such-planner", "fake", True, ("no_such_module",), "pip install nothing", never))
    yield "no-such-planner"
    unregister_backend("no-such-planner")


def test_lists_every_installed_backend_and_optimal_ones_agree(flags_task):
    rows = compare_planners(flags_task, timeout=60)
    names = [p.name for p in planners() if p.available and p.name != "file"]
    assert [r.backend for r in rows] == names == default_planners()
    optimal = [r for r in rows if r.status == "optimal"]
    assert optimal and all(r.length == 16 and r.n_states == 17 for r in optimal)
    assert optimal[0].new_states == 0
    assert not any(r.disagreement for r in rows)
    for r in rows:
        if r.plan is not None:
            assert sorted(r.order.split()) == list("ABCDEF")
            assert flags_task.is_goal(r.plan.states[-1])
    assert "bfs" in format_table(rows)


def test_default_leaves_out_backends_not_installed(fake_backend, capsys):
    assert fake_backend not in default_planners()
    assert main(["compare", str(FLAGS_DOMAIN), str(FLAGS_PROBLEM)]) == 0
    out = capsys.readouterr().out
    # Not a row, but named with what to install.
    assert f"not installed here, so not compared: {fake_backend} (pip install nothing)" in out


def test_plan_file_and_flag_order(flags_task):
    rows = compare_planners(flags_task, ["bfs"], plan_file=FIG5)
    assert [r.backend for r in rows] == ["bfs", "file"]
    assert rows[1].order == "C E F B A D" == plan_flag_order(rows[1].plan)


def test_missing_backend_is_a_row_and_command_succeeds(fake_backend, tmp_path, capsys):
    out = tmp_path / "cmp.json"
    code = main(["compare", str(FLAGS_DOMAIN), str(FLAGS_PROBLEM), "--planners", "bfs", fake_backend,
                 "--json", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "not installed" in text
    data = json.loads(out.read_text())
    assert data["disagreements"] == []
    status = {r["backend"]: r["status"] for r in data["rows"]}
    assert status == {"bfs": "optimal", fake_backend: "not installed"}
    assert data["rows"][0]["actions"] and data["rows"][0]["length"] == 16


def test_shipped_relative_paths_resolve_anywhere(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["compare", "pddl/flags/domain.pddl", "pddl/flags/problem.pddl", "--planners", "bfs"]) == 0
    assert "optimal" in capsys.readouterr().out


def test_unsolvable_problem_gives_unsolvable_rows(tmp_path):
    problem = tmp_path / "unsolvable.pddl"
    problem.write_text(
        "(define (problem cut) (:domain flags)\n"
        "  (:objects hallA roomA - area flagA - flag)\n"
        "  (:init (robot-in hallA) (flag-in flagA roomA))\n"
        "  (:goal (and (taken flagA))))\n"
    )
    rows = compare_planners((FLAGS_DOMAIN, problem), FAST + ["fast-downward-opt"], timeout=30)
    status = {r.backend: r.status for r in rows}
    # Complete searches prove it; pyperplan's greedy search only gives up, and says so.
    assert status == {"bfs": "unsolvable", "fast-downward-opt": "unsolvable", "pyperplan": "no plan found"}
    assert all(r.plan is None and r.length is None for r in rows)


def test_learning_summary_window_and_time_to_90():
    ret = np.tile(np.concatenate([np.zeros(100), np.full(900, 600.0)]), (3, 1))
    s = learning_summary(ret, ret / 100, smooth=10)
    # the reproduction's window (planshape.experiments.stats): a fifth of a 1,000-episode run
    assert s["window"] == 200 and s["return_mean"] == 600 and s["return_ci95"] == 0
    assert s["flags_mean"] == 6
    assert 100 < s["episodes_to_90"] <= 110


def test_compare_with_learning(flags_task, capsys):
    code = main(["compare", str(FLAGS_DOMAIN), str(FLAGS_PROBLEM), "--planners", "bfs", "--plan-file",
                 str(FIG5), "--env", "correct", "--runs", "2", "--episodes", "300"])
    assert code == 0
    out = capsys.readouterr().out
    assert "sarsa return" in out and "low-level steps" in out
    # A row's words: backend, status, length, cost, time, states, new states, six flags, low-level steps, ...
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line.startswith(("bfs ", "file "))}
    # The Fig. 5 order C E F B A D is the maze's shortest route (74 steps); bfs's order is longer.
    assert rows["file"][7:13] == ["C", "E", "F", "B", "A", "D"] and rows["file"][13] == "74"
    assert int(rows["bfs"][13]) > 74
