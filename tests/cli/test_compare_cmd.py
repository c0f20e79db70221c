"""``planshape compare`` on several problems, a folder and a corpus: tables, summary, --json, usage errors."""

import json
import shutil

import pytest

from paths import CORPUS, CORPUS_REQUIRED, FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM, PDDL
from planshape import execute, load_task
from planshape.cli.main import main

FLAG_PROBLEMS = sorted(p for p in (PDDL / "flags").glob("*.pddl") if p.name != "domain.pddl")


def _replays(domain, problem, actions):
    task = load_task(domain, problem)
    return task.is_goal(execute(task, [task.actions[a] for a in actions])[-1])


def test_folder_json_and_tables(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "results" / "cmp.json"
    code = main(["compare", str(FLAGS_DOMAIN), str(PDDL / "flags"), "--planners", "bfs,fast-downward-opt",
                 "--timeout", "60", "--json", str(out)])
    assert code == 0
    captured = capsys.readouterr()
    text = captured.out
    assert "compare: 4 problem(s) x 2 backend(s)" in text
    for p in FLAG_PROBLEMS:
        assert f"flags/{p.stem} ({p})" in text
    assert "summary over 4 problem(s)" in text and "agreement: every plan labelled optimal" in text
    assert "optimal plans agree on cost on 4 of the 4 problem(s) with two or more of them" in text
    assert "compare: 100%" in captured.err  # the progress bar
    data = json.loads(out.read_text())
    assert [pr["label"] for pr in data["problems"]] == [f"flags/{p.stem}" for p in FLAG_PROBLEMS]
    assert [s["backend"] for s in data["summary"]] == ["bfs", "fast-downward-opt"]
    assert all(s["solved"] == 4 and s["quality"] == 4.0 for s in data["summary"])
    assert data["timeout"] == 60 and data["jobs"] == 1 and data["machine"]["cpus"] >= 1
    assert data["disagreements"] == [] and data["optimal_agreement"] == {"agree": 4, "compared": 4}
    for pr in data["problems"]:
        costs = {r["backend"]: r["cost"] for r in pr["rows"]}
        assert costs["bfs"] == costs["fast-downward-opt"] == pr["best_cost"]
        for r in pr["rows"]:
            assert r["status"] == "optimal" and _replays(pr["domain"], pr["problem"], r["actions"])
    # Nothing but the asked-for file was written, into the folder asked for.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def test_several_problem_files_summary_only(capsys):
    code = main(["compare", str(FLAGS_DOMAIN), str(FLAG_PROBLEMS[0]), str(FLAGS_PROBLEM), "--planners",
                 "bfs", "--summary-only", "--no-progress", "--jobs", "2"])
    assert code == 0
    captured = capsys.readouterr()
    assert "2 problem(s) x 1 backend(s)" in captured.out and "2 job(s)" in captured.out
    assert f"({FLAGS_PROBLEM})" not in captured.out and "notes" not in captured.out  # no per-problem tables
    line = next(s for s in captured.out.splitlines() if s.startswith("bfs "))
    assert line.split()[3:5] == ["2/2", "2.00"]
    assert "compare:" not in captured.err


def test_corpus_form(tmp_path, capsys):
    if not CORPUS.is_dir():
        if CORPUS_REQUIRED:
            pytest.fail(f"the IPC corpus is required here but {CORPUS} is absent")
        pytest.skip("../shared/pddl-corpus is absent")
    corpus = tmp_path / "corpus"
    for domain, task in [("gripper", "task01"), ("blocks", "task01")]:
        (corpus / domain).mkdir(parents=True)
        for name in ("domain.pddl", f"{task}.pddl"):
            shutil.copy(CORPUS / domain / name, corpus / domain / name)
    out = tmp_path / "corpus.json"
    assert main(["compare", "--corpus", str(corpus), "--planners", "fast-downward-opt", "--no-progress",
                 "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "blocks/task01" in text and "gripper/task01" in text
    data = json.loads(out.read_text())
    assert [pr["label"] for pr in data["problems"]] == ["blocks/task01", "gripper/task01"]
    for pr in data["problems"]:
        (row,) = pr["rows"]
        assert row["status"] == "optimal" and _replays(pr["domain"], pr["problem"], row["actions"])


def test_single_problem_keeps_its_table(capsys):
    assert main(["compare", str(FLAGS_DOMAIN), str(FLAGS_PROBLEM), "--planners", "bfs,fast-downward"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("task flags/")
    assert "new states" in text and "flag order" in text and "summary" not in text
    # Who checked the plans is said: planshape's replay always, UP's validator where it supports the task.
    assert ("every plan was replayed to the goal by planshape; unified-planning's validator accepted "
            "bfs, fast-downward\n") in text


@pytest.mark.parametrize(
    "argv,message",
    [
        (["compare"], "give DOMAIN and PROBLEM"),
        (["compare", str(FLAGS_DOMAIN)], "give DOMAIN and PROBLEM"),
        (["compare", "--corpus", "somewhere", str(FLAGS_DOMAIN)], "--corpus somewhere takes no DOMAIN"),
        (["compare", str(FLAGS_DOMAIN), str(PDDL / "flags"), "--env", "correct"], "--env correct compares on one"),
        (["compare", str(FLAGS_DOMAIN), str(FLAGS_PROBLEM), str(FLAG_PROBLEMS[0]), "--plan-file", "x.plan"],
         "--plan-file x.plan compares on one problem, but 2"),
        (["compare", str(FLAGS_DOMAIN), str(FLAGS_PROBLEM), "--jobs", "0"], "expected a whole number >= 1"),
        (["compare", str(FLAGS_DOMAIN), str(FLAGS_PROBLEM), "--summary-only"], "--summary-only is for several"),
    ],
)
def test_usage_errors(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--planners", "bfs,fast-downwrd"], "no planner backend named 'fast-downwrd'"),
        (["--planners", "bfs", "bfs"], "given more than once"),
    ],
)
def test_bad_planner_names_fail_before_planning(argv, message, capsys):
    assert main(["compare", str(FLAGS_DOMAIN), str(PDDL / "flags"), *argv]) == 1
    captured = capsys.readouterr()
    assert message in captured.err and captured.out == ""


def test_bad_corpus_and_folder(tmp_path, capsys):
    assert main(["compare", "--corpus", str(tmp_path)]) == 1
    assert "has no <domain>/domain.pddl" in capsys.readouterr().err
    assert main(["compare", str(FLAGS_DOMAIN), str(tmp_path)]) == 1
    assert f"folder {tmp_path} has no problem files" in capsys.readouterr().err


def test_single_problem_with_jobs_and_plan_file(capsys):
    assert main(["compare", str(FLAGS_DOMAIN), str(FLAGS_PROBLEM), "--planners", "bfs", "fast-downward-opt",
                 "--plan-file", str(FIG5), "--jobs", "2", "--no-progress"]) == 0
    rows = {line.split()[0]: line.split() for line in capsys.readouterr().out.splitlines()
            if line.startswith(("bfs ", "fast-downward-opt ", "file "))}
    assert sorted(rows) == ["bfs", "fast-downward-opt", "file"]
    assert all(r[2] == "16" for r in rows.values())  # length: the optimal plans and Fig. 5's
    assert rows["file"][7:13] == ["C", "E", "F", "B", "A", "D"]


def test_ctrl_c_stops_a_parallel_comparison_at_once_and_leaves_no_worker():
    import os
    import signal
    import subprocess
    import sys
    import time

    import psutil

    if not CORPUS.is_dir():
        assert not CORPUS_REQUIRED, f"the corpus is required here and missing: {CORPUS}"
        pytest.skip(f"no corpus at {CORPUS}")
    cli = [sys.executable, "-c", "import sys; from planshape.cli.main import main; sys.exit(main(sys.argv[1:]))"]
    # Its own session, so that the signal goes to the whole group as Ctrl-C in a terminal does.
    p = subprocess.Popen([*cli, "compare", "--corpus", str(CORPUS), "--planners", "bfs", "fast-downward",
                          "--jobs", "2", "--timeout", "30", "--no-progress"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        end = time.monotonic() + 60
        while len(psutil.Process(p.pid).children()) < 2 and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(2.0)  # planner runs under way
        workers = psutil.Process(p.pid).children(recursive=True)
        assert len(workers) >= 2 and p.poll() is None
        os.killpg(p.pid, signal.SIGINT)
        t0 = time.monotonic()
        rc = p.wait(timeout=30)
        assert time.monotonic() - t0 < 10
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert rc == 130 and p.stderr.read().strip().splitlines() == ["planshape compare: interrupted"]
    time.sleep(0.5)
    assert not [w for w in workers if w.is_running() and w.status() != psutil.STATUS_ZOMBIE]
