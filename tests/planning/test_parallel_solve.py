"""Planner runs never share a folder: parallel solves in one current folder, and solve() leaves it alone.

Fast Downward and SymK write their intermediate files (``output.sas``) into the folder they run
in. Before each run got a private working folder, solves started at once in one current folder
read each other's files: false "unsolvable" answers, failures and plans of another task.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from paths import CORPUS, FLAGS_DOMAIN, FLAGS_PROBLEM, PDDL
from planshape import PlannerTimeoutError, execute, load_task, planners, read_plan, solve
from planshape.planning.plan import make_plan

# Tasks of different domains, so that a run which read another run's output.sas returns a plan
# that does not replay on its own task (or no plan at all).
REPO_TASKS = [
    (FLAGS_DOMAIN, FLAGS_PROBLEM),
    (PDDL / "flags" / "domain.pddl", PDDL / "flags" / "problem-merged-hall.pddl"),
    (PDDL / "flags-costs" / "domain.pddl", PDDL / "flags-costs" / "problem.pddl"),
    (PDDL / "frozenlake" / "domain.pddl", PDDL / "frozenlake" / "problem.pddl"),
]
CORPUS_TASKS = [("blocks", "task02"), ("gripper", "task01"), ("logistics", "task01"), ("miconic", "task03"),
                ("rovers", "task01"), ("satellite", "task02"), ("transport", "task02")]
N_PROCESSES = 8

# Each child loads its task, says "ready", waits for "go" on stdin (so that all eight planners
# start at once), solves in the shared current folder and prints the plan as JSON.
CHILD = textwrap.dedent("""
    import json, sys
    from planshape import load_task, solve
    domain, problem, planner = sys.argv[1:4]
    task = load_task(domain, problem)
    print("ready", flush=True)
    sys.stdin.readline()
    try:
        plan = solve(task, planner, timeout=120)
        out = {"actions": list(plan.actions), "goal": task.is_goal(plan.states[-1])}
    except Exception as exc:
        out = {"error": f"{type(exc).__name__}: {exc}"}
    print(json.dumps(out), flush=True)
