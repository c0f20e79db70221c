"""The built wheel carries everything it needs: install it in a fresh venv and plan there."""

import os
import subprocess
import sys
import sysconfig
import tomllib
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_wheel_installs_and_plans_in_fresh_venv(tmp_path):
    pytest.importorskip("build")
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(dist), str(ROOT)],
                   check=True, capture_output=True)
    wheel = next(dist.glob("planshape-*.whl"))
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=False)
    py = env_dir / "bin" / "python"
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    # Dependencies come from the test environment (no network); planshape itself only from the wheel.
    Path(site, "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "--target", site, str(wheel)],
                   check=True, capture_output=True)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    where = subprocess.run([str(py), "-c", "import planshape; print(planshape.__file__)"], cwd=tmp_path, env=env,
                           check=True, capture_output=True, text=True).stdout
    assert where.startswith(site)
    proc = subprocess.run(
        [str(py), "-m", "planshape.cli.main", "plan", "pddl/flags/domain.pddl", "pddl/flags/problem.pddl",
         "--planner", "bfs"],
        cwd=tmp_path, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "16 steps" in proc.stdout
    assert Path(site, "planshape", "_data", "domains", "flag_maze", "correct.map").is_file()
    # PEP 561: the package says it is typed.
    assert Path(site, "planshape", "py.typed").is_file()
    # The version comes from the distribution's metadata, i.e. from pyproject.toml, not from a copy in the code.
    version = subprocess.run([str(py), "-c", "import planshape; print(planshape.__version__)"], cwd=tmp_path, env=env,
                             check=True, capture_output=True, text=True).stdout.strip()
    assert version == tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
