"""Random flag problems: valid, solvable, deterministic, of the asked size."""

import pytest

from paths import FLAGS_DOMAIN
from planshape.cli.main import main
from planshape.envs.generate import door_graph, generate_flags_problem
from planshape.errors import ConfigurationError
from planshape.planning import load_task, solve


def _task(tmp_path, text, name="p.pddl"):
    path = tmp_path / name
    path.write_text(text)
    return load_task(FLAGS_DOMAIN, path)


@pytest.mark.parametrize(("areas", "flags", "seed"), [(2, 1, 3), (3, 0, 0), (7, 6, 1), (15, 7, 2)])
def test_generated_problems_are_solvable_and_sized(tmp_path, areas, flags, seed):
    task = _task(tmp_path, generate_flags_problem(areas, flags, seed))
    assert len(task.lifted.objects_of("area")) == areas
    assert len(task.lifted.objects_of("flag")) == flags
    assert sum(1 for g in task.goal if g.startswith("taken(")) == flags
    plan = solve(task, "bfs", timeout=30)
    assert plan.length >= flags and all(g in plan.states[-1] for g in task.goal if g.startswith("taken("))


def test_deterministic_per_seed():
    assert generate_flags_problem(10, 5, 7) == generate_flags_problem(10, 5, 7)
    assert generate_flags_problem(10, 5, 7) != generate_flags_problem(10, 5, 8)


def test_door_graph_is_connected_and_symmetric(tmp_path):
    import numpy as np

    edges = door_graph(30, np.random.default_rng(0))
    seen, todo = {0}, [0]
    while todo:
        a = todo.pop()
        for x, y in edges:
            for u, v in ((x, y), (y, x)):
                if u == a and v not in seen:
                    seen.add(v)
                    todo.append(v)
    assert seen == set(range(30)) and len(edges) >= 29 + 30 // 4 - 2
    task = _task(tmp_path, generate_flags_problem(30, 2, 0))
    nxt = {a for a in task.init if a.startswith("next-to(")}
    assert all(f"next-to({b},{a})" in nxt for a, b in (x[8:-1].split(",") for x in nxt))


def test_fast_downward_solves_a_larger_one(tmp_path):
    task = _task(tmp_path, generate_flags_problem(20, 8, 4))
    assert solve(task, "fast-downward", timeout=60).length > 0


def test_bad_sizes():
    with pytest.raises(ConfigurationError):
        generate_flags_problem(0, 1)
    with pytest.raises(ConfigurationError):
        generate_flags_problem(3, -1)


def test_generate_command(tmp_path, capsys):
    out = tmp_path / "gen.pddl"
    assert main(["generate", "flags", "--areas", "5", "--flags", "2", "--seed", "1", "--out", str(out)]) == 0
    assert out.read_text() == generate_flags_problem(5, 2, 1)
    assert main(["generate", "flags", "--areas", "5", "--flags", "2", "--seed", "1"]) == 0
    assert capsys.readouterr().out == generate_flags_problem(5, 2, 1)


def test_generate_refuses_to_overwrite_without_force(tmp_path, capsys):
    out = tmp_path / "gen.pddl"
    out.write_text("mine")
    args = ["generate", "flags", "--areas", "5", "--flags", "2", "--seed", "1", "--out", str(out)]
    assert main(args) == 1
    assert "exists; pass --force" in capsys.readouterr().err and out.read_text() == "mine"
    assert main([*args, "--force"]) == 0 and out.read_text() == generate_flags_problem(5, 2, 1)


def test_generate_costs_needs_an_out_folder_and_keeps_existing_files(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(["generate", "costs", "correct"])  # no --out: nothing is written into the current folder
    assert exit_.value.code == 2 and list(tmp_path.iterdir()) == []
    out = tmp_path / "pddl"
    assert main(["generate", "costs", "correct", "--out", str(out)]) == 0
    domain = out / "domain.pddl"
    domain.write_text("edited")
    assert main(["generate", "costs", "correct", "--out", str(out)]) == 1
    assert "pass --force" in capsys.readouterr().err and domain.read_text() == "edited"
    assert main(["generate", "costs", "correct", "--out", str(out), "--force"]) == 0
    assert domain.read_text() != "edited"
