"""planshape scale: planners vs abstract-MDP enumeration on growing problems."""

import csv

from planshape.cli.main import main
from planshape.experiments.studies.scale import MDP, markdown_table, run_scale, sizes


def test_sizes():
    assert sizes([7, 10], None) == [(7, 3), (10, 5)]
    assert sizes([7, 10], [4]) == [(7, 4), (10, 4)]
    assert sizes([7, 10], [1, 2]) == [(7, 1), (10, 2)]


def test_run_scale_and_state_limit():
    rows = run_scale([(5, 2), (6, 6)], ["bfs"], timeout=30, state_limit=100)
    by = {(r.areas, r.method): r for r in rows}
    assert by[(5, "bfs")].status == "optimal"
    small = by[(5, MDP)]
    assert small.status == "ok" and small.states <= 5 * 4 and small.length == by[(5, "bfs")].length
    assert by[(6, MDP)].status == "state limit"  # 6 * 2**6 = 384 > 100
    table = markdown_table(rows)
    assert "state limit" in table and "| 5 | 2 |" in table


def test_scale_command_writes_csv_md_png(tmp_path, capsys):
    out = tmp_path / "scale"
    code = main(["scale", "--areas", "4", "6", "--flags", "2", "5", "--planners", "bfs",
                 "--state-limit", "50", "--out", str(out)])
    assert code == 0
    rows = list(csv.DictReader((out / "scale.csv").open()))
    assert len(rows) == 4 and {r["method"] for r in rows} == {"bfs", MDP}
    assert (out / "scale.png").stat().st_size > 1000
    assert "state limit" in (out / "scale.md").read_text()
    assert "areas" in capsys.readouterr().out
