"""The executors against a real local Ray cluster: the same files as the local pool, killed workers, failed jobs."""

from __future__ import annotations

import csv
import hashlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import psutil
import pytest

from planshape.cli.main import main
from planshape.errors import ConfigurationError, JobsFailedError, MissingDependencyError
from planshape.experiments.executors import LocalExecutor, RayExecutor
from planshape.experiments.reproduction.configs import select_configs
from planshape.experiments.reproduction.runner import expand, job_name, run_configs

pytestmark = pytest.mark.ray

SMALL = ["--only", "fig3", "fig7", "--runs", "2", "--episodes", "300", "--no-progress"]
# fig7 (Dyna-Q, 5 shapings) x 2 runs: 10 jobs of about 0.3 s, long enough to kill one mid-run.
FAULT = select_configs(["fig7"], runs=2, episodes=3000)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _reachable(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


@pytest.fixture(scope="module")
def cluster():
    """A 2-CPU Ray head on 127.0.0.1 (``ray start --block``: stopping it stops only what it started)."""
    pytest.importorskip("ray")
    ray_cli = shutil.which("ray", path=os.path.dirname(sys.executable)) or shutil.which("ray")
    if ray_cli is None:
        pytest.skip("the ray command is not installed")
    port = _free_port()
    # Short: Ray's socket paths below it must fit in 107 bytes.
    temp = tempfile.mkdtemp(prefix="rt", dir="/tmp")
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    # The workers must import this checkout's planshape, as the test process does.
    env["PYTHONPATH"] = os.pathsep.join(p for p in [str(Path(__file__).parents[2] / "src"),
                                                   env.get("PYTHONPATH", "")] if p)
    head = subprocess.Popen(
        [ray_cli, "start", "--head", "--block", "--node-ip-address=127.0.0.1", f"--port={port}", "--num-cpus=2",
         "--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={temp}"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 60
        while not _reachable(port):
            assert head.poll() is None, "ray start exited"
            assert time.monotonic() < deadline, "the Ray head did not come up in 60 s"
            time.sleep(0.2)
        yield {"address": f"127.0.0.1:{port}", "head": head}
    finally:
        procs = psutil.Process(head.pid).children(recursive=True) if head.poll() is None else []
        head.send_signal(signal.SIGTERM)  # ray start --block stops the processes it started
        try:
            head.wait(30)
        except subprocess.TimeoutExpired:
            head.kill()
        for p in procs:
            if p.is_running():
                p.kill()
        shutil.rmtree(temp, ignore_errors=True)


def _hashes(out: Path, suffix: str = ".npz") -> dict[str, str]:
    return {str(f.relative_to(out)): hashlib.sha256(f.read_bytes()).hexdigest()
            for f in sorted((out / "runs").rglob(f"run*{suffix}"))}


def _rows(out: Path) -> list[dict]:
    # `seconds` is the run's compute time: the one column that differs between two computations.
    with open(out / "summary.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k != "seconds"} for r in csv.DictReader(f)]


def _meta(out: Path) -> dict[str, dict]:
    # `seconds` and `pid` (the computing process) differ; every other key must be equal.
    return {str(f.relative_to(out)): {k: v for k, v in json.loads(f.read_text()).items() if k not in ("seconds", "pid")}
            for f in sorted((out / "runs").rglob("run*.json"))}


def _run_files(out: Path) -> list[str]:
    return sorted(str(f.relative_to(out)) for f in (out / "runs").rglob("*") if f.is_file())


def _ray_workers(head: subprocess.Popen) -> list[psutil.Process]:
    """The cluster's worker processes running a task (Ray titles them ``ray::<function>``)."""
    found = []
    for p in psutil.Process(head.pid).children(recursive=True):
        try:
            if p.cmdline()[:1] and p.cmdline()[0].startswith("ray::_call_ray"):
                found.append(p)
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            pass
    return found


class _Killer(threading.Thread):
    """Kills the first Ray worker seen running a task (SIGKILL, as the OOM killer would)."""

    def __init__(self, head: subprocess.Popen) -> None:
        super().__init__(daemon=True)
        self.head = head
        self.killed: int | None = None
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            for p in _ray_workers(self.head):
                try:
                    p.kill()
                    self.killed = p.pid
                    return
                except psutil.NoSuchProcess:
                    pass
            time.sleep(0.01)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The FAULT configs run by the local pool: the files every other run must equal."""
    out = tmp_path_factory.mktemp("reference")
    run_configs(FAULT, out, jobs=2, progress=False)
    return out


def test_ray_writes_the_same_files_as_the_local_pool(cluster, tmp_path):
    # The criterion: reproduce --quick on a cluster gives the local run's files and report.
    quick = ["reproduce", "--quick", "--no-progress"]
    local, ray_out = tmp_path / "local", tmp_path / "ray"
    assert main([*quick, "--jobs", "2", "--out", str(local)]) == 0
    assert main([*quick, "--executor", "ray", "--address", cluster["address"], "--out", str(ray_out)]) == 0
    npz = _hashes(local)
    assert len(npz) == 321 and _hashes(ray_out) == npz  # every .npz byte for byte
    assert _meta(ray_out) == _meta(local)
    assert _rows(ray_out) == _rows(local) and len(_rows(local)) == 321
    assert _run_files(ray_out) == _run_files(local)  # no temporaries, nothing extra
    assert (ray_out / "report.md").read_bytes() == (local / "report.md").read_bytes()


def test_a_killed_worker_is_retried_and_every_run_written_once(cluster, reference, tmp_path):
    killer = _Killer(cluster["head"])
    killer.start()
    try:
        with RayExecutor(address=cluster["address"]) as ex:
            stats = run_configs(FAULT, tmp_path, progress=False, executor=ex)
    finally:
        killer.stop.set()
        killer.join()
    assert killer.killed is not None, "no worker was seen running a task"
    assert stats.ran == stats.jobs == 10
    assert _run_files(tmp_path) == _run_files(reference)
    assert _hashes(tmp_path) == _hashes(reference)
    assert _rows(tmp_path) == _rows(reference)


def test_a_failed_job_is_named_and_the_others_complete(cluster, reference, tmp_path, capfd):
    killer = _Killer(cluster["head"])
    killer.start()
    try:
        # No retries: the killed worker's job fails for good, as a job that raises does.
        with RayExecutor(address=cluster["address"], max_retries=0) as ex, \
                pytest.raises(JobsFailedError, match="1 of 10 runs failed") as info:
            run_configs(FAULT, tmp_path, progress=False, executor=ex)
    finally:
        killer.stop.set()
        killer.join()
    assert killer.killed is not None
    ((name, exc),) = info.value.failures
    assert name in str(info.value) and "run the same command again" in str(info.value)
    assert f"run {name} failed" in capfd.readouterr().err
    done = _hashes(tmp_path)
    ref = _hashes(reference)
    assert len(done) == 9 and all(ref[f] == h for f, h in done.items())
    assert f"runs/{name}.npz" not in done and len(_rows(tmp_path)) == 9
    # Resuming redoes only that run.
    stats = run_configs(FAULT, tmp_path, jobs=1, progress=False)
    assert stats.ran == 1 and _hashes(tmp_path) == ref


CLI = [sys.executable, "-c", "import sys; from planshape.cli.main import main; sys.exit(main(sys.argv[1:]))"]


def test_the_driver_killed_with_sigkill_resumes_like_the_local_executor(cluster, tmp_path):
    # The driver is the only writer: killed hard mid-run it leaves complete runs and no half file, and
    # the same command into the same folder finishes the rest with the local pool's bytes.
    args = ["reproduce", "--only", "fig7", "--runs", "4", "--episodes", "3000", "--no-progress"]
    local, out = tmp_path / "local", tmp_path / "ray"
    assert main([*args, "--jobs", "2", "--out", str(local)]) == 0
    ray_args = [*args, "--executor", "ray", "--address", cluster["address"], "--out", str(out)]
    driver = subprocess.Popen([*CLI, *ray_args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while not (out / "runs").is_dir() or not any((out / "runs").rglob("run*.npz")):
            assert driver.poll() is None, "the driver ended before any run was written"
            assert time.monotonic() < deadline, "no run was written in 120 s"
            time.sleep(0.01)
        driver.kill()
        driver.wait(30)
    finally:
        if driver.poll() is None:
            driver.kill()
    written = _hashes(out)
    assert 1 <= len(written) < 20, len(written)  # killed mid-run
    assert all(_hashes(local)[f] == h for f, h in written.items())
    assert main(ray_args) == 0
    assert _hashes(out) == _hashes(local)
    assert _meta(out) == _meta(local) and _rows(out) == _rows(local)
    assert _run_files(out) == _run_files(local)  # the killed driver's temporaries are gone


def _fail_on_odd(k: int) -> int:
    if k % 2:
        raise ValueError(f"odd {k}")
    return k * k


def test_map_unordered_reports_exceptions_and_shares(cluster):
    import ray.cloudpickle

    # The Ray workers cannot import this test module by name: send the function by value.
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    items = [(k,) for k in range(6)]
    for ex in (LocalExecutor(1), LocalExecutor(2), RayExecutor(address=cluster["address"])):
        with ex:
            got = dict(ex.map_unordered(_fail_on_odd, items))
            assert sorted(got) == list(range(6))
            assert [got[k] for k in (0, 2, 4)] == [0, 4, 16]
            assert all(isinstance(got[k], ValueError) and str(got[k]) == f"odd {k}" for k in (1, 3, 5))
            table = ex.share(list(range(1000)))
            assert dict(ex.map_unordered(sum, [(table,)] * 3)) == {0: 499500, 1: 499500, 2: 499500}


def test_job_names_are_the_run_paths():
    job = expand(FAULT)[3]
    assert job.path(Path("o")) == Path("o/runs") / f"{job_name(job)}.npz"


def test_without_ray_the_error_says_what_to_install(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(MissingDependencyError, match=r'pip install "planshape\[ray\]"'):
        RayExecutor()
    assert main(["reproduce", *SMALL, "--executor", "ray", "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert 'pip install "planshape[ray]"' in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_address_needs_the_ray_executor(tmp_path, capsys):
    assert main(["reproduce", *SMALL, "--address", "10.0.0.1:6379", "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "'10.0.0.1:6379'" in err and "--executor ray" in err
    with pytest.raises(ConfigurationError, match="'nowhere'"):
        RayExecutor(address="nowhere")


def test_an_unreachable_cluster_is_an_error_at_once(tmp_path, capsys):
    pytest.importorskip("ray")
    port = _free_port()  # nothing listens there
    t0 = time.monotonic()
    rc = main(["reproduce", *SMALL, "--executor", "ray", "--address", f"127.0.0.1:{port}",
               "--out", str(tmp_path / "o")])
    assert rc == 1 and time.monotonic() - t0 < 10
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"'127.0.0.1:{port}'" in err[0] and "ray start --head" in err[0], err
    assert not (tmp_path / "o").exists()


def test_compare_trains_on_ray_with_the_same_numbers(cluster, tmp_path):
    from paths import FLAGS_DOMAIN, FLAGS_PROBLEM

    base = ["compare", str(FLAGS_DOMAIN), str(FLAGS_PROBLEM), "--planners", "fast-downward-opt,bfs", "--env", "correct",
            "--runs", "2", "--episodes", "300", "--learner", "sarsa", "dyna-q", "--no-progress"]
    assert main([*base, "--json", str(tmp_path / "local.json")]) == 0
    on_ray = ["--executor", "ray", "--address", cluster["address"]]
    assert main([*base, *on_ray, "--json", str(tmp_path / "ray.json")]) == 0

    def learning(name):
        rows = json.loads((tmp_path / name).read_text())["rows"]
        return {r["backend"]: r["learning"] for r in rows}

    local = learning("local.json")
    assert set(local) == {"fast-downward-opt", "bfs"} and all(len(v) == 2 for v in local.values()), local
    assert learning("ray.json") == local


def test_compare_needs_env_for_an_executor(capsys):
    from paths import FLAGS_DOMAIN, FLAGS_PROBLEM

    with pytest.raises(SystemExit):
        main(["compare", str(FLAGS_DOMAIN), str(FLAGS_PROBLEM), "--executor", "ray"])
    assert "without --env there is nothing to run" in capsys.readouterr().err
