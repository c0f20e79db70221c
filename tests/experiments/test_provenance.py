"""Runs are fingerprinted with planshape's code, not only its version: a change of code is a change of settings."""

from __future__ import annotations

import shutil

from planshape.experiments import provenance
from planshape.experiments.provenance import PACKAGE_DIR, code_identity, planshape_version, source_digest
from planshape.experiments.reproduction import runner
from planshape.experiments.reproduction.configs import select_configs
from planshape.experiments.reproduction.runner import expand, versions
from planshape.experiments.studies import registry
from planshape.experiments.studies.base import StudyJob


def test_the_digest_follows_every_python_file_and_nothing_else(tmp_path):
    copy = tmp_path / "planshape"
    shutil.copytree(PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    base = source_digest(copy)
    assert base == source_digest(PACKAGE_DIR) and len(base) == 64
    engine = copy / "experiments" / "compiled" / "engine.py"
    text = engine.read_text()
    engine.write_text(text.replace("def ", "def  ", 1))  # one space more
    assert source_digest(copy) != base
    engine.write_text(text)
    assert source_digest(copy) == base
    (copy / "notes.txt").write_text("not code")
    assert source_digest(copy) == base
    (copy / "extra.py").write_text("")  # an empty module is still code the package has
    assert source_digest(copy) != base
    # The same bytes under another name are another package.
    (copy / "extra.py").rename(copy / "other.py")
    moved = source_digest(copy)
    assert moved != base and (copy / "other.py").exists()


def test_code_identity_is_the_version_and_the_digest():
    assert code_identity() == f"{planshape_version()}+{source_digest()[:16]}"
    assert versions()["planshape_code"] == code_identity()


def test_reproduction_and_study_fingerprints_change_with_the_code(monkeypatch):
    cfg = select_configs(["fig3"], runs=1, episodes=100)
    job = StudyJob("s", "c", 0, {"a": 1})
    before = ([j.fingerprint for j in expand(cfg)], registry.fingerprint(job, ()))
    assert before == ([j.fingerprint for j in expand(cfg)], registry.fingerprint(job, ()))
    other = f"{planshape_version()}+0000000000000000"
    monkeypatch.setattr(runner, "code_identity", lambda: other)
    monkeypatch.setattr(registry, "code_identity", lambda: other)
    after = ([j.fingerprint for j in expand(cfg)], registry.fingerprint(job, ()))
    assert all(a != b for a, b in zip(before[0], after[0], strict=True)) and before[1] != after[1]
    assert provenance.code_identity() != other
