import multiprocessing
import os
import time
from pathlib import Path

import pytest
from unified_planning.engines import PlanGenerationResultStatus

from paths import FLAGS_DOMAIN, FLAGS_PROBLEM, PDDL
from planshape import (
    PlannerNotInstalledError,
    PlannerTimeoutError,
    PlanningError,
    StateLimitError,
    UnknownPlannerError,
    UnsolvableError,
    execute,
    load_task,
    planners,
    solve,
)
from planshape.errors import NoPlanFoundError
from planshape.planning.backends import Backend, _up_problem, register_backend, unregister_backend
from planshape.planning.engines import forked as _forked
from planshape.planning.engines import run_engine as _up_solve_raw

SEARCH_BACKENDS = [p.name for p in planners() if p.name != "file" and p.installed]
OPTIMAL = [p.name for p in planners() if p.optimal and p.installed]
UP_BACKENDS = ["pyperplan", "fast-downward", "fast-downward-opt", "symk-opt"]


@pytest.mark.parametrize("name", SEARCH_BACKENDS)
def test_every_backend_solves_flags_and_replays_to_goal(flags_task, name):
    plan = solve(flags_task, name, timeout=120)
    assert plan.backend == name
    states = execute(flags_task, [flags_task.actions[a] for a in plan.actions])
    assert flags_task.goal <= states[-1]
    assert len(plan.states) == plan.length + 1
    assert plan.cost == plan.length
    assert plan.wall_time >= 0
    # The flag task has no quality metric, so every unified-planning engine, the optimal ones
    # included, answers SOLVED_SATISFICING; the optimal ones declare the guarantee for this kind
    # of task (UP's metadata), and that is what labels their plans optimal, as bfs's.
    assert plan.status == ("optimal" if name in OPTIMAL else "satisficing")


@pytest.mark.parametrize("name,status", [("fast-downward", "satisficing"), ("fast-downward-opt", "optimal"),
                                         ("symk-opt", "optimal")])
def test_optimal_label_is_the_engines_answer_on_a_cost_task(name, status):
    # With action costs (a quality metric) the optimal engines answer SOLVED_OPTIMALLY, LAMA does not.
    task = load_task(PDDL / "flags-costs" / "domain.pddl", PDDL / "flags-costs" / "problem.pddl")
    plan = solve(task, name, timeout=120)
    assert plan.status == status


@pytest.mark.parametrize("name", UP_BACKENDS)
def test_up_status_is_the_engines_enum(flags_task, name):
    status, actions, _ = _up_solve_raw(name, _up_problem(flags_task), 120)
    assert status is PlanGenerationResultStatus.SOLVED_SATISFICING
    assert actions


@pytest.mark.parametrize("name", OPTIMAL)
def test_optimal_backends_find_16_steps(flags_task, name):
    assert solve(flags_task, name, timeout=120).length == 16


def test_registry_lists_every_backend():
    names = [p.name for p in planners()]
    assert names[:6] == ["pyperplan", "fast-downward", "fast-downward-opt", "symk-opt", "bfs", "file"]
    assert all(p.available for p in planners()[:6])


def _unsolvable(tmp_path):
    text = FLAGS_PROBLEM.read_text().replace("(next-to hallA roomD) (next-to roomD hallA)", "")
    p = tmp_path / "unsolvable.pddl"
    p.write_text(text)
    return load_task(FLAGS_DOMAIN, p)


@pytest.mark.parametrize("name", ["fast-downward", "fast-downward-opt", "bfs"])
def test_unsolvable_raises(tmp_path, name):
    # These prove it: UP's UNSOLVABLE_PROVEN, or bfs's exhaustive search.
    with pytest.raises(UnsolvableError, match="no plan|unsolvable"):
        solve(_unsolvable(tmp_path), name, timeout=60)


@pytest.mark.parametrize("name,timeout", [("pyperplan", 60), ("pyperplan", None), ("symk-opt", 60)])
def test_no_plan_without_proof_is_not_unsolvable(tmp_path, name, timeout):
    # pyperplan (through up-pyperplan) and SymK answer UNSOLVABLE_INCOMPLETELY here: no plan, no proof.
    with pytest.raises(NoPlanFoundError, match="no plan found, not proven unsolvable") as info:
        solve(_unsolvable(tmp_path), name, timeout=timeout)
    assert not isinstance(info.value, UnsolvableError)
    assert isinstance(info.value, PlanningError)


