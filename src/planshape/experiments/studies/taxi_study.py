"""The Taxi-v4 study: planshape's SARSA and Dyna-Q with no shaping and three per-episode potentials.

Taxi-v4 draws a new start case at every reset, so each shaped run follows the episode: the
potential is an :class:`~planshape.potentials.EpisodePotential` over
:func:`planshape.envs.taxi.taxi_problem` (the episode's own problem, from ``pddl/taxi/``) and
:data:`planshape.envs.taxi.taxi_abstraction`. The shapings:

* ``plan``: Fig. 1 over the plan of the episode's problem;
* ``mdp``: ω·(d(z0) − d(z)), the distance to the goal in the episode's abstract MDP;
* ``goal-count``: the number of the episode's goal atoms that hold.

All use ω = "auto" with Taxi's delivery reward, 20, as the maximum return. Each process
prepares each shaping once (every one of Taxi's 300 start cases is planned once, before the
first run), so the runs of a process share the plans and only the potentials' memory is per run.
The learners are the generic Python ones (:mod:`planshape.agents`), with α = 0.1, γ = 0.99 and
the Taxi measurement's constant ε (:mod:`planshape.experiments.studies.taxi`, whose
``prepare_taxi`` also makes the ``plan`` condition).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from planshape.experiments.stats import final_mean, first_reach, format_ci, mean_ci, proportion_test
from planshape.experiments.studies.base import Study, StudyJob
from planshape.fileio import write_atomic, write_text_atomic

LEARNERS = ("sarsa", "dyna_q")
SHAPINGS = ("none", "plan", "mdp", "goal-count")
#: Episodes per run: Dyna-Q learns from its model as well, so it needs fewer.
EPISODES = {"sarsa": 3000, "dyna_q": 1000}
QUICK_EPISODES = 20
GAMMA = 0.99
ALPHA = 0.1
#: ω = auto with this maximum return: Taxi pays 20 for a delivery.
MAX_RETURN = 20.0
#: tarski's reader and breadth-first search: optimal here, and the fastest for Taxi's 300 problems.
PLANNER = "bfs"
READER = "tarski"
#: A run "solves" Taxi when its smoothed env return reaches this (the optimum is about 8).
THRESHOLD = 0.0

_PREPARED: dict[tuple, Any] = {}


def _prepared(shaping: str, precompute: bool) -> Any:
    key = (shaping, precompute)
    if key not in _PREPARED:
        from planshape.experiments.studies.taxi import prepare_taxi

        if shaping == "plan":
            # The per-episode plan condition of the Taxi measurement ("episode").
            _PREPARED[key] = prepare_taxi("episode", gamma=GAMMA, scale="auto", planner=PLANNER, reader=READER,
                                          precompute=precompute)
        else:
            from planshape.envs.taxi import taxi_abstraction, taxi_domain_path, taxi_problem, taxi_problems
            from planshape.wrappers.prepared import prepare_shaping

            _PREPARED[key] = prepare_shaping(
                taxi_domain_path(), taxi_problem, abstraction=taxi_abstraction, gamma=GAMMA, potential=shaping,
                planner=PLANNER, reader=READER, scale="auto", max_return=MAX_RETURN,
                precompute=taxi_problems() if precompute else None,
            )
    return _PREPARED[key]


def run_taxi_job(job: StudyJob) -> dict[str, np.ndarray]:
    """One (learner, shaping, seed) of the study: per-episode env return, shaped return and steps."""
    import gymnasium as gym

    from planshape.agents import DynaQ, Sarsa, train

    cfg = job.config
    env = gym.make("Taxi-v4")
    if cfg["shaping"] != "none":
        env = _prepared(cfg["shaping"], cfg["precompute"]).wrap(env)
    learner = {"sarsa": Sarsa, "dyna_q": DynaQ}[cfg["learner"]]
    agent = learner(500, 6, alpha=cfg["alpha"], gamma=cfg["gamma"], rng=job.seed)
    schedule = np.full(cfg["episodes"], float(cfg["epsilon"]))
    res = train(env, agent, cfg["episodes"], seed=job.seed, epsilon_schedule=schedule)
    return {
        "env_return": res.env_return.astype(np.float64),
        "shaped_return": res.shaped_return.astype(np.float64),
        "steps": res.steps.astype(np.int32),
    }


def make_jobs(quick: bool, seeds: int | None) -> list[StudyJob]:
    """Learner x shaping x seed."""
    n = seeds or (2 if quick else 10)
    jobs = []
    for learner in LEARNERS:
        episodes = QUICK_EPISODES if quick else EPISODES[learner]
        for shaping in SHAPINGS:
            cfg = {"env_id": "Taxi-v4", "learner": learner, "shaping": shaping, "episodes": episodes,
                   "alpha": ALPHA, "gamma": GAMMA, "epsilon": _epsilon(), "planner": PLANNER, "reader": READER,
                   "scale": "auto", "max_return": MAX_RETURN, "precompute": not quick}
            jobs.extend(StudyJob("taxi", f"{learner}/{shaping}", 2000 + s, cfg) for s in range(n))
    return jobs


def _epsilon() -> float:
    from planshape.experiments.studies.taxi import DEFAULT_EPSILON

    return float(DEFAULT_EPSILON)


def _window() -> int:
    from planshape.experiments.studies.taxi import DEFAULT_WINDOW

    return int(DEFAULT_WINDOW)


def episodes_to_threshold(returns: np.ndarray, threshold: float = THRESHOLD, window: int | None = None) -> int | None:
    """The first episode (1-based) at which the mean of the last ``window`` env returns reaches ``threshold``.

    ``window`` defaults to the Taxi measurement's (:data:`planshape.experiments.studies.taxi.DEFAULT_WINDOW`).
    """
    return first_reach(returns, threshold, _window() if window is None else int(window))


def _fmt(values: list[float], digits: int = 1) -> str:
    return format_ci(values, digits)


def report_taxi(study: Study, jobs: list[StudyJob], results: dict, page_dir: Path, context: dict) -> Path:
    """Write ``taxi.md`` and ``img/taxi-<learner>.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    page_dir = Path(page_dir)
    conds: dict[str, list[StudyJob]] = {}
    for j in jobs:
        conds.setdefault(j.condition, []).append(j)
    rows, plots, reached = [], [], {}
    budgets = {}
    for learner in LEARNERS:
        episodes = next(int(j.config["episodes"]) for j in jobs if j.config["learner"] == learner)
        budgets[learner] = episodes
        fig, ax = plt.subplots(figsize=(6, 3.6))
        for shaping in SHAPINGS:
            cond = f"{learner}/{shaping}"
            if cond not in conds:
                continue
            rets = np.array([results[(j.condition, j.seed)]["env_return"] for j in conds[cond]])
            w = min(_window(), episodes)
            kernel = np.ones(w) / w
            curves = np.array([np.convolve(r, kernel, mode="valid") for r in rets])
            x = np.arange(w, episodes + 1)
            mean = curves.mean(axis=0)
            if len(rets) > 1:
                half = np.array([mean_ci(col)[1] for col in curves.T])
                ax.fill_between(x, mean - half, mean + half, alpha=0.2)
            ax.plot(x, mean, label=shaping)
            finals = [float(v) for v in np.atleast_1d(final_mean(rets))]
            steps = [float(v) for v in np.atleast_1d(final_mean(np.array(
                [results[(j.condition, j.seed)]["steps"] for j in conds[cond]])))]
            hits = [episodes_to_threshold(r) for r in rets]
            got = [h for h in hits if h is not None]
            reached[cond] = (len(got), len(rets))
            rows.append((cond, len(rets), f"{episodes:,}", _fmt(finals), _fmt(steps), f"{len(got)}/{len(rets)}",
                         _fmt([float(h) for h in got], 0) if got else "never"))
        ax.axhline(THRESHOLD, color="grey", lw=0.8, ls="--")
        ax.set_ylim(bottom=-250)
        ax.set_xlabel("episode")
        ax.set_ylabel(f"env return (mean of {_window()} episodes)")
        ax.set_title(f"Taxi-v4, {learner}: mean over seeds, 95 % interval")
        ax.legend(title="shaping")
        fig.tight_layout()
        rel = f"img/taxi-{learner}.png"
        write_atomic(page_dir / rel, lambda fh, fig=fig: fig.savefig(fh, format="png", dpi=90))
        plt.close(fig)
        plots.append((learner, rel))
    lines = [
        "# Study: taxi",
        "",
        study.description,
        "",
        f"Made by `{context['command']}` on {context['date']} ({context['machine']}; "
        f"{context['jobs']} worker(s); {context['run_seconds'] / 60:.1f} min of run time in total).",
        "",
        "Setup: gymnasium Taxi-v4 (200-step limit), "
        + ", ".join(f"{n:,} episodes per {learner} run" for learner, n in budgets.items())
        + f", planshape's Python SARSA and "
        f"Dyna-Q (n = 20 planning steps), α = {ALPHA}, γ = {GAMMA}, constant ε = {_epsilon():g} (the returns include "
        "exploration's mistakes), Q = 0 initially. Shaped runs follow the episode: each reset plans the "
        f"episode's own problem (`planshape.envs.taxi.taxi_problem`, planner `{PLANNER}`, reader `{READER}`; "
        "the 300 start cases are planned before the first run) "
        f"and ω = auto with maximum return {MAX_RETURN:g}. Every number is the env's own return.",
        "",
        f"Threshold: a run reaches it at the first episode where the mean env return of its last {_window()} episodes "
        f"is ≥ {THRESHOLD:g}. Final return / steps: the mean over the last fifth of a run's episodes "
        "(`planshape.experiments.stats.final_mean`). ± is the half-width of the 95 % Student-t interval over "
        "seeds; episodes to threshold are over the runs that reached it.",
        "",
        "| learner/shaping | seeds | episodes | final return | final steps per episode | reached threshold "
        "| episodes to threshold |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [f"| {c} | {n} | {e} | {f} | {s} | {r} | {t} |" for c, n, e, f, s, r, t in rows]
    lines.append("")
    for learner in LEARNERS:
        base = reached.get(f"{learner}/none")
        for shaping in SHAPINGS[1:]:
            other = reached.get(f"{learner}/{shaping}")
            if base and other:
                p = proportion_test(other[0], other[1], base[0], base[1])
                lines.append(f"- {learner}: runs reaching the threshold, {shaping} {other[0]}/{other[1]} vs none "
                             f"{base[0]}/{base[1]}, Fisher's exact test p = {p:.3g}.")
    lines.append("")
    for learner, rel in plots:
        lines += [f"![Taxi-v4 {learner} learning curves]({rel})", ""]
    lines += ["What the numbers mean, and why: [the studies' overview](index.md).", ""]
    page = page_dir / "taxi.md"
    write_text_atomic(page, "\n".join(lines))
    return page


TAXI = Study(
    name="taxi",
    description="Taxi-v4: planshape's SARSA and Dyna-Q, no shaping vs per-episode plan, mdp and goal-count "
    "shaping (pddl/taxi/, planshape.envs.taxi).",
    make_jobs=make_jobs,
    run=run_taxi_job,
    report=report_taxi,
    pddl=("pddl/taxi/domain.pddl",),
    default_seeds=10,
)

__all__ = ["TAXI", "THRESHOLD", "episodes_to_threshold", "make_jobs", "report_taxi", "run_taxi_job"]
