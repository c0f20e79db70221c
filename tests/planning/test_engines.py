"""Every unified-planning engine as a backend: discovery, registration, time-outs, seeds, statuses, validation.

Driven by the registry: every installed backend runs here (CI installs the planners extra, so all of
unified-planning's one-shot planners are exercised there).
"""

import multiprocessing
import os
import time
from pathlib import Path

import pytest

from paths import CORPUS, FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM, PDDL
from planshape import (
    PlannerNotInstalledError,
    PlannerTimeoutError,
    PlanValidationError,
    UnknownPlannerError,
    UnsolvableError,
    execute,
    load_task,
    read_plan,
    solve,
)
from planshape.errors import BackendNameError, NoPlanFoundError, PlannerUnsupportedError, ValidatorDisagreementError
from planshape.planning import (
    Backend,
    engines,
    get_backend,
    make_plan,
    planners,
    register_backend,
    register_up_engine,
    unregister_backend,
    validate_plan,
)
from planshape.planning.engines import descendants, oneshot_engines, up_validate

INSTALLED = [p for p in planners() if p.installed and p.name != "file"]
EXTRA_ENGINES = ["enhsp", "enhsp-opt", "enhsp-any", "tamer", "lpg", "lpg-anytime", "lpg-repairer", "aries"]
needs_corpus = pytest.mark.skipif(not CORPUS.is_dir(), reason="../shared/pddl-corpus is absent")


@pytest.mark.parametrize("name", [p.name for p in INSTALLED])
def test_every_installed_backend_solves_flags_replayed_and_validated(flags_task, name):
    info = next(p for p in planners() if p.name == name)
    plan = solve(flags_task, name, timeout=120)
    assert plan.backend == name
    assert flags_task.is_goal(execute(flags_task, [flags_task.actions[a] for a in plan.actions])[-1])
    # Replayed by planshape and accepted by unified-planning's validator too.
    assert plan.validated_by[0] == "planshape" and plan.validated_by[1].startswith("up:")
    if info.optimal_for(flags_task):
        assert plan.length == 16 and plan.status == "optimal"
    else:
        assert plan.status == "satisficing"


def test_every_oneshot_engine_of_the_factory_is_listed_and_installed():
    listed = {p.name: p for p in planners()}
    found = oneshot_engines()
    assert found and all(e in listed and listed[e].installed and listed[e].up_engine == e for e in found)
    assert not any("[" in name for name in listed)  # meta engines (oversubscription[...]) are not backends


def test_the_planners_extra_gives_at_least_twelve_up_engines():
    # CI installs planshape[planners]; without it (a core install) these engines are listed as not installed.
    missing = [e for e in EXTRA_ENGINES if e not in oneshot_engines()]
    if missing and os.environ.get("PLANSHAPE_REQUIRE_CORPUS", "") in ("", "0"):
        pytest.skip(f"the planners extra is not installed here: {missing}")
    assert missing == []
    assert len(oneshot_engines()) >= 12


def test_optimal_guarantee_comes_from_the_engines_metadata_per_task(flags_task):
    info = {p.name: p for p in planners()}
    assert info["fast-downward-opt"].optimal and info["fast-downward-opt"].optimal_for(flags_task)
    assert not info["fast-downward"].optimal and not info["fast-downward"].optimal_for(flags_task)
    costs = load_task(PDDL / "flags-costs" / "domain.pddl", PDDL / "flags-costs" / "problem.pddl")
    # bfs minimises steps, not cost: optimal on the unit-cost task only.
    assert info["bfs"].optimal_for(flags_task) and not info["bfs"].optimal_for(costs)


def test_a_missing_engine_is_listed_with_what_to_install(flags_task, monkeypatch):
    monkeypatch.setitem(engines.UP_PLANNER_PACKAGES, "no-such-engine", "up-no-such")
    backend = register_up_engine("my-missing", "no-such-engine")
    try:
        info = next(p for p in planners() if p.name == "my-missing")
        assert not info.installed and not info.optimal_for(flags_task)
        assert info.install_hint == 'pip install "planshape[planners]"  (or only: pip install up-no-such)'
        with pytest.raises(PlannerNotInstalledError, match="pip install up-no-such"):
            solve(flags_task, "my-missing")
    finally:
        unregister_backend(backend.name)
    assert "planshape[planners]" in engines.install_hint("enhsp")
    assert "dependency of planshape" in engines.install_hint("fast-downward")


