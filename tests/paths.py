"""Paths of the repository's data, for the tests."""

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PDDL = ROOT / "pddl"
FLAGS_DOMAIN = PDDL / "flags" / "domain.pddl"
FLAGS_PROBLEM = PDDL / "flags" / "problem.pddl"
FIG5 = PDDL / "flags" / "plans" / "fig5.plan"
# The IPC corpus beside the clone (../shared/pddl-corpus), or where PLANSHAPE_CORPUS points.
CORPUS = Path(os.environ.get("PLANSHAPE_CORPUS") or ROOT.parent / "shared" / "pddl-corpus")
# CI sets this: there the corpus is present, and its tests must run, not skip.
CORPUS_REQUIRED = os.environ.get("PLANSHAPE_REQUIRE_CORPUS", "") not in ("", "0")
