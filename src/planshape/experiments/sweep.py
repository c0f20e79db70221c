"""Sweeps: a grid over one reproduction config's parameters, run as ordinary configs.

A grid point is the base config with some fields replaced (:func:`dataclasses.replace`), named
from the base name and its parameters sorted by field name (``fig3@alpha=0.2,offset=16``), so a
point is an ordinary :class:`~planshape.experiments.reproduction.configs.ExperimentConfig` that
:func:`~planshape.experiments.reproduction.runner.run_configs` runs, fingerprints and resumes
like any other. A run's seed hashes its config's name
(:func:`~planshape.experiments.reproduction.configs.run_seed`), so a point's seeds depend on the
base seed, the base config and the point's parameters, not on the order of the grid; they differ
from those of a named config with the same settings (``level-c16`` is not ``level-c0@offset=16``),
whose statistics the point's should match within their intervals, not bit for bit.

Outputs (:func:`write_sweep`): ``sweep.csv`` (one row per point x shaping), ``sweep.md`` (the
same as a table, with the command line), ``plots/<param>.png`` (final flags against each varied
parameter) and ``sweep.json`` (settings, versions, rows), each written atomically. Nothing is
written into the current folder implicitly: every function takes its output folder.
"""

from __future__ import annotations

import csv
import difflib
import io
import itertools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from planshape.errors import ConfigurationError
from planshape.experiments.reproduction.configs import ExperimentConfig, default_configs
from planshape.experiments.stats import t_interval
from planshape.fileio import write_atomic, write_json_atomic, write_text_atomic

#: A sweep of more runs than this is refused unless confirmed (``--yes``).
MAX_RUNS = 10_000
#: Fields a grid cannot vary: the config's identity, its shapings (``--shapings``), its runs and
#: episodes (``--runs``, ``--episodes``) and the plan source (a path or a callable, not a value).
FIXED_FIELDS: tuple[str, ...] = ("name", "figure", "shapings", "plan_source", "runs", "episodes")
#: A field's annotation -> the kind of value a grid gives it.
_KINDS = {"float": "float", "int": "int", "bool": "bool", "str": "str", "float | str": "number-or-str"}
#: Ranges the engine needs that ExperimentConfig does not check: (low, high, low inclusive).
_RANGES: dict[str, tuple[float, float, bool]] = {
    "alpha": (0.0, 1.0, False),
    "gamma": (0.0, 1.0, False),
    "eps_start": (0.0, 1.0, True),
    "eps_end": (0.0, 1.0, True),
    "planning_steps": (0.0, math.inf, True),
    "record_episodes": (0.0, math.inf, True),
    "max_episode_steps": (1.0, math.inf, True),
    "max_return": (0.0, math.inf, False),
    "planner_timeout": (0.0, math.inf, False),
}
#: Characters a text value may have (it becomes part of a folder name).
_SAFE = re.compile(r"^[A-Za-z0-9._+-]+$")
#: Final flags at or above this count as six flags (the report's rule).
SIX = 5.5
FLAG_BOUNDS = (0.0, 6.0)


def sweepable_fields() -> dict[str, str]:
    """The fields a grid may vary, with the kind of value each takes."""
    out = {}
    for f in fields(ExperimentConfig):
        kind = _KINDS.get(str(f.type))
        if kind is not None and f.name not in FIXED_FIELDS:
            out[f.name] = kind
    return out


def _check_name(name: str) -> str:
    valid = sweepable_fields()
    if name in valid:
        return valid[name]
    if name in FIXED_FIELDS:
        hint = {"runs": "use --runs", "episodes": "use --episodes", "shapings": "use --shapings"}.get(
            name, "it is not a setting")
        raise ConfigurationError(f"--grid: {name!r} cannot be swept ({hint}); valid parameters: {', '.join(valid)}")
    close = difflib.get_close_matches(name, list(valid), n=1)
    guess = f"; did you mean {close[0]!r}?" if close else ""
    raise ConfigurationError(f"--grid: unknown parameter {name!r}{guess} Valid parameters: {', '.join(valid)}")