def test_two_planshape_names_for_one_up_engine(flags_task):
    register_up_engine("fd-a", "fast-downward-opt")
    register_up_engine("fd-b", "fast-downward-opt", description="the same engine again")
    try:
        a, b = solve(flags_task, "fd-a"), solve(flags_task, "fd-b")
        assert (a.backend, b.backend) == ("fd-a", "fd-b")
        assert a.actions == b.actions and a.length == 16 and a.status == b.status == "optimal"
    finally:
        unregister_backend("fd-a")
        unregister_backend("fd-b")


def test_a_name_clash_is_an_error_unless_replace():
    with pytest.raises(BackendNameError, match="'fast-downward' is already registered.*replace=True"):
        register_up_engine("fast-downward", "fast-downward-opt")
    with pytest.raises(BackendNameError, match="'tarski-bfs' is already registered"):
        register_up_engine("tarski-bfs", "fast-downward-opt")
    with pytest.raises(BackendNameError, match="without spaces, got 'a b'"):
        register_up_engine("a b", "fast-downward")
    original = get_backend("enhsp") if "enhsp" in oneshot_engines() else get_backend("symk")
    try:
        replaced = register_up_engine(original.name, "fast-downward", replace=True)
        assert get_backend(original.name) is replaced
    finally:
        register_backend(original, replace=True)
    assert get_backend(original.name) is original


def test_register_up_engine_with_an_unknown_engine_is_a_clear_error():
    with pytest.raises(UnknownPlannerError, match="no one-shot planner named 'fast-downwrd'.*did you mean"):
        register_up_engine("mine", "fast-downwrd")
    with pytest.raises(UnknownPlannerError):
        get_backend("mine")


def test_register_backend_for_a_planner_outside_unified_planning(flags_task):
    def fig5_planner(task, timeout, options):  # a "planner" that returns the paper's plan
        actions = [line.strip()[1:-1].split() for line in FIG5.read_text().splitlines() if line.startswith("(")]
        return make_plan(task, [(a[0], *a[1:]) for a in actions], backend=options["backend"], status="satisficing",
                         wall_time=0.0)

    register_backend(Backend("fig5", "the paper's Fig. 5 plan", False, (), "", fig5_planner))
    try:
        plan = solve(flags_task, "fig5")
        assert plan.actions == read_plan(flags_task, FIG5).actions
        assert plan.validated_by[1].startswith("up:")
        with pytest.raises(BackendNameError, match="already registered"):
            register_backend(Backend("fig5", "again", False, (), "", fig5_planner))
    finally:
        unregister_backend("fig5")


# ----------------------------------------------------------------------------- statuses


def _unsolvable(tmp_path):
    p = tmp_path / "unsolvable.pddl"
    p.write_text(FLAGS_PROBLEM.read_text().replace("(next-to hallA roomD) (next-to roomD hallA)", ""))
    return load_task(FLAGS_DOMAIN, p)


@pytest.mark.parametrize("name,error", [("fast-downward-opt", UnsolvableError), ("enhsp", UnsolvableError),
                                        ("tamer", NoPlanFoundError), ("pyperplan-opt", NoPlanFoundError)])
def test_statuses_are_read_as_statuses(tmp_path, name, error):
    if name not in oneshot_engines():
        pytest.skip(f"{name} is not installed (planners extra)")
    with pytest.raises(error) as info:
        solve(_unsolvable(tmp_path), name, timeout=60)
    if error is NoPlanFoundError:  # UNSOLVABLE_INCOMPLETELY is not a proof
        assert not isinstance(info.value, UnsolvableError)
        assert "no plan found, not proven unsolvable" in str(info.value)


@needs_corpus
def test_a_feature_the_engine_does_not_support_is_named():
    if "tamer" not in oneshot_engines():
        pytest.skip("tamer is not installed (planners extra)")
    task = load_task(CORPUS / "sokoban" / "domain.pddl", CORPUS / "sokoban" / "task01.pddl")
    with pytest.raises(PlannerUnsupportedError, match="HIERARCHICAL_TYPING"):
        solve(task, "tamer", timeout=30)