""")


def _tasks(n: int) -> list[tuple[Path, Path]]:
    tasks = list(REPO_TASKS)
    if CORPUS.is_dir():
        tasks += [(CORPUS / d / "domain.pddl", CORPUS / d / f"{t}.pddl") for d, t in CORPUS_TASKS]
    return [tasks[i % len(tasks)] for i in range(n)]


def _sentinels(folder: Path) -> dict[str, str]:
    # Files named as the planners' own: a planner that writes into this folder overwrites or deletes them.
    files = {"output.sas": "not a SAS task\n", "sas_plan": "(not a plan)\n", "plan.txt": "(not a plan)\n"}
    for name, text in files.items():
        (folder / name).write_text(text)
    return files


def _listing(folder: Path) -> dict[str, str]:
    return {p.name: p.read_text() for p in sorted(folder.iterdir())}


# Fast Downward and SymK both write output.sas: mixed in one folder, they corrupt each other's runs too.
PARALLEL_PLANNERS = ["fast-downward", "symk-opt", "fast-downward-opt"]


@pytest.mark.slow
def test_eight_solves_at_once_in_one_folder_give_eight_valid_plans(tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir()
    sentinels = _sentinels(shared)
    runs = [(d, p, PARALLEL_PLANNERS[i % len(PARALLEL_PLANNERS)]) for i, (d, p) in enumerate(_tasks(N_PROCESSES))]
    procs = [subprocess.Popen([sys.executable, "-c", CHILD, str(d), str(p), planner], cwd=shared,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for d, p, planner in runs]
    try:
        for proc in procs:
            line = proc.stdout.readline()
            assert line.strip() == "ready", f"child failed before solving: {line!r} {proc.stderr.read()}"
        for proc in procs:  # all children are loaded: release them together
            proc.stdin.write("go\n")
            proc.stdin.flush()
        answers = [json.loads(proc.stdout.readline() or '{"error": "no answer"}') for proc in procs]
    finally:
        for proc in procs:
            proc.kill()
            proc.wait()
            for stream in (proc.stdin, proc.stdout, proc.stderr):
                stream.close()
    errors = [(p.parent.name, p.name, planner, a["error"]) for (_, p, planner), a in zip(runs, answers) if "error" in a]
    assert errors == [], f"{len(errors)} of {N_PROCESSES} parallel solves failed: {errors}"
    for (domain, problem, planner), answer in zip(runs, answers):
        assert answer["goal"], f"{problem} ({planner}): the plan's last state is not a goal state"
        # Replayed again here, on the task the child was given: a plan of another task fails this.
        task = load_task(domain, problem)
        plan = make_plan(task, answer["actions"], backend=planner, status="satisficing", wall_time=0.0)
        assert task.is_goal(plan.states[-1])
        assert task.is_goal(execute(task, [task.actions[a] for a in plan.actions])[-1])
    assert _listing(shared) == sentinels, "a planner wrote into the current folder"


BACKENDS = [p.name for p in planners() if p.installed]


@pytest.mark.parametrize("name", BACKENDS)
def test_solve_leaves_the_current_folder_unchanged(flags_task, tmp_path, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    sentinels = _sentinels(tmp_path)
    plan_file = FLAGS_PROBLEM.parent / "plans" / "fig5.plan"
    if name == "file":
        plan = solve(flags_task, "file", plan_file=plan_file)
    else:
        plan = solve(flags_task, name, timeout=120)
    assert flags_task.is_goal(plan.states[-1])
    assert _listing(tmp_path) == sentinels


# Run in a child whose TMPDIR is a fresh folder: afterwards that folder must be empty again, so every
# private working folder was removed, after a plan, after an unsolvable task and after a time-out.
CLEANUP_CHILD = textwrap.dedent("""
    import os, sys, tempfile
    from planshape import PlanningError, load_task, planners, solve
    domain, problem, unsolvable, plan_file = sys.argv[1:5]
    assert tempfile.gettempdir() == os.environ["TMPDIR"]
    task = load_task(domain, problem)
    bad = load_task(domain, unsolvable)
    for p in planners():
        if not p.installed:
            continue
        if p.name == "file":
            solve(task, "file", plan_file=plan_file)
            continue
        solve(task, p.name, timeout=120)
        try:
            solve(bad, p.name, timeout=20)  # aries searches on until its time-out
        except PlanningError:
            pass
        else:
            raise AssertionError(p.name + " solved an unsolvable task")
    for name in ("fast-downward-opt", "symk-opt"):
        try:
            solve(task, name, timeout=0.01)
        except PlanningError as exc:
            print("timeout", name, type(exc).__name__, flush=True)
    print("done", flush=True)
""")


def test_private_folders_are_removed_also_after_failures_and_timeouts(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    unsolvable = tmp_path / "unsolvable.pddl"
    unsolvable.write_text(FLAGS_PROBLEM.read_text().replace("(next-to hallA roomD) (next-to roomD hallA)", ""))
    env = {**os.environ, "TMPDIR": str(tmp)}
    done = subprocess.run([sys.executable, "-c", CLEANUP_CHILD, str(FLAGS_DOMAIN), str(FLAGS_PROBLEM),
                           str(unsolvable), str(FLAGS_PROBLEM.parent / "plans" / "fig5.plan")],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "done" in done.stdout
    # Both time-outs fire (0.01 s is far below the start-up of the planner's driver alone).
    assert done.stdout.count("PlannerTimeoutError") == 2, done.stdout
    assert sorted(p.name for p in tmp.iterdir()) == []
    assert sorted(p.name for p in cwd.iterdir()) == []


def test_a_timed_out_planner_leaves_nothing_in_the_current_folder(flags_task, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    sentinels = _sentinels(tmp_path)
    with pytest.raises(PlannerTimeoutError, match="raise timeout"):
        solve(flags_task, "fast-downward-opt", timeout=0.01)
    assert _listing(tmp_path) == sentinels


def test_the_plan_file_backend_reads_relative_paths_from_the_current_folder(flags_task, tmp_path, monkeypatch):
    # The private working folders are the planners' only: a relative plan_file still means the caller's folder.
    (tmp_path / "mine.plan").write_text((FLAGS_PROBLEM.parent / "plans" / "fig5.plan").read_text())
    monkeypatch.chdir(tmp_path)
    plan = read_plan(flags_task, "mine.plan")
    assert solve(flags_task, "file", plan_file="mine.plan").actions == plan.actions