def parse_value(name: str, text: str) -> Any:
    """A grid value of field ``name`` from its text (``float``, ``int``, ``bool``, ``str``; ``auto`` for scale).

    Raises:
        ConfigurationError: an empty value, a value of the wrong type or out of the field's range.
    """
    kind = _check_name(name)
    text = text.strip()
    if text == "":
        raise ConfigurationError(f"--grid {name}: an empty value; give values as {name}=v1,v2,...")
    value: Any
    if kind == "bool":
        low = text.lower()
        if low not in ("true", "false", "1", "0", "yes", "no"):
            raise ConfigurationError(f"--grid {name}: expected true or false, got {text!r}")
        value = low in ("true", "1", "yes")
    elif kind == "int":
        try:
            value = int(text)
        except ValueError:
            raise ConfigurationError(f"--grid {name}: expected a whole number, got {text!r}") from None
    elif kind in ("float", "number-or-str"):
        try:
            value = float(text)
        except ValueError:
            if kind == "float":
                raise ConfigurationError(f"--grid {name}: expected a number, got {text!r}") from None
            value = text
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigurationError(f"--grid {name}: expected a finite number, got {text!r}")
        if name == "scale" and isinstance(value, str) and value != "auto":
            raise ConfigurationError(f"--grid scale: expected a number or 'auto', got {text!r}")
        if name == "scale" and isinstance(value, float) and value <= 0:
            raise ConfigurationError(f"--grid scale: expected a positive number or 'auto', got {text!r}")
    else:
        value = text
    if isinstance(value, str) and not _SAFE.match(value):
        raise ConfigurationError(
            f"--grid {name}: {text!r} has characters a folder name should not (use letters, digits, . _ + -)")
    if name in _RANGES and not isinstance(value, str):
        lo, hi, lo_inclusive = _RANGES[name]
        if not ((value >= lo if lo_inclusive else value > lo) and value <= hi):
            left = "[" if lo_inclusive else "("
            raise ConfigurationError(f"--grid {name}: expected a value in {left}{lo:g}, {hi:g}], got {text!r}")
    return value


def parse_grid(specs: Sequence[str]) -> dict[str, tuple[Any, ...]]:
    """``["name=v1,v2", ...]`` -> ``{name: (v1, v2)}`` in the order given.

    Raises:
        ConfigurationError: a spec without ``=``, an unknown field (with the closest match), a
            field given twice, an empty or duplicate value, a value of the wrong type.
    """
    if not specs:
        raise ConfigurationError("no --grid given; give at least one, e.g. --grid alpha=0.05,0.1")
    grid: dict[str, tuple[Any, ...]] = {}
    for spec in specs:
        name, sep, values = spec.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ConfigurationError(f"--grid: expected name=v1,v2,..., got {spec!r}")
        _check_name(name)
        if name in grid:
            raise ConfigurationError(f"--grid: {name!r} is given twice; give all its values in one --grid {name}=...")
        parsed = [parse_value(name, v) for v in values.split(",")]
        seen: dict[str, str] = {}
        for raw, v in zip(values.split(","), parsed, strict=True):
            key = format_value(v)
            if key in seen:
                raise ConfigurationError(
                    f"--grid {name}: the value {raw.strip()!r} is given twice (as {seen[key]!r}); give each value once")
            seen[key] = raw.strip()
        grid[name] = tuple(parsed)
    return grid


def format_value(value: Any) -> str:
    """A value as it appears in a point's name: ``16``, ``0.2``, ``auto``, ``true``.

    Floats are written exactly (shortest round-trip form), without ``.0`` when whole, so two
    different values never share a name.
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if value.is_integer() and abs(value) < 1e15:
            return str(int(value))
        return repr(value)
    return str(value)


def point_name(base: str, params: Mapping[str, Any]) -> str:
    """A point's config name: ``base@k1=v1,k2=v2`` with the parameters sorted by name."""
    return base + "@" + ",".join(f"{k}={format_value(params[k])}" for k in sorted(params))


@dataclass(frozen=True)
class SweepPoint:
    """One grid point: its parameters (in grid order) and its config."""

    params: dict[str, Any]
    config: ExperimentConfig


def base_config(name: str) -> ExperimentConfig:
    """The reproduction config ``name`` (:func:`default_configs`).

    Raises:
        ConfigurationError: an unknown name, with the closest one.
    """
    pool = default_configs()
    if name in pool:
        return pool[name]
    close = difflib.get_close_matches(name, list(pool), n=1)
    guess = f"; did you mean {close[0]!r}?" if close else ""
    raise ConfigurationError(f"unknown config {name!r}{guess} Known: {', '.join(pool)}")


