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