def test_state_limit_is_not_a_timeout(flags_task):
    from planshape.planning.search import breadth_first_plan, encode_task

    bt = encode_task(flags_task)
    with pytest.raises(StateLimitError, match="limit of 10 states") as info:
        breadth_first_plan(bt, max_states=10)
    assert not isinstance(info.value, PlannerTimeoutError)
    assert not isinstance(info.value, PlanningError)  # StateLimitError derives from PlanshapeError only
    assert len(breadth_first_plan(bt, max_states=100_000)) == 16


def test_timeout_raises(flags_task):
    # A time-out far below what any search needs.
    with pytest.raises(PlannerTimeoutError, match="raise"):
        solve(flags_task, "bfs", timeout=1e-6)


def test_pyperplan_timeout_runs_in_child(flags_task):
    plan = solve(flags_task, "pyperplan", timeout=60)
    assert plan.length > 0


def _grid_flags_problem(side: int, flags: int) -> str:
    """A flag problem on a side × side grid of areas, robot at a corner, goal at the opposite one."""
    areas = [f"a{r}x{c}" for r in range(side) for c in range(side)]
    doors = [(f"a{r}x{c}", f"a{r}x{c + 1}") for r in range(side) for c in range(side - 1)]
    doors += [(f"a{r}x{c}", f"a{r + 1}x{c}") for r in range(side - 1) for c in range(side)]
    names = [f"f{i}" for i in range(flags)]
    init = ["(robot-in a0x0)"] + [f"(next-to {a} {b}) (next-to {b} {a})" for a, b in doors]
    init += [f"(flag-in {f} {areas[(i * 37 + 11) % len(areas)]})" for i, f in enumerate(names)]
    goal = [f"(robot-in a{side - 1}x{side - 1})"] + [f"(taken {f})" for f in names]
    return (f"(define (problem grid-{side}-{flags}) (:domain flags)\n"
            f" (:objects {' '.join(areas)} - area {' '.join(names)} - flag)\n"
            f" (:init {' '.join(init)})\n (:goal (and {' '.join(goal)})))\n")


@pytest.fixture(scope="module")
def hard_task(tmp_path_factory):
    # 100 areas, 40 flags: pyperplan needs about 15 s (measured: 15.3 s on 2 cores), Fast Downward's
    # A* more than 2 minutes.
    path = Path(tmp_path_factory.mktemp("hard")) / "grid-10-40.pddl"
    path.write_text(_grid_flags_problem(10, 40))
    return load_task(FLAGS_DOMAIN, path)


def _live_children() -> set[int]:
    """The pids of this process's live descendants (zombies excluded)."""
    try:
        import psutil
    except ImportError:  # /proc: processes whose parent is this one
        mine = []  # children only, which is enough for pyperplan (it starts no process of its own)
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == os.getpid() and fields[0] != "Z":
                mine.append(int(stat.parent.name))
        return set(mine)
    return {p.pid for p in psutil.Process().children(recursive=True) if p.status() != psutil.STATUS_ZOMBIE}


def test_pyperplan_timeout_stops_the_search(hard_task):
    before, before_mp = _live_children(), set(multiprocessing.active_children())
    start = time.perf_counter()
    with pytest.raises(PlannerTimeoutError, match="within 1 s"):
        solve(hard_task, "pyperplan", timeout=1.0)
    elapsed = time.perf_counter() - start
    assert 1.0 <= elapsed < 1.0 + 3.0
    assert set(multiprocessing.active_children()) - before_mp == set()
    assert _live_children() - before == set()


def test_forked_child_gets_the_timeout(hard_task):
    # Fast Downward honours UP's timeout: given 1 s in the child it answers TIMEOUT in a few seconds,
    # where without it the search runs for minutes.
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_forked, args=("fast-downward-opt", _up_problem(hard_task), 1.0, child), daemon=True)
    proc.start()
    child.close()
    try:
        answered = parent.poll(20)
        kind, payload = parent.recv() if answered else (None, None)
    finally:
        proc.kill()
        proc.join()
        parent.close()
    assert answered, "the engine in the child ran past its 1 s timeout"
    assert kind == "ok"
    assert payload[0] is PlanGenerationResultStatus.TIMEOUT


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
        unregister_backend("not-here")


def test_credits_do_not_print(flags_task, capfd):
    solve(flags_task, "fast-downward-opt")
    out, err = capfd.readouterr()
    assert "credits" not in out.lower() and "credits" not in err.lower()


def test_tarski_task_with_up_backend():
    task = load_task(FLAGS_DOMAIN, FLAGS_PROBLEM, reader="tarski")
    assert solve(task, "fast-downward-opt").length == 16