def grid_points(
    base: ExperimentConfig,
    grid: Mapping[str, Sequence[Any]],
    *,
    shapings: Sequence[str] | None = None,
    runs: int | None = None,
    episodes: int | None = None,
) -> list[SweepPoint]:
    """Every point of ``grid`` over ``base`` (the product, in the grid's order), each a config.

    Each point is validated by :class:`ExperimentConfig` (and its learner and pair are built,
    which checks them) before anything runs.

    Raises:
        ConfigurationError: a value a config refuses (the message names the point).
    """
    from planshape.experiments.reproduction.runner import get_map_name, learner_of

    changes: dict[str, Any] = {}
    if shapings is not None:
        if not shapings:
            raise ConfigurationError("--shapings: give at least one shaping")
        if len(set(shapings)) != len(shapings):
            raise ConfigurationError(f"--shapings: a shaping is given twice in {list(shapings)}")
        changes["shapings"] = tuple(shapings)
    if runs is not None:
        changes["runs"] = int(runs)
    if episodes is not None:
        changes["episodes"] = int(episodes)
    names = list(grid)
    points = []
    for combo in itertools.product(*(grid[n] for n in names)):
        params = dict(zip(names, combo, strict=True))
        label = point_name(base.name, params)
        desc = label.split("@", 1)[1].replace(",", ", ")  # sorted, as the name: order-independent
        try:
            config = replace(base, name=label, figure=f"{base.figure}; sweep {desc}", **changes, **params)
            learner_of(config)
            get_map_name(config)
        except (TypeError, ValueError, KeyError) as exc:  # ConfigurationError is a ValueError
            raise ConfigurationError(f"sweep point {label}: {exc}") from None
        points.append(SweepPoint(params, config))
    return points


def _n(k: int, what: str) -> str:
    return f"{k:,} {what}" + ("" if k == 1 else "s")


def count_runs(points: Sequence[SweepPoint]) -> int:
    """Runs of all points."""
    return sum(len(p.config.shapings) * p.config.runs for p in points)


def describe(base: ExperimentConfig, grid: Mapping[str, Sequence[Any]], points: Sequence[SweepPoint]) -> str:
    """One line: the grid's size and its runs, e.g. ``fig3: 3 x 2 = 6 points x 2 shapings x 10 runs = 120 runs``."""
    sizes = " x ".join(str(len(v)) for v in grid.values())
    c = points[0].config
    return (f"sweep {base.name}: {sizes} = {_n(len(points), 'point')} x {_n(len(c.shapings), 'shaping')} x "
            f"{_n(c.runs, 'run')} = {_n(count_runs(points), 'run')} of {c.episodes:,} episodes")


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


def sweep_rows(out: str | Path, points: Sequence[SweepPoint]) -> list[dict[str, Any]]:
    """One row per point x shaping with complete runs: parameters, runs, final return and flags with 95 % intervals."""
    from planshape.experiments.reproduction.report import collect

    data = collect(Path(out), [p.config for p in points])
    rows = []
    for p in points:
        for s in p.config.shapings:
            st = data.get((p.config.name, s))
            if st is None:
                continue
            rlo, rhi = t_interval(st.returns)
            flo, fhi = t_interval(st.flags, bounds=FLAG_BOUNDS)
            rows.append({
                "config": p.config.name,
                **{k: format_value(v) for k, v in p.params.items()},
                "shaping": s,
                "runs": st.n,
                "episodes": st.episodes,
                "final_return": round(st.ret, 4),
                "final_return_lo": round(rlo, 4),
                "final_return_hi": round(rhi, 4),
                "final_flags": round(st.fl, 4),
                "final_flags_lo": round(flo, 4),
                "final_flags_hi": round(fhi, 4),
                "six_flag_runs": int((st.flags >= SIX).sum()),
                "capped_episodes": int(np.sum(st.capped)),
            })
    return rows


def _columns(grid: Mapping[str, Sequence[Any]]) -> list[str]:
    return ["config", *grid, "shaping", "runs", "episodes", "final_return", "final_return_lo", "final_return_hi",
            "final_flags", "final_flags_lo", "final_flags_hi", "six_flag_runs", "capped_episodes"]


def _csv_bytes(columns: list[str], rows: list[dict[str, Any]]) -> bytes:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns)
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue().encode()


