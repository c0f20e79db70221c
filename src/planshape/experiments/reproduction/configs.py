"""The named experiment configurations of the reproduction (Sections V and VII of the paper).

This is the one place that says which world, knowledge, learner, shapings and
hyperparameters each experiment uses. The report (:mod:`planshape.experiments.reproduction.report`)
refers to configs by name.

Shapings (Section V) map onto registered potentials (:data:`SHAPING_POTENTIALS`):
``none`` (no shaping), ``plan`` (Fig. 1 over the STRIPS plan), ``mdp`` (abstract-MDP
potential), ``flags`` (goal-count over ``taken``, the paper's flags(s)), ``composed``
(plan + flags) and ``mdp-path`` (Fig. 1 over the abstract MDP's best path, the paper's
proposed improvement).

Plans: a config's ``plan_source`` is ``None`` (the pair's fixed plan file when it has one,
Fig. 5 for ``correct``, else the planner ``planner``), a path to a plan file (relative to
``pddl/`` or absolute), or a callable ``(task) -> Plan`` (hook for e.g. a cost-aware plan).
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from planshape.agents.common import DEFAULT_ALPHA, DEFAULT_EPS_END, DEFAULT_EPS_START, DEFAULT_GAMMA
from planshape.agents.dyna_q import DEFAULT_PLANNING_STEPS
from planshape.envs.maze_map import MAX_EPISODE_STEPS, MAX_RETURN
from planshape.errors import ConfigurationError

#: Shaping name -> registered potential name (``None``: no shaping).
SHAPING_POTENTIALS: dict[str, str | None] = {
    "none": None,
    "plan": "plan",
    "mdp": "mdp",
    "flags": "goal-count",
    "composed": "composed",
    "mdp-path": "mdp-path",
    # Beyond the paper: Fig. 1 over a cost-aware plan whose step values are low-level distances
    # (planshape.envs.flag_costs); not a registry potential, the runner builds it.
    "cost-aware": "cost-aware",
    # Beyond the paper: the abstract MDP with the maze's own reward (ends in the goal area, 100 per flag).
    "mdp-return": "mdp-return",
}
#: The paper's five shaping options (Section V).
FIVE: tuple[str, ...] = ("none", "plan", "mdp", "flags", "composed")


@dataclass(frozen=True)
class ExperimentConfig:
    """One experiment: a world/knowledge pair, one learner, several shapings.

    Attributes:
        name: unique config name (output folder ``runs/<name>/``).
        figure: the paper's figure or section it reproduces.
        pair: the pair name (:data:`planshape.envs.PAIRS`).
        learner: ``"sarsa"`` or ``"dyna_q"``.
        shapings: keys of :data:`SHAPING_POTENTIALS`.
        planner: planner backend used when there is no plan file.
        plan_source: ``None`` (the pair's plan file, else ``planner``), a plan file path, or a
            callable ``(task) -> Plan``.
        runs, episodes: repetitions and episodes per run.
        gamma, alpha, eps_start, eps_end: Section V's parameters.
        planning_steps: Dyna-Q's ``n``.
        scale, max_return: the potentials' scale (``"auto"``: ``max_return`` / range).
        zero_terminal: ``Phi`` of terminal states is 0 in ``F``.
        record_episodes: record abstract-state visits in the first this-many episodes (Fig. 4).
        max_episode_steps: steps after which an episode is truncated: planshape's safeguard
            (:data:`planshape.envs.MAX_EPISODE_STEPS`), the paper names no limit.
        planner_timeout: seconds for the planner.
    """

    name: str
    figure: str
    pair: str
    learner: str
    shapings: tuple[str, ...] = FIVE
    planner: str = "fast-downward-opt"
    plan_source: str | Callable[..., Any] | None = field(default=None, compare=False)
    runs: int = 10
    episodes: int = 100_000
    gamma: float = DEFAULT_GAMMA
    alpha: float = DEFAULT_ALPHA
    eps_start: float = DEFAULT_EPS_START
    eps_end: float = DEFAULT_EPS_END
    planning_steps: int = DEFAULT_PLANNING_STEPS
    scale: float | str = "auto"
    max_return: float = MAX_RETURN
    zero_terminal: bool = True
    record_episodes: int = 0
    max_episode_steps: int = MAX_EPISODE_STEPS
    planner_timeout: float = 120.0

    def __post_init__(self) -> None:
        if self.learner not in ("sarsa", "dyna_q"):
            raise ConfigurationError(f"config {self.name!r}: learner must be 'sarsa' or 'dyna_q', got {self.learner!r}")
        for s in self.shapings:
            if s not in SHAPING_POTENTIALS:
                raise ConfigurationError(
                    f"config {self.name!r}: unknown shaping {s!r}; known: {', '.join(SHAPING_POTENTIALS)}"
                )
        if self.runs < 1 or self.episodes < 1:
            raise ConfigurationError(f"config {self.name!r}: runs and episodes must be >= 1")

    def to_json(self) -> dict[str, Any]:
        """A JSON-able dict (a callable plan source is named by its qualified name)."""
        d = asdict(self)
        src = self.plan_source
        if callable(src):
            d["plan_source"] = f"callable:{getattr(src, '__module__', '?')}.{getattr(src, '__qualname__', repr(src))}"
        d["shapings"] = list(self.shapings)
        return d


def stable_hash(*parts: str) -> int:
    """A process- and platform-independent 32-bit hash (``zlib.crc32``, not ``hash()``)."""
    return zlib.crc32("\x1f".join(parts).encode("utf-8"))


def run_seed(base_seed: int, config: ExperimentConfig, shaping: str, run: int) -> list[int]:
    """The SeedSequence entropy of run ``run`` of ``config`` with ``shaping``."""
    return [int(base_seed), stable_hash(config.name, shaping, config.learner), int(run)]


def _both(name: str, figure: str, pair: str, **kw: Any) -> list[ExperimentConfig]:
    return [
        ExperimentConfig(f"{name}-sarsa", f"{figure} (SARSA)", pair, "sarsa", **kw),
        ExperimentConfig(f"{name}-dyna", f"{figure} (Dyna-Q)", pair, "dyna_q", **kw),
    ]


def default_configs() -> dict[str, ExperimentConfig]:
    """Every experiment of the reproduction, by name, in report order."""
    configs = [
        # Fig. 3 (return), Fig. 6 (steps of the same runs) and Fig. 4 (visits of the first 50
        # episodes; recording is cheap, so every run records and run 0 is the paper's single run).
        ExperimentConfig("fig3", "Fig. 3, 4, 6", "correct", "sarsa", record_episodes=50),
        ExperimentConfig("fig7", "Fig. 7", "correct", "dyna_q"),
        # The paper keeps the potential of terminal states; planshape zeroes it by default (Grzes 2017).
        ExperimentConfig("fig3-raw-terminal", "Fig. 3 with the paper's raw terminal potential", "correct", "sarsa",
                         zero_terminal=False),
        # The paper's potentials are in plan steps (omega = 1); the default scales them to the return 600.
        ExperimentConfig("fig3-unscaled", "Fig. 3 with unscaled potentials (omega = 1)", "correct", "sarsa", scale=1.0),
        # Tests our explanation of claims 2-4: an abstract MDP that, like the maze, pays per flag on arrival.
        ExperimentConfig("fig3-mdp-return", "Fig. 3, 4 with the abstract MDP of the maze's own reward", "correct",
                         "sarsa", shapings=("mdp-return",), record_episodes=50),
        ExperimentConfig("plan-too-long-sarsa", "Fig. 8, VII-B1 (SARSA)", "plan-too-long", "sarsa"),
        ExperimentConfig("plan-too-long-dyna", "VII-B1 (Dyna-Q)", "plan-too-long", "dyna_q"),
        *_both("impossible-transition", "VII-B2", "impossible-transition"),
        *_both("missing-goal", "VII-B3", "missing-goal"),
        *_both("wrong-sequence", "VII-B4", "wrong-sequence"),
        *_both("mdp-path", "VII-A1 proposal", "correct", shapings=("mdp-path",)),
        # Beyond the paper (issue 6): plans that know the low-level cost of abstract actions.
        *_both("cost-aware", "beyond the paper: cost-aware plan", "correct", shapings=("cost-aware",)),
        *_both("wrong-sequence-cost-aware", "beyond the paper: cost-aware plan", "wrong-sequence",
               shapings=("cost-aware",)),
    ]
    return {c.name: c for c in configs}


#: Aliases accepted by ``--only``: figure names and experiment families.
ALIASES: dict[str, tuple[str, ...]] = {
    "fig4": ("fig3",),
    "fig6": ("fig3",),
    "fig8": ("plan-too-long-sarsa",),
    "correct": ("fig3", "fig7"),
    "plan-too-long": ("plan-too-long-sarsa", "plan-too-long-dyna"),
    "impossible-transition": ("impossible-transition-sarsa", "impossible-transition-dyna"),
    "missing-goal": ("missing-goal-sarsa", "missing-goal-dyna"),
    "wrong-sequence": ("wrong-sequence-sarsa", "wrong-sequence-dyna"),
    "mdp-path": ("mdp-path-sarsa", "mdp-path-dyna"),
    "cost-aware": ("cost-aware-sarsa", "cost-aware-dyna", "wrong-sequence-cost-aware-sarsa",
                   "wrong-sequence-cost-aware-dyna"),
}


def select_configs(
    only: Iterable[str] | None = None,
    *,
    runs: int | None = None,
    episodes: int | None = None,
    configs: dict[str, ExperimentConfig] | None = None,
    **overrides: Any,
) -> list[ExperimentConfig]:
    """The configs to run, optionally a subset and with overridden runs/episodes.

    Args:
        only: config names or :data:`ALIASES`; ``None`` selects all.
        runs: override of every selected config's runs.
        episodes: override of every selected config's episodes.
        configs: the pool (default :func:`default_configs`).
        **overrides: other fields to override (e.g. ``planning_steps``).

    Raises:
        ConfigurationError: an unknown name.
    """
    pool = default_configs() if configs is None else configs
    names: list[str] = []
    for n in only or list(pool):
        expanded = ALIASES.get(n, (n,))
        for e in expanded:
            if e not in pool:
                known = ", ".join([*pool, *ALIASES])
                raise ConfigurationError(f"unknown experiment {n!r}; known: {known}")
            if e not in names:
                names.append(e)
    changes = dict(overrides)
    if runs is not None:
        changes["runs"] = int(runs)
    if episodes is not None:
        changes["episodes"] = int(episodes)
    return [replace(pool[n], **changes) if changes else pool[n] for n in names]


__all__ = [
    "ALIASES",
    "FIVE",
    "SHAPING_POTENTIALS",
    "ExperimentConfig",
    "default_configs",
    "run_seed",
    "select_configs",
    "stable_hash",
]
