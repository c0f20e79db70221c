"""`planshape study`: runs a study's jobs, writes its page and plots, resumes by fingerprint."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("minigrid")
pytest.importorskip("stable_baselines3")

from planshape.cli.main import main  # noqa: E402
from planshape.errors import ConfigurationError  # noqa: E402
from planshape.experiments.studies.doorkey import smoothed, steps_to_threshold  # noqa: E402
from planshape.experiments.studies.registry import get_study, study_names  # noqa: E402


def _mtimes(out):
    return {p.relative_to(out).as_posix(): p.stat().st_mtime_ns for p in (out / "runs").rglob("*.npz")}


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_quick_doorkey_writes_resumes_and_redoes_on_change(tmp_path, capsys):
    out = tmp_path / "dk"
    assert main(["study", "doorkey", "--quick", "--out", str(out), "--no-progress"]) == 0
    runs = _mtimes(out)
    assert sorted(runs) == [f"runs/DoorKey-5x5-v0/{c}/seed{s}.npz" for c in ("none", "plan") for s in (1000, 1001)]
    page = (out / "doorkey.md").read_text()
    assert "| DoorKey-5x5-v0/plan | 2 | 512 |" in page and "planshape study doorkey --quick" in page
    assert (out / "img" / "doorkey-doorkey-5x5-v0.png").stat().st_size > 1000
    meta = json.loads((out / "runs/DoorKey-5x5-v0/plan/seed1000.json").read_text())
    assert meta["config"]["potential"] == "plan" and len(meta["fingerprint"]) == 20
    with np.load(out / "runs/DoorKey-5x5-v0/plan/seed1000.npz") as a:
        assert int(a["timesteps"]) >= 512 and a["episode_end"].size == a["env_return"].size
    assert "4 runs (4 run, 0 reused)" in capsys.readouterr().out

    # Resuming redoes nothing ...
    assert main(["study", "doorkey", "--quick", "--out", str(out), "--no-progress"]) == 0
    assert "4 runs (0 run, 4 reused)" in capsys.readouterr().out
    assert _mtimes(out) == runs

    # ... a changed fingerprint redoes that run only (here: a tampered record of seed 1001) ...
    path = out / "runs/DoorKey-5x5-v0/none/seed1001.json"
    meta = json.loads(path.read_text())
    path.write_text(json.dumps(dict(meta, fingerprint="0" * 20)))
    # ... and a changed setting (three seeds) runs the new seed.
    assert main(["study", "doorkey", "--quick", "--seeds", "3", "--out", str(out), "--no-progress"]) == 0
    assert "6 runs (3 run, 3 reused)" in capsys.readouterr().out
    after = _mtimes(out)
    assert after["runs/DoorKey-5x5-v0/plan/seed1000.npz"] == runs["runs/DoorKey-5x5-v0/plan/seed1000.npz"]
    assert after["runs/DoorKey-5x5-v0/none/seed1001.npz"] != runs["runs/DoorKey-5x5-v0/none/seed1001.npz"]
    assert "runs/DoorKey-5x5-v0/plan/seed1002.npz" in after


def test_same_seed_same_numbers(tmp_path):
    study = get_study("doorkey")
    job = study.make_jobs(True, 1)[1]
    a, b = study.run(job), study.run(job)
    assert job.condition.endswith("/plan")
    for key in a:
        assert np.array_equal(a[key], b[key]), key


def test_unknown_study_lists_the_names(capsys):
    assert main(["study", "doorkeys", "--quick"]) == 1
    err = capsys.readouterr().err
    assert "no study named 'doorkeys' (did you mean 'doorkey'?)" in err and "planshape study --list" in err
    with pytest.raises(ConfigurationError, match="known: doorkey, taxi, unlockpickup"):
        get_study("nope")
    assert {"doorkey", "unlockpickup"} <= set(study_names())


def test_bad_arguments_and_publish_outside_the_repository(tmp_path, monkeypatch, capsys):
    with pytest.raises(SystemExit) as exit_:  # a usage error, found when the arguments are parsed
        main(["study", "doorkey", "--quick", "--seeds", "0", "--out", str(tmp_path)])
    assert exit_.value.code == 2
    assert "argument --seeds: expected a whole number >= 1, got '0'" in capsys.readouterr().err
    monkeypatch.chdir(tmp_path)
    assert main(["study", "doorkey", "--quick", "--publish"]) == 1
    assert "run it from the repository root" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # nothing written into the current folder


def test_measures_on_a_known_run():
    arrays = {"episode_end": np.array([10, 20, 30, 40]), "env_return": np.array([0.0, 1.0, 1.0, 0.0])}
    assert steps_to_threshold(arrays, threshold=1.0, window=2) == 30
    assert steps_to_threshold(arrays, threshold=1.1, window=2) is None
    curve = smoothed(arrays, np.array([5, 20, 40]), window=2)
    assert np.isnan(curve[0]) and curve[1] == 0.5 and curve[2] == 0.5