# ----------------------------------------------------------------------------- time-outs


def _processes_in(folder: Path) -> list[int]:
    """Live processes whose current folder is in ``folder`` (planner processes run in a private folder there)."""
    out = []
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            cwd = os.readlink(proc / "cwd")
            state = (proc / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if cwd.startswith(str(folder)) and state != "Z":
            out.append(int(proc.name))
    return out


@pytest.fixture(scope="module")
def hard_task(tmp_path_factory):
    """A flag task no engine here solves in seconds (300 areas, 150 flags), whatever the machine's speed.

    Sokoban task01 was used before, but on an idle machine pyperplan-opt and LPG solve it in about 2 s.
    """
    from planshape.envs.generate import generate_flags_problem

    path = tmp_path_factory.mktemp("hard") / "big.pddl"
    path.write_text(generate_flags_problem(300, 150, 0))
    return load_task(FLAGS_DOMAIN, path)


# pyperplan-opt ignores UP's time-out and runs in the child itself; ENHSP and LPG are planner processes that
# UP starts in sessions of their own, out of reach of a signal to the child's process group. None solves
# the hard task in 2 s (measured: each is still searching at 5 s).
@pytest.mark.skipif(not os.path.isdir("/proc"), reason="the leftover check reads /proc")
@pytest.mark.parametrize("name", ["pyperplan-opt", "enhsp-opt", "lpg"])
def test_a_time_out_stops_the_engine_and_everything_it_started(hard_task, name, tmp_path, monkeypatch):
    if name not in oneshot_engines():
        pytest.skip(f"{name} is not installed (planners extra)")
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))  # the private working folders go here
    before = set(descendants(os.getpid()))
    start = time.perf_counter()
    with pytest.raises(PlannerTimeoutError, match="within 2 s"):
        solve(hard_task, name, timeout=2.0)
    elapsed = time.perf_counter() - start
    assert 2.0 <= elapsed < 2.0 + 3.0
    assert set(descendants(os.getpid())) - before == set()
    assert _processes_in(tmp_path) == []  # also none that was orphaned (re-parented away from this process)
    assert list(tmp_path.iterdir()) == []


def test_bfs_time_out_covers_everything(tmp_path):
    from planshape.envs.generate import generate_flags_problem

    path = tmp_path / "big.pddl"
    path.write_text(generate_flags_problem(300, 150, 0))  # 2^150 flag subsets: no blind search ends
    task = load_task(FLAGS_DOMAIN, path)
    start = time.perf_counter()
    with pytest.raises(PlannerTimeoutError, match="within 1 s .* encoding the task"):
        solve(task, "bfs", timeout=1.0)
    assert time.perf_counter() - start < 1.0 + 2.0


# ----------------------------------------------------------------------------- seeds and determinism


def test_listing_marks_determinism_and_seeds():
    info = {p.name: p for p in planners()}
    assert info["fast-downward-opt"].deterministic is True and info["bfs"].deterministic is True
    assert info["pyperplan"].deterministic is False and info["symk-opt"].deterministic is False
    if "aries" in info and info["aries"].installed:
        assert info["aries"].deterministic is False and not info["aries"].seeded
    if "lpg" in info and info["lpg"].installed:
        assert info["lpg"].seeded and info["lpg"].deterministic


@needs_corpus
@pytest.mark.parametrize("name", ["lpg", "lpg-anytime"])
def test_a_seeded_engine_repeats_its_plan(name):
    if name not in oneshot_engines():
        pytest.skip(f"{name} is not installed (planners extra)")
    task = load_task(CORPUS / "logistics" / "domain.pddl", CORPUS / "logistics" / "task01.pddl")
    plans = [solve(task, name, timeout=60, seed=s).actions for s in (3, 3, 3)]
    assert plans[0] == plans[1] == plans[2]


def test_seed_is_validated(flags_task):
    from planshape import ConfigurationError

    with pytest.raises(ConfigurationError, match="seed must be an int.*got -1"):
        solve(flags_task, "bfs", seed=-1)


# ----------------------------------------------------------------------------- validation


