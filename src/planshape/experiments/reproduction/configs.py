"""The named experiment configurations of the reproduction (Sections V and VII of the paper).

This is the one place that says which world, knowledge, learner, shapings and
hyperparameters each experiment uses. The report (:mod:`planshape.experiments.reproduction.report`)
refers to configs by name.

Shapings (Section V) map onto registered potentials (:data:`SHAPING_POTENTIALS`):
``none`` (no shaping), ``plan`` (Fig. 1 over the STRIPS plan), ``mdp`` (the abstract MDP's
value function used directly, Section III-B: potential ``mdp-vi``, Φ = 100·0.99^d(z)),
``flags`` (goal-count over ``taken``, the paper's flags(s)), ``composed`` (plan + flags) and
``mdp-path`` (Fig. 1 over the abstract MDP's best path, the paper's proposed improvement).
Beyond the paper: ``mdp-shifted`` (the shifted distance ω·(d(z0) − d(z)), Φ(z0) = 0, the
reproduction's ``mdp`` before issue 10), ``mdp-relative`` (``mdp-vi`` − Φ(z0)), ``mdp-return``
and ``cost-aware``.

The headline configurations (the ones claims 1-12 are judged on) follow the paper where it
speaks: ω = 1 (Fig. 5 gives potentials in plan steps) and the raw potential of terminal
states (the paper never zeroes it). Planshape's own defaults (scale "auto", zero terminal Φ)
are named variants (``fig3-scaled``, ``fig3-zero-terminal``, ``fig7-scaled``).

Levels: ``offset`` and ``q_init`` take a number or :data:`LEVEL` / ``"-" + LEVEL``, the level of
the literal MDP potential, Φ_mdp-vi(z0) of the config's pair (about 100·0.99^16 = 85.1),
computed by the runner from the potential rather than typed in.

Plans: a config's ``plan_source`` is ``None`` (the pair's fixed plan file when it has one,
Fig. 5 for ``correct``, else the planner ``planner``), a path to a plan file (relative to
``pddl/`` or absolute), or a callable ``(task) -> Plan`` (hook for e.g. a cost-aware plan).
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from planshape.agents.common import DEFAULT_ALPHA, DEFAULT_EPS_END, DEFAULT_EPS_START, DEFAULT_GAMMA
from planshape.agents.dyna_q import DEFAULT_PLANNING_STEPS
from planshape.envs.maze_map import MAX_EPISODE_STEPS, MAX_RETURN
from planshape.errors import ConfigurationError
from planshape.planning.revision import DEFAULT_ATTEMPTS

#: Shaping name -> registered potential name (``None``: no shaping).
SHAPING_POTENTIALS: dict[str, str | None] = {
    "none": None,
    "plan": "plan",
    # Section III-B read literally: V of the abstract MDP (value iteration, R = 100 on entering
    # the goal, gamma_vi = 0.99) used directly as the potential.
    "mdp": "mdp-vi",
    "flags": "goal-count",
    "composed": "composed",
    "mdp-path": "mdp-path",
    # Beyond the paper: Fig. 1 over a cost-aware plan whose step values are low-level distances
    # (planshape.envs.flag_costs); not a registry potential, the runner builds it.
    "cost-aware": "cost-aware",
    # Beyond the paper: the abstract MDP with the maze's own reward (ends in the goal area, 100 per flag).
    "mdp-return": "mdp-return",
    # Beyond the paper: the shifted distance omega * (d(z0) - d(z)) (Phi(z0) = 0), the
    # reproduction's mdp before issue 10; the level-effect experiment's "mdp" at level 0.
    "mdp-shifted": "mdp",
    # Beyond the paper: mdp-vi minus its level Phi(z0), the literal potential shifted to 0 at z0.
    "mdp-relative": "mdp-vi",
    # Beyond the paper (issue 14): Fig. 1 over the plan, with knowledge revision while learning:
    # the runner runs it with planshape.experiments.compiled.revise.run_with_revision.
    "revised": "plan",
}
#: Shapings run with knowledge revision (the config's revision_* fields are its parameters).
REVISED: tuple[str, ...] = ("revised",)
#: Options a shaping passes to its potential beyond the config's (never filtered: an option the
#: potential does not take is an error).
SHAPING_OPTIONS: dict[str, dict[str, Any]] = {"mdp-relative": {"relative": True}}
#: The paper's five shaping options (Section V).
FIVE: tuple[str, ...] = ("none", "plan", "mdp", "flags", "composed")
#: The four shapings that have a potential (variants borrow ``none`` from the headline config:
#: without a potential, scale, terminal potential and offset change nothing).
SHAPED: tuple[str, ...] = ("plan", "mdp", "flags", "composed")
#: ``offset`` / ``q_init`` value standing for the literal MDP potential's level Phi_mdp-vi(z0).
LEVEL = "mdp-level"
_LEVELS = (LEVEL, "-" + LEVEL)
#: Greedy tie-breaking of the learners: uniformly at random (the default) or the first index.
TIE_BREAKS = ("random", "first")
#: The level-effect sweep's constants (issue 10, typed as given there).
LEVEL_SWEEP: tuple[float, ...] = (0.0, 16.0, 30.0, 50.0, 84.0, 150.0, 300.0, 600.0)
#: The sweep's constants in ``--quick``.
QUICK_LEVEL_SWEEP: tuple[float, ...] = (0.0, 84.0, 600.0)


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
        scale, max_return: the potentials' scale ω (``"auto"``: ``max_return`` / range); 1 in the
            headline configs (the paper's plan steps).
        zero_terminal: ``Phi`` of terminal states is 0 in ``F`` (``False`` in the headline
            configs: the paper keeps the raw terminal potential).
        offset: a constant added to every shaping's ``Phi`` (after scaling; a number or
            :data:`LEVEL` / ``"-mdp-level"``); 0 changes nothing.
        q_init: the learners' initial Q value (a number or :data:`LEVEL` / ``"-mdp-level"``).
        tie_break: greedy tie-breaking, ``"random"`` (uniform, the default) or ``"first"``.
        record_episodes: record abstract-state visits in the first this-many episodes (Fig. 4).
        max_episode_steps: steps after which an episode is truncated: planshape's safeguard
            (:data:`planshape.envs.MAX_EPISODE_STEPS`), the paper names no limit.
        planner_timeout: seconds for the planner.
        revision_attempts: for the :data:`REVISED` shapings, the
            :class:`~planshape.planning.revision.Revision` budget ``attempts`` (time steps in a plan
            state before its never-seen plan transition counts as refuted).
        revision_goals: for the :data:`REVISED` shapings, whether goal atoms may be added (``goals``).
        revision_chunk: for the :data:`REVISED` shapings, ``None`` (revise after any episode that
            brought new evidence, as ``shape_env(..., revise=...)`` does) or episodes between checks.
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
    scale: float | str = 1.0
    max_return: float = MAX_RETURN
    zero_terminal: bool = False
    offset: float | str = 0.0
    q_init: float | str = 0.0
    tie_break: str = "random"
    record_episodes: int = 0
    max_episode_steps: int = MAX_EPISODE_STEPS
    planner_timeout: float = 120.0
    revision_attempts: int = DEFAULT_ATTEMPTS
    revision_goals: bool = False
    revision_chunk: int | None = None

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
        for name in ("offset", "q_init"):
            _check_level(self.name, name, getattr(self, name))
        if self.tie_break not in TIE_BREAKS:
            raise ConfigurationError(
                f"config {self.name!r}: tie_break must be one of {', '.join(TIE_BREAKS)}, got {self.tie_break!r}"
            )
        if self.offset != 0.0 and "cost-aware" in self.shapings:
            raise ConfigurationError(
                f"config {self.name!r}: offset={self.offset!r} is not supported for the cost-aware shaping "
                "(its potential is not built by build_potential); use offset 0 or another shaping"
            )
        if any(s in REVISED for s in self.shapings):
            self._check_revision()
        if not isinstance(self.zero_terminal, bool):
            raise ConfigurationError(f"config {self.name!r}: zero_terminal must be True or False, "
                                     f"got {self.zero_terminal!r}")

    def _check_revision(self) -> None:
        from planshape.planning.revision import Revision

        if self.offset != 0.0 or self.record_episodes:
            raise ConfigurationError(
                f"config {self.name!r}: the revised shaping runs without offset and visit recording, got "
                f"offset={self.offset!r}, record_episodes={self.record_episodes!r}"
            )
        try:
            Revision(attempts=self.revision_attempts, goals=self.revision_goals)
        except ConfigurationError as exc:
            raise ConfigurationError(f"config {self.name!r}: {exc}") from None
        c = self.revision_chunk
        if c is not None and (isinstance(c, bool) or not isinstance(c, int) or c < 1):
            raise ConfigurationError(f"config {self.name!r}: revision_chunk must be None or a positive int, got {c!r}")

    def revision(self) -> Any:
        """The :class:`~planshape.planning.revision.Revision` of the config's revised shapings."""
        from planshape.planning.revision import Revision

        return Revision(attempts=self.revision_attempts, goals=self.revision_goals)

    def to_json(self) -> dict[str, Any]:
        """A JSON-able dict (a callable plan source is named by its qualified name)."""
        d = asdict(self)
        src = self.plan_source
        if callable(src):
            d["plan_source"] = f"callable:{getattr(src, '__module__', '?')}.{getattr(src, '__qualname__', repr(src))}"
        d["shapings"] = list(self.shapings)
        return d


