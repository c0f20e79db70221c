"""MiniGrid studies: SB3 PPO with and without plan shaping on DoorKey and UnlockPickup.

Each run trains PPO (``MlpPolicy`` on :class:`minigrid.wrappers.ImgObsWrapper`'s 7x7x3 view,
rl-baselines3-zoo's MiniGrid hyperparameters with fewer gradient steps, :data:`PPO_KWARGS`) on 8 copies of the env,
on one CPU thread, and records every episode's own env return (a ``Monitor`` inside the
shaping records it, so the shaping never enters the numbers). The shaped condition puts
:class:`~planshape.ShapeReward` with the task's plan potential (Fig. 1, ω = 1 / plan length,
so the whole plan is worth MiniGrid's best return, 1) between the env and the observation
wrapper; see :func:`planshape.envs.minigrid.make_minigrid_env`.

What the page reports, per condition, over seeds (means with 95 % Student-t intervals):

* the **final return**: the mean env return of the episodes that end in the last 10 % of the
  budget, and the **final success**: the fraction of those episodes that reach the goal;
* **steps to threshold**: the first step at which the mean return of the last
  :data:`WINDOW` episodes reaches :data:`THRESHOLD`, and how many runs get there at all
  (compared between conditions with Fisher's exact test).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from planshape.experiments.stats import first_reach, format_ci, mean_ci, proportion_test
from planshape.experiments.studies.base import Study, StudyJob
from planshape.fileio import write_atomic, write_text_atomic

#: PPO's settings: rl-baselines3-zoo's for MiniGrid, without its VecNormalize (which would
#: rescale the shaping with the reward) and with minibatches of 256 and 4 epochs instead of
#: 64 and 10 (a tenth of the gradient steps, so that a study fits one shared core).
PPO_KWARGS: dict[str, Any] = {
    "n_steps": 128,
    "batch_size": 256,
    "gae_lambda": 0.95,
    "gamma": 0.99,
    "n_epochs": 4,
    "ent_coef": 0.0,
    "learning_rate": 2.5e-4,
    "clip_range": 0.2,
}
N_ENVS = 8
#: The smoothed return is the mean over this many consecutive episodes.
WINDOW = 100
#: A run "solves" the task when its smoothed env return reaches this.
THRESHOLD = 0.5
#: The final window: episodes that end in the last this-fraction of the budget.
FINAL_FRACTION = 0.1
#: A learning curve starts where every seed has ended this many episodes.
MIN_EPISODES = 10
#: Points of the learning curves.
CURVE_POINTS = 100


def run_ppo(job: StudyJob) -> dict[str, np.ndarray]:
    """Train PPO for one (condition, seed); returns each episode's end step, env return and length."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from planshape.envs.minigrid import make_minigrid_env

    cfg = job.config
    torch.set_num_threads(1)  # one core per run: the machine is shared and runs go in parallel

    def make() -> Any:
        return make_minigrid_env(
            cfg["env_id"], potential=cfg["potential"], gamma=cfg["ppo"]["gamma"], observation="image",
            wrap_inner=Monitor,
        )

    episodes: list[tuple[int, float, int]] = []

    class Episodes(BaseCallback):
        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                ep = info.get("episode")
                if ep is not None:
                    episodes.append((self.num_timesteps, float(ep["r"]), int(ep["l"])))
            return True

    venv = DummyVecEnv([make] * cfg["n_envs"])
    model = PPO("MlpPolicy", venv, seed=job.seed, device="cpu", verbose=0, **cfg["ppo"])
    model.learn(cfg["timesteps"], callback=Episodes())
    venv.close()
    ends, returns, lengths = zip(*episodes, strict=True) if episodes else ((), (), ())
    return {
        "episode_end": np.asarray(ends, dtype=np.int64),
        "env_return": np.asarray(returns, dtype=np.float64),
        "length": np.asarray(lengths, dtype=np.int32),
        "timesteps": np.asarray(model.num_timesteps, dtype=np.int64),
    }


# --------------------------------------------------------------------------------------------
# Measures
# --------------------------------------------------------------------------------------------


def smoothed(arrays: dict[str, np.ndarray], grid: np.ndarray, window: int = WINDOW) -> np.ndarray:
    """Mean env return of the last ``window`` episodes ended by each step of ``grid`` (NaN before any)."""
    ends, ret = arrays["episode_end"], arrays["env_return"]
    c = np.concatenate([[0.0], np.cumsum(ret)])
    n = np.searchsorted(ends, grid, side="right")  # episodes ended by each grid step
    lo = np.maximum(0, n - window)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = (c[n] - c[lo]) / (n - lo)
    out[n == 0] = np.nan
    return out


