"""What made a result: the planshape version and a digest of planshape's own source code.

Runs are reused by fingerprint (:func:`~planshape.experiments.reproduction.runner.job_fingerprint`,
:func:`~planshape.experiments.studies.registry.fingerprint`). The version alone does not tell two
states of one development version apart: a change to the engine or to knowledge revision, made
and tested in a checkout, would otherwise find the runs of the old code complete and reuse them.
So the fingerprints have :func:`code_identity`, the version and the SHA-256 of every Python file of
the installed package. Any change to planshape's code makes earlier runs stale, which costs a rerun
and never a wrong number; a released wheel's files do not change, so its runs stay reusable.
"""

from __future__ import annotations

import hashlib
from functools import cache
from importlib import metadata
from pathlib import Path

#: The package folder whose source :func:`source_digest` hashes.
PACKAGE_DIR = Path(__file__).resolve().parents[1]


@cache
def planshape_version() -> str:
    """The installed planshape's version (``"unknown"`` when run from a source tree not installed)."""
    try:
        return metadata.version("planshape")
    except metadata.PackageNotFoundError:  # pragma: no cover - a source tree on sys.path
        return "unknown"


def source_digest(package_dir: str | Path = PACKAGE_DIR) -> str:
    """SHA-256 of the package's Python files: their paths relative to ``package_dir`` and their bytes, in path order."""
    root = Path(package_dir)
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py"), key=lambda p: p.relative_to(root).as_posix()):
        rel = path.relative_to(root).as_posix().encode()
        data = path.read_bytes()
        h.update(f"{len(rel)}:{len(data)}:".encode())
        h.update(rel)
        h.update(data)
    return h.hexdigest()


@cache
def code_identity() -> str:
    """``VERSION+SOURCE``: the version and the first 16 hex digits of this package's :func:`source_digest`."""
    return f"{planshape_version()}+{source_digest()[:16]}"
