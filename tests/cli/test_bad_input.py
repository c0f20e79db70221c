"""Every bad input to every ``planshape`` command: one line on stderr, a non-zero status, no traceback.

The cases run in-process through :func:`planshape.cli.main.main` (an exception escaping it is a
traceback the console script would print); the broken pipe and ``--debug`` run as subprocesses.
Each case is cheap: validation happens before any planning or learning.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from paths import FIG5, FLAGS_DOMAIN, FLAGS_PROBLEM
from planshape.cli.main import main


@pytest.fixture
def where(tmp_path: Path) -> dict[str, str]:
    """Copies of the inputs (a case that overwrote one must not touch the repository) and bad outputs."""
    d = tmp_path / "domain.pddl"
    p = tmp_path / "problem.pddl"
    shutil.copy(FLAGS_DOMAIN, d)
    shutil.copy(FLAGS_PROBLEM, p)
    folder = tmp_path / "folder"
    folder.mkdir()
    afile = tmp_path / "afile"
    afile.write_text("keep me\n")
    deep = tmp_path / "deep.pddl"
    # A goal of 3000 nested (and ...): the readers' recursive walks would overflow the stack.
    deep.write_text(FLAGS_PROBLEM.read_text().replace("(:goal (and", "(:goal " + "(and " * 3000 + "(and")
                    .rstrip().removesuffix("))") + ")" * 3000 + "))\n")
    fig5 = tmp_path / "fig5.plan"
    shutil.copy(FIG5, fig5)
    bad_cost = tmp_path / "bad-cost.plan"
    bad_cost.write_text(FIG5.read_text() + "\n; cost = abc\n")
    png_dir = tmp_path / "dir.png"
    png_dir.mkdir()
    return {
        "PNG_DIR": str(png_dir),
        "D": str(d), "P": str(p), "DIR": str(folder), "FILE": str(afile), "UNDER_FILE": str(afile / "x.json"),
        # /proc takes no new files (as root too): the read-only case.
        "RO": "/proc/planshape-no-such-folder/x.json", "DEEP": str(deep), "BAD_COST": str(bad_cost),
        "OUT": str(tmp_path / "out"), "FIG5": str(fig5),
    }


# (id, argv with {NAME} placeholders filled from `where`)
CASES = [
    # plan
    ("plan-json-dir", "plan {D} {P} --planner bfs --json {DIR}"),
    ("plan-json-under-file", "plan {D} {P} --planner bfs --json {UNDER_FILE}"),
    ("plan-json-readonly", "plan {D} {P} --planner bfs --json {RO}"),
    ("plan-json-empty", ["plan", "{D}", "{P}", "--planner", "bfs", "--json", ""]),
    ("plan-json-is-domain", "plan {D} {P} --planner bfs --json {D}"),
    ("plan-json-is-problem", "plan {D} {P} --planner bfs --json {P}"),
    ("plan-json-is-plan-file", "plan {D} {P} --plan-file {FIG5} --json {FIG5}"),
    ("plan-timeout-nan", "plan {D} {P} --planner bfs --timeout nan"),
    ("plan-timeout-inf", "plan {D} {P} --planner pyperplan --timeout inf"),
    ("plan-timeout-huge", "plan {D} {P} --planner pyperplan --timeout 1e308"),
    ("plan-timeout-zero", "plan {D} {P} --planner pyperplan --timeout 0"),
    ("plan-scale-nan", "plan {D} {P} --planner bfs --scale nan"),
    ("plan-deep-nesting", "plan {D} {DEEP} --planner bfs"),
    ("plan-cost-abc", "plan {D} {P} --plan-file {BAD_COST}"),
    ("plan-plan-file-empty", ["plan", "{D}", "{P}", "--plan-file", ""]),
    ("plan-domain-is-dir", "plan {DIR} {P} --planner bfs"),
    # compare
    ("compare-unknown-planner", "compare {D} {P} --planners bfs no-such-planner"),
    ("compare-json-dir", "compare {D} {P} --planners bfs --json {DIR}"),
    ("compare-json-under-file", "compare {D} {P} --planners bfs --json {UNDER_FILE}"),
    ("compare-json-readonly", "compare {D} {P} --planners bfs --json {RO}"),
    ("compare-json-empty", ["compare", "{D}", "{P}", "--planners", "bfs", "--json", ""]),
    ("compare-json-is-problem", "compare {D} {P} --planners bfs --json {P}"),
    ("compare-timeout-nan", "compare {D} {P} --planners bfs --timeout nan"),
    ("compare-timeout-inf", "compare {D} {P} --planners pyperplan --timeout inf"),
    ("compare-runs-zero", "compare {D} {P} --planners bfs --env correct --runs 0"),
    ("compare-episodes-zero", "compare {D} {P} --planners bfs --env correct --episodes 0"),
    ("compare-seed-negative", "compare {D} {P} --planners bfs --env correct --seed -1"),
    ("compare-deep-nesting", "compare {D} {DEEP} --planners bfs"),
    # reproduce
    ("reproduce-quick-runs-zero", "reproduce --quick --runs 0 --out {OUT}"),
    ("reproduce-quick-episodes-zero", "reproduce --quick --episodes 0 --out {OUT}"),
    ("reproduce-seed-negative", "reproduce --quick --seed -1 --out {OUT}"),
    ("reproduce-jobs-zero", "reproduce --quick --jobs 0 --out {OUT}"),
    ("reproduce-out-file", "reproduce --quick --only fig3 --out {FILE}"),
    ("reproduce-out-under-file", "reproduce --quick --only fig3 --out {UNDER_FILE}"),
    ("reproduce-out-readonly", "reproduce --quick --only fig3 --out {RO}"),
    ("reproduce-out-empty", ["reproduce", "--quick", "--only", "fig3", "--out", ""]),
    # bench
    ("bench-episodes-zero", "bench --episodes 0"),
    ("bench-generic-episodes-zero", "bench --generic-episodes 0"),
    ("bench-estimate-negative", "bench --estimate-episodes -1"),
    ("bench-jobs-zero", "bench --jobs 0"),
    ("bench-wrapper-seed-negative", "bench wrapper --seed -1"),
    ("bench-wrapper-steps-zero", "bench wrapper --steps 0"),
    ("bench-wrapper-block-zero", "bench wrapper --block 0"),
    # generate
    ("generate-out-dir", "generate flags --areas 3 --flags 1 --out {DIR}"),
    ("generate-out-under-file", "generate flags --areas 3 --flags 1 --out {UNDER_FILE}"),
    ("generate-out-readonly", "generate flags --areas 3 --flags 1 --out {RO}"),
    ("generate-out-empty", ["generate", "flags", "--areas", "3", "--flags", "1", "--out", ""]),
    ("generate-seed-negative", "generate flags --areas 3 --flags 1 --seed -1"),
    ("generate-areas-zero", "generate flags --areas 0 --flags 1"),
    ("generate-costs-out-file", "generate costs --out {FILE}"),
    ("generate-costs-out-readonly", "generate costs --out /proc/planshape-no-such-folder"),
    # scale
    ("scale-state-limit-nan", "scale --areas 4 --planners bfs --state-limit nan --out {OUT}"),
    ("scale-timeout-inf", "scale --areas 4 --planners bfs --timeout inf --out {OUT}"),
    ("scale-timeout-nan", "scale --areas 4 --planners bfs --timeout nan --out {OUT}"),
    ("scale-seed-negative", "scale --areas 4 --planners bfs --seed -1 --out {OUT}"),
    ("scale-out-file", "scale --areas 4 --planners bfs --out {FILE}"),
    ("scale-out-under-file", "scale --areas 4 --planners bfs --out {UNDER_FILE}"),
    ("scale-out-readonly", "scale --areas 4 --planners bfs --out /proc/planshape-no-such-folder"),
    ("scale-out-empty", ["scale", "--areas", "4", "--planners", "bfs", "--out", ""]),
    ("scale-unknown-planner", "scale --areas 4 --planners no-such-planner --out {OUT}"),
    # study
    ("study-jobs-zero", "study doorkey --quick --jobs 0 --out {OUT}"),
    ("study-seeds-zero", "study doorkey --quick --seeds 0 --out {OUT}"),
    ("study-out-file", "study doorkey --quick --out {FILE}"),
    ("study-unknown", "study no-such-study --out {OUT}"),
    # sweep
    ("sweep-unknown-config", "sweep fig33 --grid alpha=0.1 --out {OUT}"),
    ("sweep-misspelt-field", "sweep fig3 --grid alhpa=0.1 --out {OUT}"),
    ("sweep-bad-value", "sweep fig3 --grid planning_steps=ten --out {OUT}"),
    ("sweep-duplicate-value", "sweep fig3 --grid offset=16,16.0 --out {OUT}"),
    ("sweep-no-grid", "sweep fig3 --out {OUT}"),
    ("sweep-unknown-shaping", "sweep fig3 --grid alpha=0.1 --shapings plna --out {OUT}"),
    ("sweep-runs-zero", "sweep fig3 --grid alpha=0.1 --runs 0 --out {OUT}"),
    ("sweep-out-file", "sweep fig3 --grid alpha=0.1 --out {FILE}"),
    ("sweep-address-without-ray", "sweep fig3 --grid alpha=0.1 --address 127.0.0.1:6379 --out {OUT}"),
    ("sweep-json-dir", "sweep fig3 --grid alpha=0.1 --runs 1 --episodes 10 --json {DIR} --out {OUT}"),
    # show
    ("show-flags-unknown-pair", "show flags --pair no-such-pair --out {OUT}.png"),
    ("show-flags-unknown-map", "show flags --map no-such-map --out {OUT}.png"),
    ("show-flags-unknown-flag", "show flags --flags A,Q --out {OUT}.png"),
    ("show-flags-unknown-potential", "show flags --potential plna --out {OUT}.png"),
    ("show-flags-not-png", "show flags --out {OUT}.jpg"),
    ("show-flags-no-out", "show flags"),
    ("show-flags-out-empty", ["show", "flags", "--out", ""]),
    ("show-flags-out-under-file", "show flags --out {FILE}/x.png"),
    ("show-flags-out-readonly", "show flags --out /proc/planshape-no-such-folder/x.png"),
    ("show-plan-out-dir", "show plan {D} {P} --plan-file {FIG5} --out {DIR}/sub.png/"),
    ("show-plan-out-is-dir", "show plan {D} {P} --plan-file {FIG5} --out {PNG_DIR}"),
    ("show-plan-not-png", "show plan {D} {P} --plan-file {FIG5} --out {D}"),
    ("show-plan-per-row-one", "show plan {D} {P} --plan-file {FIG5} --per-row 1 --out {OUT}.png"),
    ("show-knowledge-not-png", "show knowledge --out {OUT}.jpg"),
    ("show-knowledge-missing-revised", "show knowledge --revised {DIR}/no-such.pddl --out {OUT}.png"),
    ("show-knowledge-revised-is-domain", "show knowledge --revised {D} --out {OUT}.png"),
    ("show-knowledge-revise-and-revised", "show knowledge --revise --revised {P} --out {OUT}.png"),
    ("show-knowledge-revise-zero-episodes", "show knowledge --revise --episodes 0 --out {OUT}.png"),
    ("show-knowledge-revise-with-map", "show knowledge --map correct --revise --out {OUT}.png"),
    # planners (takes no options) and the global parser
    ("planners-extra-argument", "planners --bogus"),
    ("unknown-command", "no-such-command"),
]


def _argv(spec: str | list[str], where: dict[str, str]) -> list[str]:
    parts = spec.split() if isinstance(spec, str) else spec
    return [p.format(**where) for p in parts]


@pytest.mark.parametrize("spec", [c[1] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_and_a_failure(spec, where, capsys):
    before = {k: Path(where[k]).read_bytes() for k in ("D", "P", "FILE")}
    try:
        status = main(_argv(spec, where))
    except SystemExit as exc:  # argparse's own exit
        status = exc.code
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert status not in (0, None), f"exit status {status!r}; stderr: {err}"
    assert "Traceback" not in err
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}: {err}"
    assert lines[0].startswith("planshape")
    # Inputs and unrelated files are never overwritten by a refused run.
    assert {k: Path(where[k]).read_bytes() for k in before} == before


def test_bad_value_is_shown(where, capsys):
    with pytest.raises(SystemExit):
        main(_argv("plan {D} {P} --timeout nan", where))
    assert "'nan'" in capsys.readouterr().err


def test_every_subcommand_is_covered():
    from planshape.cli.main import _COMMANDS

    covered = {c[1].split()[0] if isinstance(c[1], str) else c[1][0] for c in CASES}
    assert {name.removesuffix("_cmd") for name in _COMMANDS} <= covered


def test_unknown_planner_in_compare_names_it(where, capsys):
    assert main(_argv("compare {D} {P} --planners bfs no-such-planner", where)) == 1
    assert "no-such-planner" in capsys.readouterr().err


def test_compare_fails_when_every_backend_fails(tmp_path, capsys):
    # roomE loses its only door: its flags cannot be taken, and no backend finds a plan.
    problem = tmp_path / "unsolvable.pddl"
    text = FLAGS_PROBLEM.read_text().replace("(next-to roomC roomE) (next-to roomE roomC)", "")
    assert "roomE roomC" not in text
    problem.write_text(text)
    status = main(["compare", str(FLAGS_DOMAIN), str(problem), "--planners", "bfs"])
    captured = capsys.readouterr()
    assert status == 1
    assert "bfs" in captured.out  # the table is still printed
    assert len(captured.err.strip().splitlines()) == 1 and "no backend" in captured.err


def _cli(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "planshape.cli.main", *args], capture_output=True, text=True,
                          **kw)


def test_broken_pipe_exits_quietly(tmp_path):
    # A large problem to standard output, read by a consumer that is gone before the first write
    # (`true` exits at once; the interpreter takes far longer to start).
    err = tmp_path / "err"
    cmd = (f"{sys.executable} -m planshape.cli.main generate flags --areas 3000 --flags 100 2>{err}; "
           "echo $? > " + str(tmp_path / "rc"))
    subprocess.run(f"({cmd}) | true", shell=True, check=True)
    assert err.read_text() == ""
    assert int((tmp_path / "rc").read_text()) == 141


def test_debug_shows_the_traceback_of_an_unexpected_error(tmp_path):
    # An unexpected error (not a PlanshapeError, not an OSError): a KeyError from a command,
    # injected by running main() under a patched planners() in a child interpreter.
    code = (
        "import sys, planshape.cli.planners_cmd as m\n"
        "def boom(): raise KeyError('injected')\n"
        "m.planners = boom\n"
        "from planshape.cli.main import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    plain = subprocess.run([sys.executable, "-c", code, "planners"], capture_output=True, text=True)
    assert plain.returncode == 1
    assert "Traceback" not in plain.stderr
    assert len(plain.stderr.strip().splitlines()) == 1
    assert "run with --debug for the traceback" in plain.stderr
    debug = subprocess.run([sys.executable, "-c", code, "--debug", "planners"], capture_output=True, text=True)
    assert debug.returncode == 1
    assert "Traceback" in debug.stderr and "KeyError: 'injected'" in debug.stderr


def test_deep_nesting_names_file_line_column(where):
    proc = _cli("plan", where["D"], where["DEEP"], "--planner", "bfs")
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    assert f"{where['DEEP']}:20:" in proc.stderr and "nest" in proc.stderr


def test_file_too_large_says_how_to_raise_the_limit(where):
    env = dict(os.environ, PLANSHAPE_MAX_PDDL_MB="0.0001")
    proc = _cli("plan", where["D"], where["P"], "--planner", "bfs", env=env)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    assert "PLANSHAPE_MAX_PDDL_MB" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_missing_parent_of_json_is_created(where, tmp_path, capsys):
    out = tmp_path / "new" / "sub" / "plan.json"
    assert main(_argv("plan {D} {P} --planner bfs --json", where) + [str(out)]) == 0
    assert out.is_file()