def steps_to_threshold(arrays: dict[str, np.ndarray], threshold: float = THRESHOLD, window: int = WINDOW) -> int | None:
    """The first step at which the smoothed return reaches ``threshold`` (``None`` if never)."""
    episode = first_reach(arrays["env_return"], threshold, window)
    return None if episode is None else int(arrays["episode_end"][episode - 1])


def final_episodes(arrays: dict[str, np.ndarray], budget: int) -> np.ndarray:
    """Env returns of the episodes that end in the last :data:`FINAL_FRACTION` of the budget."""
    return arrays["env_return"][arrays["episode_end"] > budget * (1 - FINAL_FRACTION)]


def _fmt(values: list[float], digits: int = 2) -> str:
    return format_ci(values, digits)


# --------------------------------------------------------------------------------------------
# Jobs and report
# --------------------------------------------------------------------------------------------


def _jobs(name: str, envs: list[tuple[str, int]], quick_envs: list[tuple[str, int]], seeds_full: int):
    def make_jobs(quick: bool, seeds: int | None) -> list[StudyJob]:
        n = seeds or (2 if quick else seeds_full)
        jobs = []
        for env_id, budget in quick_envs if quick else envs:
            ppo = dict(PPO_KWARGS, n_steps=64, batch_size=64) if quick else dict(PPO_KWARGS)
            n_envs = 2 if quick else N_ENVS
            for potential in (None, "plan"):
                cond = f"{env_id.removeprefix('MiniGrid-')}/{potential or 'none'}"
                cfg = {"env_id": env_id, "potential": potential, "timesteps": budget, "n_envs": n_envs, "ppo": ppo,
                       "observation": "image", "planner": "fast-downward-opt"}
                jobs.extend(StudyJob(name, cond, 1000 + s, cfg) for s in range(n))
        return jobs

    return make_jobs


