import pytest

from paths import FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape import (
    PlannerNotInstalledError,
    PlannerTimeoutError,
    UnknownPlannerError,
    UnsolvableError,
    execute,
    load_task,
    planners,
    solve,
)
from planshape.planning.backends import _REGISTRY, Backend, register_backend

SEARCH_BACKENDS = [p.name for p in planners() if p.name != "file"]
OPTIMAL = [p.name for p in planners() if p.optimal]


@pytest.mark.parametrize("name", SEARCH_BACKENDS)
def test_every_backend_solves_flags_and_replays_to_goal(flags_task, name):
    plan = solve(flags_task, name, timeout=120)
    assert plan.backend == name
    states = execute(flags_task, [flags_task.actions[a] for a in plan.actions])
    assert flags_task.goal <= states[-1]
    assert len(plan.states) == plan.length + 1
    assert plan.cost == plan.length
    assert plan.wall_time >= 0
    assert plan.status == ("optimal" if name in OPTIMAL else "satisficing")


@pytest.mark.parametrize("name", OPTIMAL)
def test_optimal_backends_find_16_steps(flags_task, name):
    assert solve(flags_task, name, timeout=120).length == 16


def test_registry_lists_every_backend():
    names = [p.name for p in planners()]
    assert names[:6] == ["pyperplan", "fast-downward", "fast-downward-opt", "symk-opt", "tarski-bfs", "file"]
    assert all(p.available for p in planners())


def _unsolvable(tmp_path):
    text = FLAGS_PROBLEM.read_text().replace("(next-to hallA roomD) (next-to roomD hallA)", "")
    p = tmp_path / "unsolvable.pddl"
    p.write_text(text)
    return load_task(FLAGS_DOMAIN, p)


@pytest.mark.parametrize("name", ["fast-downward", "fast-downward-opt", "symk-opt", "tarski-bfs"])
def test_unsolvable_raises(tmp_path, name):
    with pytest.raises(UnsolvableError, match="no plan|unsolvable"):
        solve(_unsolvable(tmp_path), name, timeout=60)


def test_timeout_raises(flags_task):
    # A time-out far below what any search needs.
    with pytest.raises(PlannerTimeoutError, match="raise"):
        solve(flags_task, "tarski-bfs", timeout=1e-6)


def test_pyperplan_timeout_runs_in_child(flags_task):
    plan = solve(flags_task, "pyperplan", timeout=60)
    assert plan.length > 0


def test_unknown_planner_names_closest(flags_task):
    with pytest.raises(UnknownPlannerError, match="did you mean 'fast-downward'"):
        solve(flags_task, "fast-downwrd")


def test_missing_planner_says_what_to_install(flags_task):
    fake = Backend(name="not-here", description="test", optimal=False, requires=("no_such_module_xyz",),
                   install_hint="pip install no-such-planner", solver=lambda t, to, o: None)
    register_backend(fake)
    try:
        with pytest.raises(PlannerNotInstalledError, match="pip install no-such-planner"):
            solve(flags_task, "not-here")
        assert any(p.name == "not-here" and not p.available for p in planners())
    finally:
        del _REGISTRY["not-here"]


def test_credits_do_not_print(flags_task, capfd):
    solve(flags_task, "fast-downward-opt")
    out, err = capfd.readouterr()
    assert "credits" not in out.lower() and "credits" not in err.lower()


def test_tarski_task_with_up_backend():
    task = load_task(FLAGS_DOMAIN, FLAGS_PROBLEM, reader="tarski")
    assert solve(task, "fast-downward-opt").length == 16
