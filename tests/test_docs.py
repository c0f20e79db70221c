"""The docs' examples run as written."""

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"


def _python_blocks(page):
    return re.findall(r"```python\n(.*?)```", (DOCS / page).read_text(), flags=re.S)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_shaping_a_new_environment_example_runs(capsys):
    blocks = _python_blocks("shaping-a-new-environment.md")
    assert blocks
    namespace: dict = {}
    exec(blocks[-1], namespace)  # the full example is the last block
    out = capsys.readouterr().out
    assert "move(row0,row1)" in out
    assert "1 0.0 0.3167" in out


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_readme_example_runs(tmp_path, monkeypatch):
    readme = (DOCS.parent / "README.md").read_text()
    block = re.findall(r"```python\n(.*?)```", readme, flags=re.S)[0]
    monkeypatch.chdir(tmp_path)  # relative PDDL paths resolve to the shipped files
    namespace: dict = {}
    exec(block, namespace)
    env = namespace["env"]
    _, info = env.reset(seed=0)
    assert info["planshape"]["plan_step"] == 0 and env.plan.length == 16


def test_knowledge_revision_example_runs(tmp_path, monkeypatch, capsys):
    [block] = _python_blocks("knowledge-revision.md")
    monkeypatch.chdir(tmp_path)  # relative PDDL paths resolve to the shipped files; out/ is written here
    exec(block, {})
    out = capsys.readouterr().out
    assert "episode 2: added next-to(roomb,roome), next-to(roome,roomb); new plan of 14 step(s) by bfs" in out
    assert "14 [['next-to(roomb,roome)', 'next-to(roome,roomb)']]" in out
    import json

    from planshape import load_task

    [event] = [json.loads(line) for line in (tmp_path / "out" / "revisions.jsonl").read_text().splitlines()]
    assert event["plan_length"] == 14
    task = load_task(DOCS.parent / "pddl" / "flags" / "domain.pddl", tmp_path / "out" / "revised-problem.pddl")
    assert "next-to(roome,roomb)" in task.init


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_revision_in_several_envs_example_runs(tmp_path, monkeypatch, capsys):
    pytest.importorskip("stable_baselines3")
    page = (DOCS / "episode-problems.md").read_text()
    [(block, expected)] = re.findall(r"```python\n([^`]*?revise=.*?)```\n\n```text\n(.*?)```", page, flags=re.S)
    monkeypatch.chdir(tmp_path)  # relative PDDL paths resolve to the shipped files; out/ is written here
    exec(block, {})
    out = capsys.readouterr().out
    assert out == expected
    logs = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert logs == [f"revisions-{i}.jsonl" for i in range(4)]  # one log per env