def _markdown(base: ExperimentConfig, grid: Mapping[str, Sequence[Any]], points: Sequence[SweepPoint],
              rows: list[dict[str, Any]], settings: Mapping[str, Any], plots: Sequence[Path]) -> str:
    c = points[0].config
    lines = [f"# Sweep of `{base.name}`", ""]
    if settings.get("command"):
        lines += ["```", str(settings["command"]), "```", ""]
    lines += [
        f"Base config `{base.name}` ({base.figure}; pair {base.pair}, {base.learner}); "
        f"{_n(len(points), 'point')} x {_n(len(c.shapings), 'shaping')} ({', '.join(c.shapings)}), "
        f"{_n(c.runs, 'run')} x "
        f"{c.episodes:,} episodes each, base seed {settings.get('base_seed')}.",
        "",
        "Grid: " + "; ".join(f"`{k}` = {', '.join(format_value(v) for v in vals)}" for k, vals in grid.items()) + ".",
        "",
        "Final return and flags: mean over runs of each run's final-window mean, with the 95 % Student-t "
        "interval (flags clipped to [0, 6]). Each point is a config of its own (`base@param=value,...`) "
        "with its own run seeds, so a point's numbers match those of a named config with the same settings "
        "within their intervals, not bit for bit.",
        "",
        "| " + " | ".join([*grid, "shaping", "runs", "final return [95 % CI]", "final flags [95 % CI]",
                          "six-flag runs", "capped episodes"]) + " |",
        "|" + "---|" * (len(grid) + 6),
    ]
    for r in rows:
        cells = [str(r[k]) for k in grid]
        cells += [r["shaping"], str(r["runs"]),
                  f"{r['final_return']:.1f} [{r['final_return_lo']:.1f}, {r['final_return_hi']:.1f}]",
                  f"{r['final_flags']:.2f} [{r['final_flags_lo']:.2f}, {r['final_flags_hi']:.2f}]",
                  f"{r['six_flag_runs']}/{r['runs']}", str(r["capped_episodes"])]
        lines.append("| " + " | ".join(cells) + " |")
    if not rows:
        lines.append("| " + " | ".join(["–"] * (len(grid) + 6)) + " |")
    if plots:
        lines += ["", "Plots: " + ", ".join(f"[{p.name}](plots/{p.name})" for p in plots) + "."]
    return "\n".join(lines) + "\n"


#: Lines per plot beyond which the other parameters are held at their first value.
MAX_LINES = 8


