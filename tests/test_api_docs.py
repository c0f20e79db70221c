"""The API reference builds from the docstrings with warnings as errors (``mkdocs build --strict``)."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_api_reference_builds_strict(tmp_path):
    needed = ("mkdocs", "mkdocstrings", "mkdocstrings_handlers.python")
    missing = [m for m in needed if importlib.util.find_spec(m) is None]
    if missing:
        pytest.fail(f"{', '.join(missing)} not installed: the API reference needs them; run pip install \".[test]\"")
    site = tmp_path / "site"
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT, capture_output=True, text=True,
    )
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout}\n{proc.stderr}"
    page = site / "api" / "wrappers" / "index.html"
    assert page.is_file(), sorted(str(p.relative_to(site)) for p in site.rglob("*.html"))
    html = page.read_text()
    assert 'id="planshape.wrappers.shape_env.shape_env"' in html
    assert "shape_env" in html
