"""planshape reproduce never mixes up, loses or leaks: fingerprints, folder lock, interrupts, orphans, memory."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import psutil
import pytest

from planshape.cli.main import main
from planshape.errors import OutputLockedError
from planshape.experiments.reproduction.configs import select_configs
from planshape.experiments.reproduction.runner import expand, lock_output, read_meta, run_configs

TINY = ["--runs", "1", "--episodes", "100", "--jobs", "1", "--no-progress"]
CLI = [sys.executable, "-c", "import sys; from planshape.cli.main import main; sys.exit(main(sys.argv[1:]))"]


def npz_files(out: Path) -> list[Path]:
    return sorted((out / "runs").rglob("run*.npz"))


def complete_count(out: Path, configs) -> int:
    return sum(
        1
        for j in expand(configs)
        if j.path(out).exists()
        and (read_meta(j.path(out).with_suffix(".json")) or {}).get("fingerprint") == j.fingerprint
    )


def csv_rows(out: Path) -> list[dict]:
    with open(out / "summary.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_resume_redoes_runs_of_other_settings(tmp_path):
    cfg = select_configs(["fig3"], runs=1, episodes=100)
    run_configs(cfg, tmp_path, jobs=1, progress=False)
    before = {f: np.load(f)["env_return"].copy() for f in npz_files(tmp_path)}
    # Same episodes and seed, another learning rate: the old check (episodes, seed) reused every run.
    stats = run_configs([replace(cfg[0], alpha=0.3)], tmp_path, jobs=1, progress=False)
    assert stats.ran == 5 and stats.skipped == 0
    assert any(not np.array_equal(np.load(f)["env_return"], a) for f, a in before.items())
    # And back: the original settings are redone, bit for bit what they were.
    assert run_configs(cfg, tmp_path, jobs=1, progress=False).ran == 5
    for f, a in before.items():
        np.testing.assert_array_equal(np.load(f)["env_return"], a)
    # Same settings again: nothing to do.
    assert run_configs(cfg, tmp_path, jobs=1, progress=False).ran == 0


def test_truncated_json_or_missing_npz_is_redone(tmp_path):
    cfg = select_configs(["fig3"], runs=1, episodes=100)
    run_configs(cfg, tmp_path, jobs=1, progress=False)
    files = npz_files(tmp_path)
    js = files[0].with_suffix(".json")
    js.write_text(js.read_text()[:40])  # truncated JSON, the .npz is intact
    files[1].with_suffix(".json").write_text("[1, 2]")  # valid JSON, not a run's record
    files[2].unlink()  # the .json stays
    stats = run_configs(cfg, tmp_path, jobs=1, progress=False)
    assert stats.ran == 3 and stats.skipped == 2
    fps = {j.path(tmp_path): j.fingerprint for j in expand(cfg)}
    for f in files:
        assert f.exists() and read_meta(f.with_suffix(".json"))["fingerprint"] == fps[f]


def test_summary_describes_every_complete_config(tmp_path):
    out = tmp_path / "out"
    assert main(["reproduce", "--only", "fig7", *TINY, "--out", str(out)]) == 0
    assert main(["reproduce", "--only", "fig3", *TINY, "--out", str(out)]) == 0
    rows = csv_rows(out)
    assert sorted({r["config"] for r in rows}) == ["fig3", "fig7"] and len(rows) == 10
    doc = json.loads((out / "config.json").read_text())
    assert {c["name"]: c["complete_runs"] for c in doc["configs"]} == {"fig3": 5, "fig7": 5}
    report = (out / "report.md").read_text()
    assert "### fig7 (" in report and "### fig3 (" in report
    # fig3 again with other settings: its runs are replaced, fig7's still described, nothing mixed.
    assert main(["reproduce", "--only", "fig3", *TINY[:2], "--episodes", "120", *TINY[4:], "--out", str(out)]) == 0
    doc = json.loads((out / "config.json").read_text())
    assert {c["name"]: c["episodes"] for c in doc["configs"]} == {"fig3": 120, "fig7": 100}
    assert len(csv_rows(out)) == 10


def test_second_process_on_the_same_out_fails_at_once(tmp_path):
    out = tmp_path / "out"
    with lock_output(out):
        t0 = time.monotonic()
        p = subprocess.run([*CLI, "reproduce", "--only", "fig3", *TINY, "--out", str(out)],
                           capture_output=True, text=True, timeout=120)
        assert time.monotonic() - t0 < 60
    assert p.returncode == 1
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and f"pid {os.getpid()}" in lines[0], p.stderr
    assert not (out / "runs").exists()
    with lock_output(out), lock_output(out):  # re-entrant in one process, free again after
        pass


def test_lock_error_names_the_holder(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from planshape.experiments.reproduction.runner import lock_output\n"
        f"with lock_output({str(tmp_path)!r}):\n    print('held', flush=True); time.sleep(60)")],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(OutputLockedError, match=f"pid {holder.pid}"), lock_output(tmp_path):
            pass
    finally:
        holder.kill()
        holder.wait()
    with lock_output(tmp_path):  # the dead holder's lock went with it
        pass


# fig7 has 5 shapings: 60 runs of about 0.3 s each, so that a signal sent after the second run
# arrives long before the last (with 3 runs, a fast machine finished all 15 before the signal).
SLOW_RUNS = 12
SLOW_TOTAL = 5 * SLOW_RUNS
SLOW = ["reproduce", "--only", "fig7", "--runs", str(SLOW_RUNS), "--episodes", "4000", "--jobs", "2", "--no-progress"]


def _default_signals() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def wait_for(pred, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_keeps_complete_runs_and_restart_finishes(tmp_path, sig):
    out = tmp_path / "out"
    # As a foreground command gets them: a test runner started in the background (nohup, `&`) passes
    # SIGINT on as ignored, and Python then keeps ignoring it.
    p = subprocess.Popen([*CLI, *SLOW, "--out", str(out)], stderr=subprocess.PIPE, text=True,
                         preexec_fn=_default_signals)
    try:
        assert wait_for(lambda: len(npz_files(out)) >= 2, 120), "no run finished"
        workers = psutil.Process(p.pid).children(recursive=True)
        p.send_signal(sig)
        t0 = time.monotonic()
        rc = p.wait(timeout=30)
        assert time.monotonic() - t0 < 10
    finally:
        if p.poll() is None:
            p.kill()
    err = p.stderr.read().strip().splitlines()
    assert rc == 128 + sig and len(err) == 1 and "interrupted" in err[0], err
    assert not [w for w in workers if w.is_running() and w.status() != psutil.STATUS_ZOMBIE]
    configs = select_configs(["fig7"], runs=SLOW_RUNS, episodes=4000)
    done = complete_count(out, configs)
    assert 2 <= done < SLOW_TOTAL
    assert len(csv_rows(out)) == done == len(npz_files(out))
    mtimes = {f: f.stat().st_mtime_ns for f in npz_files(out)}
    assert main([*SLOW, "--out", str(out)]) == 0
    assert len(csv_rows(out)) == SLOW_TOTAL == complete_count(out, configs)
    assert all(f.stat().st_mtime_ns == m for f, m in mtimes.items())


def test_workers_die_with_the_parent(tmp_path):
    out = tmp_path / "out"
    p = subprocess.Popen([*CLI, *SLOW, "--out", str(out)], stderr=subprocess.DEVNULL)
    try:
        assert wait_for(lambda: len(psutil.Process(p.pid).children()) >= 2 and len(npz_files(out)) >= 1, 120)
        workers = psutil.Process(p.pid).children(recursive=True)
        p.kill()
        p.wait(timeout=10)
    finally:
        if p.poll() is None:
            p.kill()
    assert wait_for(lambda: not any(w.is_running() and w.status() != psutil.STATUS_ZOMBIE for w in workers), 5)
    n = len(npz_files(out))
    time.sleep(2)
    assert len(npz_files(out)) == n


def test_jobs_are_capped_and_memory_is_checked(tmp_path, capsys):
    cfg = select_configs(["fig3"], runs=1, episodes=100)
    stats = run_configs(cfg, tmp_path / "a", jobs=100000, progress=False)
    assert stats.workers == min(len(os.sched_getaffinity(0)), 5) and stats.ran == 5
    t0 = time.monotonic()
    rc = main(["reproduce", "--only", "fig3", "--runs", "1", "--episodes", str(10**13), "--no-progress",
               "--out", str(tmp_path / "b")])
    assert time.monotonic() - t0 < 30 and rc == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "memory" in err[0] and "available" in err[0], err
    assert not (tmp_path / "b" / "runs").exists()