def report_ppo(study: Study, jobs: list[StudyJob], results: dict, page_dir: Path, context: dict) -> Path:
    """Write ``<name>.md`` and ``img/<name>-<env>.png`` for a PPO study."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    page_dir = Path(page_dir)
    conds: dict[str, list[StudyJob]] = {}
    for j in jobs:
        conds.setdefault(j.condition, []).append(j)
    envs = sorted({j.config["env_id"] for j in jobs})
    rows = []
    plots = []
    reached: dict[str, tuple[int, int]] = {}
    for env_id in envs:
        fig, ax = plt.subplots(figsize=(6, 3.6))
        for cond, cjobs in conds.items():
            if cjobs[0].config["env_id"] != env_id:
                continue
            budget = int(cjobs[0].config["timesteps"])
            arrs = [results[(j.condition, j.seed)] for j in cjobs]
            grid = np.linspace(budget / CURVE_POINTS, budget, CURVE_POINTS)
            curves = np.array([smoothed(a, grid) for a in arrs])
            # A point is drawn once every seed has ended MIN_EPISODES episodes: before that the
            # "mean" is one or two lucky episodes of some seeds.
            counts = np.array([np.searchsorted(a["episode_end"], grid, side="right") for a in arrs])
            seen = (counts >= MIN_EPISODES).all(axis=0)
            mean = np.full(grid.size, np.nan)
            mean[seen] = np.nanmean(curves[:, seen], axis=0)
            if len(arrs) > 1:
                half = np.array([mean_ci(col[np.isfinite(col)])[1] if np.isfinite(col).sum() > 1 else 0.0
                                 for col in curves.T])
                ax.fill_between(grid, mean - half, mean + half, alpha=0.2)
            ax.plot(grid, mean, label=cond.split("/")[-1])
            finals = [float(final_episodes(a, budget).mean()) if final_episodes(a, budget).size else 0.0 for a in arrs]
            success = [float((final_episodes(a, budget) > 0).mean()) if final_episodes(a, budget).size else 0.0
                       for a in arrs]
            hits = [steps_to_threshold(a) for a in arrs]
            got = [h for h in hits if h is not None]
            reached[cond] = (len(got), len(arrs))
            rows.append((cond, len(arrs), budget, _fmt(finals), _fmt(success), f"{len(got)}/{len(arrs)}",
                         _fmt([float(h) for h in got], 0) if got else "never"))
        ax.axhline(THRESHOLD, color="grey", lw=0.8, ls="--")
        ax.set_xlabel("environment steps")
        ax.set_ylabel(f"env return (mean of last {WINDOW} episodes)")
        ax.set_title(f"{env_id}: PPO, mean over seeds, 95 % interval")
        ax.legend(title="shaping")
        fig.tight_layout()
        rel = f"img/{study.name}-{env_id.removeprefix('MiniGrid-').lower()}.png"
        write_atomic(page_dir / rel, lambda fh, fig=fig: fig.savefig(fh, format="png", dpi=90))
        plt.close(fig)
        plots.append((env_id, rel))

    lines = [
        f"# Study: {study.name}",
        "",
        study.description,
        "",
        f"Made by `{context['command']}` on {context['date']} ({context['machine']}; "
        f"{context['jobs']} worker(s); {context['run_seconds'] / 60:.1f} min of run time in total).",
        "",
        "Setup: SB3 PPO, `MlpPolicy` on `ImgObsWrapper` (the agent's 7x7x3 view), "
        f"{jobs[0].config['n_envs']} envs, " + ", ".join(f"{k}={v}" for k, v in jobs[0].config["ppo"].items())
        + ", one CPU thread per run. Shaping `plan`: `ShapeReward` with Fig. 1's potential over the plan of "
        "the task's PDDL, ω = 1 / plan length, Φ(terminal) = 0; `none`: the env's own reward. "
        "Every number is the env's own return (1 − 0.9·steps/max_steps on success, 0 otherwise).",
        "",
        f"Thresholds: a run reaches the threshold at the first step where the mean env return of its last "
        f"{WINDOW} episodes is ≥ {THRESHOLD}. Final return / success: the episodes that end in the last "
        f"{FINAL_FRACTION:.0%} of the budget. ± is the half-width of the 95 % Student-t interval over seeds; "
        "steps to threshold are over the runs that reached it.",
        "",
        "| condition | seeds | budget (steps) | final return | final success | reached threshold "
        "| steps to threshold |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [f"| {c} | {n} | {b:,} | {f} | {s} | {r} | {t} |" for c, n, b, f, s, r, t in rows]
    lines.append("")
    for env_id in envs:
        short = env_id.removeprefix("MiniGrid-")
        a, b = reached.get(f"{short}/plan"), reached.get(f"{short}/none")
        if a and b:
            p = proportion_test(a[0], a[1], b[0], b[1])
            lines.append(f"- {short}: runs reaching the threshold, plan {a[0]}/{a[1]} vs none {b[0]}/{b[1]}, "
                         f"Fisher's exact test p = {p:.3g}.")
    lines.append("")
    for env_id, rel in plots:
        lines += [f"![{env_id} learning curves]({rel})", ""]
    lines += ["What the numbers mean, and why: [the studies' overview](index.md).", ""]
    page = page_dir / f"{study.name}.md"
    write_text_atomic(page, "\n".join(lines))
    return page


DOORKEY = Study(
    name="doorkey",
    description="MiniGrid DoorKey-8x8: SB3 PPO with and without plan-based shaping "
    "(pddl/doorkey/, planshape.envs.minigrid.doorkey_abstraction).",
    make_jobs=_jobs("doorkey", [("MiniGrid-DoorKey-8x8-v0", 100_000)], [("MiniGrid-DoorKey-5x5-v0", 512)], 5),
    run=run_ppo,
    report=report_ppo,
    pddl=("pddl/doorkey/domain.pddl", "pddl/doorkey/problem.pddl"),
    default_seeds=5,
)

UNLOCKPICKUP = Study(
    name="unlockpickup",
    description="MiniGrid UnlockPickup: SB3 PPO with and without plan-based shaping "
    "(pddl/unlockpickup/, planshape.envs.minigrid.unlockpickup_abstraction).",
    make_jobs=_jobs("unlockpickup", [("MiniGrid-UnlockPickup-v0", 100_000)], [("MiniGrid-UnlockPickup-v0", 512)],
                    5),
    run=run_ppo,
    report=report_ppo,
    pddl=("pddl/unlockpickup/domain.pddl", "pddl/unlockpickup/problem.pddl"),
    default_seeds=5,
)

__all__ = ["DOORKEY", "PPO_KWARGS", "THRESHOLD", "UNLOCKPICKUP", "WINDOW", "report_ppo", "run_ppo",
           "smoothed", "steps_to_threshold"]