def sweep_plot(out: Path, grid: Mapping[str, Sequence[Any]], points: Sequence[SweepPoint],
               rows: list[dict[str, Any]], param: str) -> Path | None:
    """``out/plots/<param>.png``: final flags (mean, 95 % interval) against ``param``, one line per shaping.

    With other parameters, a line per shaping and combination of their values when that makes at
    most :data:`MAX_LINES` lines, else the others held at their first values; the title says which.
    """
    from planshape.experiments.reproduction.plots import _plt, _save

    if not rows:
        return None
    values = list(grid[param])
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    xs_of = {format_value(v): (float(v) if numeric else i) for i, v in enumerate(values)}
    others = [k for k in grid if k != param]
    shapings = list(dict.fromkeys(r["shaping"] for r in rows))
    combos = list(itertools.product(*(grid[k] for k in others)))
    held = ""
    if len(combos) * len(shapings) > MAX_LINES:
        combos = [tuple(grid[k][0] for k in others)]
        held = "others at their first value: " + ", ".join(f"{k}={format_value(grid[k][0])}" for k in others)
    elif others:
        held = "one line per value of " + ", ".join(others)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    drawn = False
    for combo in combos:
        fixed = {k: format_value(v) for k, v in zip(others, combo, strict=True)}
        for s in shapings:
            pts = [r for r in rows if r["shaping"] == s and all(r[k] == v for k, v in fixed.items())]
            pts.sort(key=lambda r: xs_of[r[param]])
            if not pts:
                continue
            x = [xs_of[r[param]] for r in pts]
            m = np.array([r["final_flags"] for r in pts])
            err = [m - np.array([r["final_flags_lo"] for r in pts]), np.array([r["final_flags_hi"] for r in pts]) - m]
            label = s + ("".join(f", {k}={v}" for k, v in fixed.items()) if len(combos) > 1 else "")
            ax.errorbar(x, m, yerr=err, marker="o", capsize=3, lw=1.2, label=label)
            drawn = True
    if not drawn:
        plt.close(fig)
        return None
    if not numeric:
        ax.set_xticks(range(len(values)), [format_value(v) for v in values])
    ax.set_ylim(-0.2, 6.2)
    ax.set_xlabel(param)
    ax.set_ylabel("final flags (mean, 95 % interval)")
    base = points[0].config.name.split("@", 1)[0]
    ax.set_title(f"sweep of {base}: final flags vs {param}" + (f"\n({held})" if held else ""), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(plt, fig, out / "plots" / f"{param}.png")


def write_sweep(
    out: str | Path,
    base: ExperimentConfig,
    grid: Mapping[str, Sequence[Any]],
    points: Sequence[SweepPoint],
    settings: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Write ``sweep.csv``, ``sweep.md``, ``plots/<param>.png`` and ``sweep.json`` into ``out`` (atomically).

    Returns:
        ``{"rows": [...], "csv": path, "md": path, "json": path, "plots": [paths]}``.
    """
    from planshape.experiments.reproduction.runner import versions

    out = Path(out)
    settings = dict(settings or {})
    rows = sweep_rows(out, points)
    plots = [p for p in (sweep_plot(out, grid, points, rows, k) for k in grid) if p is not None]
    csv_path = write_atomic(out / "sweep.csv", lambda f: f.write(_csv_bytes(_columns(grid), rows)))
    md_path = write_text_atomic(out / "sweep.md", _markdown(base, grid, points, rows, settings, plots))
    doc = {
        "base_config": base.to_json(),
        "grid": {k: list(v) for k, v in grid.items()},
        "points": [{"config": p.config.name, "params": p.params} for p in points],
        "settings": settings,
        "rows": rows,
        "plots": [str(p.relative_to(out)) for p in plots],
        "versions": versions(),
    }
    json_path = write_json_atomic(out / "sweep.json", doc, indent=1)
    return {"rows": rows, "csv": csv_path, "md": md_path, "json": json_path, "plots": plots}


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: the points, the runner's stats and the files written."""

    points: list[SweepPoint]
    stats: Any
    files: dict[str, Any] = field(default_factory=dict)


def run_sweep(
    base: ExperimentConfig,
    grid: Mapping[str, Sequence[Any]],
    out: str | Path,
    *,
    shapings: Sequence[str] | None = None,
    runs: int | None = None,
    episodes: int | None = None,
    jobs: int | None = None,
    base_seed: int | None = None,
    progress: bool = True,
    settings: Mapping[str, Any] | None = None,
    run_kwargs: Mapping[str, Any] | None = None,
) -> SweepResult:
    """Run every point of the grid into ``out`` (resumable) and write the sweep's files.

    Args:
        base: the config the grid varies.
        grid: ``{field: values}`` (:func:`parse_grid`).
        out: the output folder (the runs go to ``out/runs/<point>/``, as for ``reproduce``).
        shapings: replaces the base config's shapings (``None``: keep them).
        runs: replaces the base config's runs.
        episodes: replaces the base config's episodes.
        jobs: worker processes (:func:`~planshape.experiments.reproduction.runner.run_configs`).
        base_seed: the seed all run seeds derive from (default the runner's).
        progress: a progress bar.
        settings: extra entries for ``sweep.json`` (e.g. the command line).
        run_kwargs: further keyword arguments of ``run_configs`` (e.g. an executor).
    """
    from planshape.experiments.reproduction.runner import (
        DEFAULT_SEED,
        RunInterrupted,
        lock_output,
        run_configs,
        terminate_raises,
    )

    seed = DEFAULT_SEED if base_seed is None else int(base_seed)
    points = grid_points(base, grid, shapings=shapings, runs=runs, episodes=episodes)
    info: dict[str, Any] = {"base_seed": seed, **dict(settings or {})}
    # One lock over the runs and the sweep's files, as for reproduce.
    with lock_output(out), terminate_raises():
        try:
            stats = run_configs([p.config for p in points], out, jobs=jobs, base_seed=seed, progress=progress,
                                **dict(run_kwargs or {}))
        except RunInterrupted:
            # The complete runs are kept and described, so the files match what is on disk.
            write_sweep(out, base, grid, points, dict(info, interrupted=True))
            raise
        info.update(ran=stats.ran, reused=stats.skipped, seconds=round(stats.seconds, 3))
        files = write_sweep(out, base, grid, points, info)
    return SweepResult(points, stats, files)


__all__ = [
    "FIXED_FIELDS",
    "MAX_RUNS",
    "SweepPoint",
    "SweepResult",
    "base_config",
    "count_runs",
    "describe",
    "format_value",
    "grid_points",
    "parse_grid",
    "parse_value",
    "point_name",
    "run_sweep",
    "sweep_plot",
    "sweep_rows",
    "sweepable_fields",
    "write_sweep",
]
