"""How the two sources of a potential scale: a STRIPS plan versus the abstract MDP.

For growing random flag problems (:func:`planshape.envs.generate.generate_flags_problem`)
:func:`run_scale` times each planner backend (with a time-out) and the enumeration of the
abstract MDP that Section III-B's potential needs (with a state limit). A plan potential
needs one plan, whose length grows linearly; the MDP potential needs every reachable
abstract state, ``areas x 2**flags`` at worst.
"""

from __future__ import annotations

import csv
import io
import logging
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from planshape.envs.generate import generate_flags_problem
from planshape.errors import StateLimitError
from planshape.experiments.studies.compare import run_backend
from planshape.fileio import write_atomic, write_text_atomic
from planshape.planning import load_task
from planshape.resources import pddl_path

log = logging.getLogger(__name__)

DEFAULT_AREAS = (7, 10, 15, 20, 30, 40)
DEFAULT_PLANNERS = ("fast-downward", "fast-downward-opt", "symk-opt", "bfs", "pyperplan")
DEFAULT_STATE_LIMIT = 2_000_000
MDP = "abstract MDP"


@dataclass
class ScaleRow:
    """One method on one problem size.

    Attributes:
        areas: number of areas.
        flags: number of flags.
        method: a backend name or ``"abstract MDP"``.
        status: a backend status, ``"ok"`` or ``"state limit"`` for the MDP.
        time: seconds (until the failure for a failed method).
        length: plan length (MDP: the optimal distance d(z0)).
        states: plan states (length + 1), or abstract states enumerated by the MDP.
        bound: ``areas * 2**flags``, the abstract space's size bound.
    """

    areas: int
    flags: int
    method: str
    status: str
    time: float | None
    length: int | None
    states: int | None
    bound: int


def default_flags(areas: int) -> int:
    """Flags for a size when none are given: half the areas (so the MDP grows like 2**(areas/2))."""
    return max(1, areas // 2)


def sizes(areas: Sequence[int], flags: Sequence[int] | None) -> list[tuple[int, int]]:
    """Pair area counts with flag counts (one flag count for all, one per size, or the default)."""
    if not flags:
        return [(a, default_flags(a)) for a in areas]
    if len(flags) == 1:
        return [(a, flags[0]) for a in areas]
    if len(flags) != len(areas):
        from planshape.errors import ConfigurationError

        raise ConfigurationError(f"--flags needs one value or one per size ({len(areas)}), got {len(flags)}")
    return list(zip(areas, flags))


def run_scale(
    size_list: Sequence[tuple[int, int]],
    planners: Sequence[str] = DEFAULT_PLANNERS,
    *,
    timeout: float = 30.0,
    state_limit: int = DEFAULT_STATE_LIMIT,
    seed: int = 0,
    problem_dir: str | Path | None = None,
    progress: bool = False,
) -> list[ScaleRow]:
    """Time every planner and the abstract-MDP enumeration on each size.

    Args:
        size_list: ``(areas, flags)`` pairs.
        planners: backend names.
        timeout: seconds per backend and problem.
        state_limit: the MDP enumeration stops (status ``"state limit"``) past this many states.
        seed: the generator's seed.
        problem_dir: write the generated problems here (default: a temporary folder).
        progress: log a line per result (logger ``planshape.experiments.studies.scale``, level INFO;
            the ``planshape scale`` command shows them on stderr).
    """
    import tempfile

    from planshape.potentials.mdp import enumerate_abstract_states

    rows: list[ScaleRow] = []
    with tempfile.TemporaryDirectory(prefix="planshape-scale-") as tmp:
        folder = Path(problem_dir) if problem_dir else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for areas, flags in size_list:
            path = folder / f"problem-a{areas}-f{flags}-s{seed}.pddl"
            write_text_atomic(path, generate_flags_problem(areas, flags, seed))
            task = load_task(pddl_path("flags/domain.pddl"), path)
            bound = areas << flags
            for name in planners:
                r = run_backend(task, name, timeout, None)
                rows.append(ScaleRow(areas, flags, name, r.status, r.time, r.length, r.n_states, bound))
                if progress:
                    log.info("  %3d areas %3d flags  %-18s %-12s %7.2f s", areas, flags, name, r.status, r.time or 0)
            start = time.perf_counter()
            try:
                space = enumerate_abstract_states(task, max_states=int(state_limit))
                d0 = space.distance[0]
                length = int(d0) if d0 == d0 and d0 != float("inf") else None
                rows.append(ScaleRow(areas, flags, MDP, "ok", time.perf_counter() - start, length, len(space), bound))
            except StateLimitError:
                rows.append(ScaleRow(areas, flags, MDP, "state limit", time.perf_counter() - start, None,
                                     int(state_limit), bound))
            if progress:
                log.info("  %3d areas %3d flags  %-18s %-12s %7.2f s", areas, flags, MDP, rows[-1].status,
                         rows[-1].time)
    return rows


def write_csv(rows: Sequence[ScaleRow], path: str | Path) -> Path:
    """Write the rows as CSV."""
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=list(ScaleRow.__dataclass_fields__))
    w.writeheader()
    for r in rows:
        w.writerow(asdict(r))
    return write_text_atomic(path, buf.getvalue())


def _cell(r: ScaleRow) -> str:
    if r.status in ("optimal", "satisficing", "ok"):
        extra = f"len {r.length}" if r.method != MDP else f"{r.states:,} st."
        return f"{r.time:.2f} s ({extra})"
    return f"{r.status}" + (f" ({r.time:.1f} s)" if r.time is not None else "")


def markdown_table(rows: Sequence[ScaleRow]) -> str:
    """One line per size, one column per method: time and plan length (MDP: states)."""
    methods = list(dict.fromkeys(r.method for r in rows))
    by = {(r.areas, r.flags, r.method): r for r in rows}
    size_list = list(dict.fromkeys((r.areas, r.flags) for r in rows))
    head = ["areas", "flags", "areas·2^flags", *methods]
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for a, f in size_list:
        cells = [str(a), str(f), f"{a << f:,}"]
        cells += [_cell(by[(a, f, m)]) if (a, f, m) in by else "-" for m in methods]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def plot(rows: Sequence[ScaleRow], path: str | Path, timeout: float | None = None) -> Path:
    """Time against problem size per method, log scale; failures drawn as crosses at their time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=80)
    for m in dict.fromkeys(r.method for r in rows):
        mine = [r for r in rows if r.method == m and r.time is not None]
        ok = [r for r in mine if r.status in ("optimal", "satisficing", "ok")]
        bad = [r for r in mine if r not in ok]
        (line,) = ax.plot([r.areas for r in ok], [max(r.time, 1e-3) for r in ok], "o-", label=m,
                          lw=2.5 if m == MDP else 1.5)
        if bad:
            ax.plot([r.areas for r in bad], [max(r.time, 1e-3) for r in bad], "x", color=line.get_color(), ms=9)
    if timeout:
        ax.axhline(timeout, color="grey", ls=":", lw=1)
    ax.set_yscale("log")
    ax.set_xlabel("areas (flags = areas // 2 unless given)")
    ax.set_ylabel("seconds (x: time-out / state limit)")
    ax.set_title("Planning vs abstract-MDP enumeration")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    write_atomic(path, lambda fh: fig.savefig(fh, format="png"))
    plt.close(fig)
    return path


__all__ = ["DEFAULT_AREAS", "MDP", "ScaleRow", "markdown_table", "plot", "run_scale", "sizes", "write_csv"]
