"""Where the shipped data lives: PDDL knowledge and low-level maps.

In a wheel the repository's top-level ``pddl/`` and ``domains/`` folders are packed
inside the package as ``planshape/_data/``; in a source checkout (editable install) they
are read from the repository itself.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def data_root() -> Path:
    """The folder holding ``pddl/`` and ``domains/``."""
    packed = _PACKAGE / "_data"
    if (packed / "pddl").is_dir():
        return packed
    return _PACKAGE.parent.parent  # src/planshape -> repository root


def data_path(relative: str) -> Path:
    """Absolute path of a shipped file, e.g. ``data_path("pddl/flags/domain.pddl")``."""
    return data_root() / relative


def pddl_path(relative: str) -> Path:
    """Absolute path of a file under the shipped ``pddl/`` folder."""
    return data_root() / "pddl" / relative


def domains_path(relative: str) -> Path:
    """Absolute path of a file under the shipped ``domains/`` folder."""
    return data_root() / "domains" / relative


def resolve(path: str | Path) -> Path:
    """``path`` itself when it exists, else the shipped file of that relative path (if any).

    So ``load_task("pddl/flags/domain.pddl", ...)`` works from the repository and from any
    folder after ``pip install planshape``. A path found in neither place is returned
    unchanged, for the caller's "file not found" error.
    """
    p = Path(path)
    if p.exists() or p.is_absolute():
        return p
    shipped = data_root() / p
    return shipped if shipped.exists() else p
