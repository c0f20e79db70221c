import json
import subprocess
import sys

from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape.cli.main import main


def test_plan_command_prints_16_steps_with_potentials(capsys, tmp_path):
    out_json = tmp_path / "plan.json"
    assert main(["plan", str(FLAGS_DOMAIN), str(FLAGS_PROBLEM), "--planner", "fast-downward-opt",
                 "--json", str(out_json)]) == 0
    out = capsys.readouterr().out
    assert "16 steps" in out
    data = json.loads(out_json.read_text())
    assert data["length"] == 16
    assert [r["potential"] for r in data["trajectory"]] == list(range(17))


def test_plan_file_option(capsys):
    assert main(["plan", str(FLAGS_DOMAIN), str(FLAGS_PROBLEM), "--plan-file", str(FIG5), "--scale", "2"]) == 0
    out = capsys.readouterr().out
    assert "take(flagd,roomd)" in out and "plan by file" in out


def test_shipped_relative_paths_resolve_anywhere(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["plan", "pddl/flags/domain.pddl", "pddl/flags/problem.pddl", "--planner", "bfs"]) == 0


def test_errors_are_one_line_not_tracebacks(tmp_path):
    bad = tmp_path / "p.pddl"
    bad.write_text(FLAGS_PROBLEM.read_text().replace("(robot-in hallA)", "(robot-inn hallA)"))
    proc = subprocess.run([sys.executable, "-m", "planshape.cli.main", "plan", str(FLAGS_DOMAIN), str(bad)],
                          capture_output=True, text=True)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    assert "p.pddl:10:6: undefined predicate 'robot-inn'" in proc.stderr


def test_planners_command(capsys):
    assert main(["planners"]) == 0
    assert "symk-opt" in capsys.readouterr().out