def _check_level(config: str, name: str, value: Any) -> None:
    if isinstance(value, str):
        if value not in _LEVELS:
            raise ConfigurationError(
                f"config {config!r}: {name} must be a number or one of {', '.join(map(repr, _LEVELS))}, got {value!r}"
            )
        return
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigurationError(f"config {config!r}: {name} must be a finite number or {LEVEL!r}, got {value!r}")


def level_name(c: float) -> str:
    """The config-name suffix of a sweep constant: ``c16``, ``c600``, ``c12.5``."""
    return f"c{c:g}"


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
    """Every experiment of the reproduction, by name, in report order.

    The paper's experiments come first (:data:`PAPER_EXPERIMENTS` and the mdp-path proposal), in
    the paper's settings (ω = 1, raw terminal potential, ``mdp`` = ``mdp-vi``); then the rows
    beyond the paper: the settings variants, the other mdp potentials, the level-effect
    experiment, the sensitivity rows and the other map reconstructions.
    """
    configs = [
        # Fig. 3 (return), Fig. 6 (steps of the same runs) and Fig. 4 (visits of the first 50
        # episodes; recording is cheap, so every run records and run 0 is the paper's single run).
        ExperimentConfig("fig3", "Fig. 3, 4, 6", "correct", "sarsa", record_episodes=50),
        ExperimentConfig("fig7", "Fig. 7", "correct", "dyna_q"),
        ExperimentConfig("plan-too-long-sarsa", "Fig. 8, VII-B1 (SARSA)", "plan-too-long", "sarsa"),
        ExperimentConfig("plan-too-long-dyna", "VII-B1 (Dyna-Q)", "plan-too-long", "dyna_q"),
        *_both("impossible-transition", "VII-B2", "impossible-transition"),
        *_both("missing-goal", "VII-B3", "missing-goal"),
        *_both("wrong-sequence", "VII-B4", "wrong-sequence"),
        *_both("mdp-path", "VII-A1 proposal", "correct", shapings=("mdp-path",)),
        # Planshape's defaults as variants of the paper's settings (the shapings with a potential;
        # the report borrows the headline's no-shaping runs, which these settings do not change).
        ExperimentConfig("fig3-scaled", "Fig. 3 with potentials scaled to the return 600 (planshape's default)",
                         "correct", "sarsa", shapings=SHAPED, scale="auto"),
        ExperimentConfig("fig3-zero-terminal", "Fig. 3 with Phi(terminal) = 0 (planshape's default)", "correct",
                         "sarsa", shapings=SHAPED, zero_terminal=True),
        ExperimentConfig("fig7-scaled", "Fig. 7 with potentials scaled to the return 600 (planshape's default)",
                         "correct", "dyna_q", shapings=SHAPED, scale="auto"),
        # The reproduction's mdp before issue 10: the shifted distance, Phi(z0) = 0.
        ExperimentConfig("fig3-mdp-shifted", "Fig. 3, 4 with the shifted-distance MDP potential", "correct", "sarsa",
                         shapings=("mdp-shifted",), record_episodes=50),
        ExperimentConfig("fig7-mdp-shifted", "Fig. 7 with the shifted-distance MDP potential", "correct", "dyna_q",
                         shapings=("mdp-shifted",)),
        # Tests an explanation of claims 2-4: an abstract MDP that, like the maze, pays per flag on arrival.
        ExperimentConfig("fig3-mdp-return", "Fig. 3, 4 with the abstract MDP of the maze's own reward", "correct",
                         "sarsa", shapings=("mdp-return",), record_episodes=50),
        # Beyond the paper (issue 6): plans that know the low-level cost of abstract actions.
        *_both("cost-aware", "beyond the paper: cost-aware plan", "correct", shapings=("cost-aware",)),
        *_both("wrong-sequence-cost-aware", "beyond the paper: cost-aware plan", "wrong-sequence",
               shapings=("cost-aware",)),
        # The level effect (issue 10, beyond the paper): plan shaping at mdp-vi's level fails like
        # mdp-vi, mdp-vi moved to 0 at z0 does not; a sweep of the constant for plan and mdp-shifted.
        ExperimentConfig("level-control", "level effect: plan + Phi_mdp-vi(z0)", "correct", "sarsa",
                         shapings=("plan",), offset=LEVEL),
        ExperimentConfig("level-relative", "level effect: mdp-vi - Phi_mdp-vi(z0)", "correct", "sarsa",
                         shapings=("mdp-relative",)),
        *[
            ExperimentConfig(f"level-{level_name(c)}", f"level effect: Phi + {c:g}", "correct", "sarsa",
                             shapings=("plan", "mdp-shifted"), runs=5, offset=c)
            for c in LEVEL_SWEEP
        ],
        # Sensitivity (issue 10). Q's initial value: starting Q at c is like adding c to every
        # potential (Wiewiora 2003), so +level predicts that plan shaping fails as level-control
        # does, and -level that mdp-vi recovers as level-relative does. Only mdp runs at -level:
        # pessimistic values trap the other learners (in --quick every episode of none, plan,
        # flags and composed ran to the 10,000-step cap, ~10^9 steps a full run).
        ExperimentConfig("fig3-q-init-level", "Fig. 3 with Q initialised to Phi_mdp-vi(z0)", "correct", "sarsa",
                         q_init=LEVEL),
        ExperimentConfig("fig3-q-init-minus-level", "Fig. 3, mdp-vi with Q initialised to -Phi_mdp-vi(z0)", "correct",
                         "sarsa", shapings=("mdp",), q_init="-" + LEVEL),
        # Greedy ties broken by the first action index instead of uniformly. Without shaping the
        # learner then never leaves its first greedy loop (every --quick episode ran to the cap),
        # so none is not run and claim 1 is not re-checked.
        ExperimentConfig("fig3-tie-first", "Fig. 3 with greedy ties broken by the first action", "correct", "sarsa",
                         shapings=SHAPED, tie_break="first"),
        # Knowledge revision (issue 14, beyond the paper): the four wrong-knowledge worlds with plan
        # shaping that revises the knowledge while learning; the report borrows none and plan (without
        # revision) from the paper's configs of the same world and learner.
        *[
            c
            for pair in REVISION_PAIRS
            for c in _both(f"revise-{pair}", f"{pair} with knowledge revision", pair, shapings=REVISED,
                           revision_goals=pair == "missing-goal")
        ],
        # The map is a reconstruction (Fig. 2 is only described): two others, same knowledge.
        *[
            ExperimentConfig(f"fig3-{alt}", f"Fig. 3, 4 on the map reconstruction {alt}", f"correct-{alt}", "sarsa",
                             record_episodes=50)
            for alt in MAP_VARIANTS
        ],
    ]
    return {c.name: c for c in configs}