def test_planshape_and_up_validator_agree_on_a_good_and_wrong_plans(flags_task, fig5_plan):
    problem = flags_task.up_problem
    good = [(flags_task.actions[a].schema, flags_task.actions[a].args) for a in fig5_plan.actions]
    assert up_validate(problem, good).valid is True
    wrong = [good[1], good[0], *good[2:]]  # take a flag before walking into its room
    truncated = good[:-1]  # never reaches the goal
    for steps in (wrong, truncated):
        names = [f"{s}({','.join(a)})" for s, a in steps]
        with pytest.raises(PlanValidationError):
            execute(flags_task, [flags_task.actions[n] for n in names])
        answer = up_validate(problem, steps)
        assert answer.valid is False and answer.validator == "sequential_plan_validator"


def test_a_plan_that_up_rejects_is_not_returned(flags_task, fig5_plan, tmp_path):
    # The Fig. 5 plan replays on the flag task but not on one without the hallA-roomD door: checked against
    # that task's UP problem, the two validators disagree, and that is an error, not a plan.
    other = _unsolvable(tmp_path)
    with pytest.raises(ValidatorDisagreementError, match="sequential_plan_validator rejects it"):
        validate_plan(flags_task, fig5_plan, up_problem=other.up_problem)
    assert validate_plan(flags_task, fig5_plan).validated_by == ("planshape", "up:sequential_plan_validator")


# ----------------------------------------------------------------------------- bfs


def test_bfs_searches_planshapes_grounding_and_reports_its_phases(flags_task):
    plan = solve(flags_task, "bfs")
    assert plan.length == 16 and plan.status == "optimal"
    assert set(plan.timings) == {"encoding", "search", "validation"}
    assert plan.wall_time == pytest.approx(plan.timings["encoding"] + plan.timings["search"], abs=1e-3)
    tarski = load_task(FLAGS_DOMAIN, FLAGS_PROBLEM, reader="tarski")
    assert solve(tarski, "bfs").actions == plan.actions


def test_tarski_bfs_is_a_deprecated_alias_of_bfs(flags_task):
    with pytest.warns(DeprecationWarning, match="'tarski-bfs' is deprecated.*use planner='bfs'"):
        plan = solve(flags_task, "tarski-bfs")
    assert plan.backend == "tarski-bfs" and plan.actions == solve(flags_task, "bfs").actions
    assert "tarski-bfs" not in [p.name for p in planners()]


@needs_corpus
def test_bfs_solves_logistics_read_by_up():
    # tarski-bfs re-read the files with tarski and failed here; bfs searches the task as loaded.
    task = load_task(CORPUS / "logistics" / "domain.pddl", CORPUS / "logistics" / "task01.pddl")
    plan = solve(task, "bfs", timeout=120)
    assert task.is_goal(plan.states[-1]) or task.is_goal(execute(task, [task.actions[a] for a in plan.actions])[-1])
    assert plan.length == solve(task, "fast-downward-opt", timeout=120).length


def test_the_factory_is_not_built_on_import():
    import subprocess
    import sys

    code = ("import sys, planshape\nfrom planshape.planning import get_backend\nget_backend('bfs')\n"
            "print(sorted(m for m in sys.modules if m.startswith(('up_', 'unified_planning.shortcuts'))))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "[]"


# ----------------------------------------------------------------------------- inside daemonic processes


def _solve_in_daemon(queue):
    from planshape import load_task, solve

    try:
        plan = solve(load_task(FLAGS_DOMAIN, FLAGS_PROBLEM), "fast-downward-opt", timeout=60)
        queue.put(len(plan.actions))
    except BaseException as exc:  # the parent asserts on what arrives
        queue.put(f"{type(exc).__name__}: {exc}")


def test_a_time_out_works_inside_a_daemonic_process():
    # SB3's SubprocVecEnv and multiprocessing pools run envs in daemonic processes, where
    # multiprocessing refuses to start children ("daemonic processes are not allowed to have children"):
    # shape_env's planner call with a time-out must still run there.
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    proc = ctx.Process(target=_solve_in_daemon, args=(queue,), daemon=True)
    proc.start()
    answer = queue.get(timeout=120)
    proc.join(timeout=30)
    assert answer == 16, answer
