"""Figures in the style of the paper's: smoothed mean return (or steps) per episode, one line per shaping.

The curves are means over runs, averaged again over episode bins that grow geometrically, on a
logarithmic episode axis: the first episodes, where shaping makes its difference, get as much
room as the last 90,000, which a plain moving average would flatten. All figures are PNGs drawn
with matplotlib's Agg backend at ~100 dpi (small files).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planshape.experiments.reproduction.configs import (
    LEVEL_CONFIGS,
    LEVEL_SWEEP,
    REVISION_PAIRS,
    ExperimentConfig,
    level_name,
)
from planshape.experiments.reproduction.runner import load_run, resolve_level
from planshape.experiments.stats import final_mean, t_interval
from planshape.fileio import write_atomic

#: Points drawn per curve: one per geometric episode bin.
POINTS = 200


def _mean_curve(out: Path, c: ExperimentConfig, shaping: str, key: str) -> np.ndarray | None:
    arrs = []
    for r in range(c.runs):
        a = load_run(out / "runs" / c.name / shaping / f"run{r}.npz")
        if a is not None:
            arrs.append(a[key].astype(np.float64))
    return np.mean(arrs, axis=0) if arrs else None


def smooth(y: np.ndarray, points: int = POINTS) -> tuple[np.ndarray, np.ndarray]:
    """``(episode, mean of y over the bin)`` for geometrically growing episode bins (1-based episodes)."""
    n = y.size
    edges = np.unique(np.geomspace(1, n + 1, num=min(points, n) + 1).astype(int))
    c = np.concatenate([[0.0], np.cumsum(y)])
    lo, hi = edges[:-1], edges[1:]
    means = (c[hi - 1] - c[lo - 1]) / (hi - lo)
    return np.sqrt(lo * (hi - 1.0)), means


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, path: Path) -> Path:
    fig.tight_layout()
    write_atomic(path, lambda fh: fig.savefig(fh, format="png", dpi=100))
    plt.close(fig)
    return path


def curve_plot(out: Path, c: ExperimentConfig, key: str, path: Path, title: str, ylabel: str) -> Path | None:
    """One line per shaping of the mean-over-runs ``key`` per episode."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    drawn = False
    for s in c.shapings:
        y = _mean_curve(out, c, s, key)
        if y is None:
            continue
        x, m = smooth(y)
        ax.plot(x, m, label=s, lw=1.2)
        drawn = True
    if not drawn:
        plt.close(fig)
        return None
    ax.set_xscale("log")
    ax.set_xlabel("episode (log scale; mean over runs and over geometric episode bins)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    if key == "steps":
        ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(plt, fig, path)


def visits_plot(out: Path, c: ExperimentConfig, path: Path, run: int = 0) -> Path | None:
    """Fig. 4: entries per abstract state in the first recorded episodes, plan vs mdp (run ``run``)."""
    data = {}
    for s in ("plan", "mdp"):
        a = load_run(out / "runs" / c.name / s / f"run{run}.npz")
        if a is None or "entries" not in a:
            return None
        data[s] = a["entries"]
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    z = np.flatnonzero((data["plan"] > 0) | (data["mdp"] > 0))
    # Order states by plan entries so the plan's path stands out on the left, as in Fig. 4.
    z = z[np.argsort(-data["plan"][z], kind="stable")]
    x = np.arange(z.size)
    ax.bar(x - 0.2, data["plan"][z], width=0.4, label=f"plan ({int((data['plan'] > 0).sum())} states)")
    ax.bar(x + 0.2, data["mdp"][z], width=0.4, label=f"mdp ({int((data['mdp'] > 0).sum())} states)")
    ax.set_yscale("log")
    ax.set_xlabel("abstract state (sorted by plan entries)")
    ax.set_ylabel("entries")
    ax.set_title(f"Fig. 4: abstract-state entries, first {c.record_episodes} episodes, SARSA run {run}", fontsize=10)
    ax.legend(fontsize=8)
    return _save(plt, fig, path)


def _final_flags(out: Path, c: ExperimentConfig, shaping: str) -> np.ndarray:
    vals = []
    for r in range(c.runs):
        a = load_run(out / "runs" / c.name / shaping / f"run{r}.npz")
        if a is not None:
            vals.append(final_mean(a["flags"]))
    return np.asarray(vals, dtype=np.float64)


def level_plot(out: Path, configs: list[ExperimentConfig], path: Path) -> Path | None:
    """The level-effect experiment: final flags against the constant c added to Phi.

    One line per shaping of the sweep (plan, mdp-shifted): mean final flags over runs with its
    95 % Student-t interval clipped to [0, 6], at each c of the sweep configs loaded; the level
    of mdp-vi at the start (``level-control``'s c) is marked, with the control and
    ``level-relative`` as single points when they ran. ``None`` when no sweep config ran.
    """
    by_name = {c.name: c for c in configs}
    sweep = [(c, by_name[f"level-{level_name(c)}"]) for c in LEVEL_SWEEP if f"level-{level_name(c)}" in by_name]
    if not sweep:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    drawn = False
    for shaping, marker in (("plan", "o"), ("mdp-shifted", "s")):
        xs, ms, los, his = [], [], [], []
        for c, cfg in sweep:
            if shaping not in cfg.shapings:
                continue
            f = _final_flags(out, cfg, shaping)
            if f.size == 0:
                continue
            lo, hi = t_interval(f, bounds=(0.0, 6.0))
            xs.append(c)
            ms.append(f.mean())
            los.append(f.mean() - lo)
            his.append(hi - f.mean())
        if xs:
            ax.errorbar(xs, ms, yerr=[los, his], marker=marker, capsize=3, lw=1.2, label=f"{shaping} + c")
            drawn = True
    if not drawn:
        plt.close(fig)
        return None
    ctl = by_name.get("level-control")
    if ctl is not None:
        level = resolve_level(ctl, ctl.offset)
        ax.axvline(level, color="grey", ls=":", lw=1, label=f"mdp-vi level Phi(z0) = {level:.1f}")
        for name, shaping, x, label in (("level-control", "plan", level, "plan + level"),
                                        ("level-relative", "mdp-relative", 0.0, "mdp-vi - level")):
            cfg = by_name.get(name)
            f = _final_flags(out, cfg, shaping) if cfg is not None else np.zeros(0)
            if f.size:
                lo, hi = t_interval(f, bounds=(0.0, 6.0))
                ax.errorbar([x], [f.mean()], yerr=[[f.mean() - lo], [hi - f.mean()]], marker="D", ls="none",
                            capsize=3, label=label)
    ax.set_xscale("symlog", linthresh=10.0)
    ax.set_ylim(-0.2, 6.2)
    ax.set_xlabel("constant c added to Phi (symmetric log scale)")
    ax.set_ylabel("final flags (mean, 95 % interval)")
    ax.set_title("Level effect: SARSA on the correct world, omega = 1, Q initialised to 0", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(plt, fig, path)


def _revision_episodes(out: Path, c: ExperimentConfig, shaping: str) -> list[np.ndarray]:
    runs = []
    for r in range(c.runs):
        a = load_run(out / "runs" / c.name / shaping / f"run{r}.npz")
        if a is not None and "revision_episode" in a:
            runs.append(a["revision_episode"][a["revision_applied"]])
    return runs


def revision_plot(out: Path, configs: list[ExperimentConfig], pair: str, path: Path) -> Path | None:
    """A wrong-knowledge world with and without knowledge revision: mean return per episode, per learner.

    One panel per learner whose ``revise-<pair>-<learner>`` config ran: the revised shaping's curve
    next to none and plan of the paper's config of the same world and learner (when they ran), and
    below the curves a tick per run at each episode from which a revision's knowledge was in effect.
    ``None`` when no revision config of the pair ran.
    """
    by_name = {c.name: c for c in configs}
    panels = [(lr, by_name[f"revise-{pair}-{lr}"], by_name.get(f"{pair}-{lr}")) for lr in ("sarsa", "dyna")
              if f"revise-{pair}-{lr}" in by_name]
    if not panels:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, len(panels), figsize=(6.0 * len(panels), 4.0), squeeze=False)
    drawn = False
    for ax, (lr, rev, base) in zip(axes[0], panels, strict=True):
        lines = [(base, s, s) for s in ("none", "plan") if base is not None and s in base.shapings]
        lines += [(rev, s, "plan + revision") for s in rev.shapings]
        for c, s, label in lines:
            y = _mean_curve(out, c, s, "env_return")
            if y is not None:
                x, m = smooth(y)
                ax.plot(x, m, label=label, lw=1.2)
                drawn = True
        marks = _revision_episodes(out, rev, rev.shapings[0])
        for i, eps in enumerate(marks):
            # Episodes are 0-based, the axis 1-based and logarithmic.
            ax.plot(eps + 1, np.full(eps.size, -25.0 - 8.0 * i), "|", color="black", ms=5, mew=0.8,
                    label="revision in effect (one row per run)" if i == 0 else None)
        ax.set_xscale("log")
        ax.set_xlabel("episode (log scale; mean over runs and geometric bins)")
        ax.set_ylabel("mean return")
        ax.set_title(f"{pair}, {'SARSA' if lr == 'sarsa' else 'Dyna-Q'}", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="center right")
    if not drawn:
        plt.close(fig)
        return None
    return _save(plt, fig, path)


def make_plots(out: str | Path, configs: list[ExperimentConfig]) -> list[Path]:
    """Every figure for the configs; returns the files written (into ``out/plots``)."""
    out = Path(out)
    plots = out / "plots"
    written: list[Path | None] = []
    written.append(level_plot(out, configs, plots / "level.png"))
    for pair in REVISION_PAIRS:
        written.append(revision_plot(out, configs, pair, plots / f"revision-{pair}.png"))
    for c in configs:
        if c.name in LEVEL_CONFIGS or c.name.startswith("revise-"):  # level.png / revision-*.png show them
            continue
        label = {"fig3": "fig3", "fig7": "fig7", "plan-too-long-sarsa": "fig8"}.get(c.name, c.name)
        written.append(
            curve_plot(
                out,
                c,
                "env_return",
                plots / f"{label}.png",
                f"{c.figure}: {c.pair}, {c.learner}",
                "mean return",
            )
        )
        if c.name == "fig3":
            written.append(
                curve_plot(
                    out,
                    c,
                    "steps",
                    plots / "fig6.png",
                    "Fig. 6: steps per episode, SARSA",
                    "steps per episode",
                )
            )
            if c.record_episodes:
                written.append(visits_plot(out, c, plots / "fig4.png"))
    return [p for p in written if p is not None]


__all__ = ["level_plot", "make_plots", "revision_plot", "smooth"]
