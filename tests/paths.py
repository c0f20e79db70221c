"""Paths of the repository's data, for the tests."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PDDL = ROOT / "pddl"
FLAGS_DOMAIN = PDDL / "flags" / "domain.pddl"
FLAGS_PROBLEM = PDDL / "flags" / "problem.pddl"
FIG5 = PDDL / "flags" / "plans" / "fig5.plan"
CORPUS = ROOT.parent / "shared" / "pddl-corpus"
