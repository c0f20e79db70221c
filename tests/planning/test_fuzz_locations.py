"""Mutated PDDL: every PDDLError names file and line, and nothing else escapes but PlanshapeError.

The mutants are the files of pddl/ (and, when present, a few IPC corpus tasks) with one token
deleted, two neighbouring tokens swapped or one token duplicated, drawn with a fixed seed.
"""

import random
import re
import warnings
from pathlib import Path

import pytest

from paths import CORPUS, PDDL
from planshape import PDDLError, PlanshapeError, load_task

SEED = 11
PER_PAIR = 12  # mutants per (pair, reader): 6 project pairs and 3 corpus pairs, both readers
_TOKEN = re.compile(r"\(|\)|[^\s()]+")


def _pairs():
    pairs = [(PDDL / d / "domain.pddl", PDDL / d / "problem.pddl") for d in ("flags", "flags-costs", "taxi", "doorkey",
                                                                           "frozenlake", "unlockpickup")]
    for d in ("gripper", "blocks", "zenotravel"):
        if (CORPUS / d).is_dir():
            pairs.append((CORPUS / d / "domain.pddl", CORPUS / d / "task01.pddl"))
    return pairs


def mutate(text: str, rng: random.Random) -> tuple[str, str]:
    """One token deleted, swapped with the next one or duplicated; the mutant and what was done."""
    spans = [m.span() for m in _TOKEN.finditer(re.sub(r";[^\n]*", lambda m: " " * len(m.group()), text))]
    k = rng.randrange(len(spans) - 1)
    (a, b), (c, d) = spans[k], spans[k + 1]
    op = rng.choice(("delete", "swap", "duplicate"))
    if op == "delete":
        return text[:a] + text[b:], f"delete {text[a:b]!r} at {a}"
    if op == "swap":
        return text[:a] + text[c:d] + text[b:c] + text[a:b] + text[d:], f"swap {text[a:b]!r} {text[c:d]!r} at {a}"
    return text[:b] + " " + text[a:b] + text[b:], f"duplicate {text[a:b]!r} at {a}"


def _mutants():
    rng = random.Random(SEED)
    for domain, problem in _pairs():
        for reader in ("up", "tarski"):
            for _ in range(PER_PAIR):
                which = rng.choice(("domain", "problem"))
                src = domain if which == "domain" else problem
                text, what = mutate(src.read_text(), rng)
                yield domain, problem, which, text, what, reader


def test_every_pddl_error_of_a_mutant_has_a_location(tmp_path):
    counts = {"loaded": 0, "pddl_error": 0, "other_planshape_error": 0}
    unlocated, foreign = [], []
    for n, (domain, problem, which, text, what, reader) in enumerate(_mutants()):
        bad = tmp_path / f"m{n}-{which}.pddl"
        bad.write_text(text)
        d, p = (bad, problem) if which == "domain" else (domain, bad)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                load_task(d, p, reader=reader)
            counts["loaded"] += 1
        except PDDLError as exc:
            counts["pddl_error"] += 1
            if exc.path is None or exc.line is None or not Path(exc.path).exists():
                unlocated.append(f"{Path(src_of(domain, problem, which)).parent.name}/{which} {what} ({reader}): {exc}")
        except PlanshapeError:
            counts["other_planshape_error"] += 1
        except Exception as exc:  # noqa: BLE001 - the point of the test
            foreign.append(f"{which} {what} ({reader}): {type(exc).__name__}: {exc}")
    print(counts)
    assert not foreign, "\n".join(foreign)
    assert not unlocated, "\n".join(unlocated)
    # The mutants exercise both outcomes (a change that breaks nothing, and errors).
    assert counts["pddl_error"] > 100 and counts["loaded"] > 10


def src_of(domain, problem, which):
    return domain if which == "domain" else problem


@pytest.mark.parametrize("seed", [0, 1])
def test_mutate_is_deterministic(seed):
    text = (PDDL / "flags" / "domain.pddl").read_text()
    assert mutate(text, random.Random(seed)) == mutate(text, random.Random(seed))
    assert mutate(text, random.Random(seed))[0] != text