#: The wrong-knowledge worlds run with knowledge revision (configs ``revise-<pair>-sarsa`` / ``-dyna``).
REVISION_PAIRS: tuple[str, ...] = ("impossible-transition", "plan-too-long", "missing-goal", "wrong-sequence")

#: The other reconstructions of Fig. 2's map (pairs ``correct-<name>``).
MAP_VARIANTS: tuple[str, ...] = ("alt1", "alt2")

#: The paper's experiments (claim 11 counts these, not the variants).
PAPER_EXPERIMENTS: tuple[str, ...] = (
    "fig3", "fig7", "plan-too-long-sarsa", "plan-too-long-dyna", "impossible-transition-sarsa",
    "impossible-transition-dyna", "missing-goal-sarsa", "missing-goal-dyna", "wrong-sequence-sarsa",
    "wrong-sequence-dyna",
)

#: The level-effect experiment's configs.
LEVEL_CONFIGS: tuple[str, ...] = ("level-control", "level-relative", *(f"level-{level_name(c)}" for c in LEVEL_SWEEP))

#: Aliases accepted by ``--only``: figure names and experiment families.
ALIASES: dict[str, tuple[str, ...]] = {
    "fig4": ("fig3",),
    "fig6": ("fig3",),
    "fig8": ("plan-too-long-sarsa",),
    "paper": (*PAPER_EXPERIMENTS, "mdp-path-sarsa", "mdp-path-dyna"),
    "correct": ("fig3", "fig7"),
    "plan-too-long": ("plan-too-long-sarsa", "plan-too-long-dyna"),
    "impossible-transition": ("impossible-transition-sarsa", "impossible-transition-dyna"),
    "missing-goal": ("missing-goal-sarsa", "missing-goal-dyna"),
    "wrong-sequence": ("wrong-sequence-sarsa", "wrong-sequence-dyna"),
    "mdp-path": ("mdp-path-sarsa", "mdp-path-dyna"),
    "cost-aware": ("cost-aware-sarsa", "cost-aware-dyna", "wrong-sequence-cost-aware-sarsa",
                   "wrong-sequence-cost-aware-dyna"),
    "variants": ("fig3-scaled", "fig3-zero-terminal", "fig7-scaled", "fig3-mdp-shifted", "fig7-mdp-shifted",
                 "fig3-mdp-return"),
    "level": LEVEL_CONFIGS,
    "sensitivity": ("fig3-q-init-level", "fig3-q-init-minus-level", "fig3-tie-first"),
    "maps": tuple(f"fig3-{alt}" for alt in MAP_VARIANTS),
    "revision": tuple(f"revise-{p}-{learner}" for p in REVISION_PAIRS for learner in ("sarsa", "dyna")),
}

#: What ``--quick`` runs without ``--only``: every config but the sweep's intermediate constants,
#: so each family has its short form (see ``planshape.cli.reproduce_cmd``).
QUICK: tuple[str, ...] = tuple(
    n for n in (*ALIASES["paper"], *ALIASES["variants"], *ALIASES["cost-aware"], *ALIASES["sensitivity"],
                *ALIASES["maps"], *ALIASES["revision"], "level-control", "level-relative")
) + tuple(f"level-{level_name(c)}" for c in QUICK_LEVEL_SWEEP)
ALIASES["quick"] = QUICK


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
    "LEVEL",
    "LEVEL_CONFIGS",
    "LEVEL_SWEEP",
    "MAP_VARIANTS",
    "PAPER_EXPERIMENTS",
    "QUICK",
    "REVISED",
    "REVISION_PAIRS",
    "SHAPED",
    "SHAPING_OPTIONS",
    "SHAPING_POTENTIALS",
    "TIE_BREAKS",
    "ExperimentConfig",
    "default_configs",
    "level_name",
    "run_seed",
    "select_configs",
    "stable_hash",
]
