"""``ShapeReward``: adds potential-based shaping F = γΦ(s') − Φ(s) to an environment's reward."""

from __future__ import annotations

import numbers
import warnings
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from planshape.abstraction import Abstraction, AbstractionFn, as_abstraction
from planshape.atoms import CanonicalCache, parse_atom, restrict
from planshape.errors import AbstractionError, ConfigurationError, PlanshapeError
from planshape.planning.names import closest
from planshape.planning.plan import Plan
from planshape.planning.task import Task
from planshape.potentials.base import Potential

#: The one ``info`` key ShapeReward writes; its value is a dict of the wrapper's facts.
INFO_KEY = "planshape"

_MEMO_SIZE = 100_000


class ResetNeededError(PlanshapeError, gym.error.ResetNeeded):
    """``step()`` was called on a :class:`ShapeReward` before ``reset()``, or after an episode ended.

    Also a :class:`gymnasium.error.ResetNeeded`, the error of gymnasium's ``OrderEnforcing``,
    so code that catches that one catches this one too.
    """


class EnvRewardError(PlanshapeError, TypeError):
    """The wrapped env returned a reward that is not a real number (``None``, a string, an array)."""


def check_gamma(gamma: Any) -> float:
    """``gamma`` as a float, when it is a real number in (0, 1] (numpy reals included, ``bool`` not).

    Raises:
        ConfigurationError: anything else, shown with its value.
    """
    if isinstance(gamma, bool | np.bool_) or not isinstance(gamma, numbers.Real) or not 0.0 < gamma <= 1.0:
        raise ConfigurationError(
            f"gamma must be the learner's discount, a real number in (0, 1], got {type(gamma).__name__}: {gamma!r}"
        )
    return float(gamma)


class AtomValidator:
    """Checks that the atoms an abstraction reports exist in the task.

    An atom is known when its predicate is one the abstraction declared, the task defines
    it with that arity, and each argument is an object of the task. Atoms already seen are
    remembered, and so is each abstract state already checked, so the check costs one
    dictionary lookup per step after the first few steps.

    An abstraction that declares only static predicates of the task (those no action changes)
    is refused: every state it reports would look the same to the plan, and Φ would be constant.

    Raises:
        AbstractionError: a declared predicate the task does not define, or only static ones.
    """

    def __init__(self, task: Task | None, predicates: frozenset[str] | None, *, ignore_unknown: bool = False) -> None:
        self.task = task
        self.predicates = predicates
        self.ignore_unknown = ignore_unknown
        self._known: set[str] = set()
        self._unknown: set[str] = set()
        self._checked: dict[frozenset[str], frozenset[str]] = {}
        self._warned = False
        if task is not None and predicates is not None:
            missing = [p for p in sorted(predicates) if p not in task.predicates]
            if missing:
                raise AbstractionError(
                    f"the abstraction declares predicate(s) {missing} that task {task.name} does not define "
                    f"({closest(missing[0], task.predicates)})"
                )
            fluent = task.fluent_predicates
            if fluent and not predicates & fluent:
                raise AbstractionError(
                    f"the abstraction declares only predicates that no action of task {task.name} changes "
                    f"({sorted(predicates) or 'none'}): every state it reports looks the same to the plan, so Φ "
                    f"would be constant and the shaping 0. Declare and report fluent predicates: {sorted(fluent)}"
                )

    def __call__(self, z: frozenset[str]) -> frozenset[str]:
        """``z`` if every atom is known; else raise, or drop the unknown atoms when ignoring them."""
        checked = self._checked.get(z)
        if checked is not None:
            return checked
        checked = self._check_set(z)
        if len(self._checked) >= _MEMO_SIZE:
            self._checked.clear()
        self._checked[z] = checked
        return checked

    def _check_set(self, z: frozenset[str]) -> frozenset[str]:
        if z <= self._known:
            return z
        bad = []
        for atom in z - self._known:
            if atom in self._unknown:
                bad.append((atom, ""))
                continue
            problem = self._check(atom)
            if problem is None:
                self._known.add(atom)
            else:
                self._unknown.add(atom)
                bad.append((atom, problem))
        if not bad:
            return z
        if not self.ignore_unknown:
            atom, problem = bad[0]
            raise AbstractionError(
                f"the abstraction reported {atom!r}, which the task does not know: {problem or 'unknown atom'}. "
                "Fix the abstraction, or pass ignore_unknown_atoms=True to drop such atoms"
            )
        if not self._warned:
            self._warned = True
            warnings.warn(
                f"ignoring atoms the task does not know, e.g. {bad[0][0]!r} ({bad[0][1]}); this warning is shown once",
                stacklevel=3,
            )
        return z - {a for a, _ in bad}

    def _check(self, atom: str) -> str | None:
        pred, args = parse_atom(atom)
        if self.predicates is not None and pred not in self.predicates:
            return f"predicate {pred!r} is not one the abstraction declared ({closest(pred, self.predicates)})"
        if self.task is None:
            return None
        preds = self.task.predicates
        if pred not in preds:
            return f"no predicate {pred!r} ({closest(pred, preds)})"
        if len(args) != preds[pred]:
            return f"{pred!r} takes {preds[pred]} argument(s), got {len(args)}"
        for a in args:
            if a not in self.task.objects:
                return f"no object {a!r} ({closest(a, self.task.objects)})"
        return None


def start_mismatch(
    potential: Potential, z: frozenset[str], predicates: frozenset[str] | None = None
) -> tuple[frozenset[str], frozenset[str]] | None:
    """How the abstract state at reset differs from the start the potential expects, or ``None``.

    Both are compared on the potential's predicates (on ``predicates`` when the potential reads
    every predicate). Returns ``(expected, observed)`` on those predicates when they differ;
    ``None`` when they agree or the potential expects no particular start.
    """
    start = potential.start_state()
    if start is None:
        return None
    if potential.predicates is not None:
        expected, observed = potential.view(start), potential.view(z)  # views are remembered: cheap at each reset
    else:
        expected, observed = restrict(start, predicates), restrict(z, predicates)
    return None if expected == observed else (expected, observed)


class ShapeReward(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Adds potential-based shaping F = γΦ(s') − Φ(s) to each reward (Ng, Harada & Russell 1999).

    A :class:`gymnasium.Wrapper` rather than a ``RewardWrapper``, because Φ needs the states.
    Each time the agent enters a state, the abstraction maps ``(observation, info)`` (and the
    env, for ``fn(observation, info, env)``: the inner env's ``.unwrapped``) to the abstract
    state z and the potential is evaluated on it (in order, so that potentials with memory,
    like Fig. 1's ``Max`` table, see every state).

    Terminal states: when a step ``terminated``, Φ(s') is taken as 0 in F. A non-zero terminal
    potential would change which policies are optimal in episodic tasks (Grześ 2017, "Reward
    shaping in episodic reinforcement learning"): with Φ(terminal) = 0 the shaping terms of an
    episode sum to −Φ(s0), a constant. ``zero_terminal=False`` keeps the paper's raw behaviour
    for faithful replication. When a step is only ``truncated`` the state is not terminal and
    Φ(s') is the real potential. Fig. 1's bookkeeping is done for s' in both cases.

    ``gamma`` must be the learner's discount: the telescoping that leaves optimal policies
    unchanged, Σ γᵗ F_t = γᵀΦ(s_T) − Φ(s0), only holds for the γ the learner discounts with.

    ``info``: the wrapper's facts are in one dict, ``info["planshape"]``, with ``env_reward``
    (the environment's own reward; steps only), ``shaping`` (F; steps only), ``potential``
    (Φ(s'), before any terminal zeroing), ``abstract_state`` (z') and the potential's own facts
    (``plan_step`` for plan potentials: the step of z', -1 off the plan). One key rather
    than several prefixed ones: the env's own keys are left as they are, only one name can
    collide (an env whose info already has ``"planshape"``, e.g. one shaped twice, is an
    error), and a reader takes all the facts of a step at once. The env's info dict itself is
    not modified; each step gets a new one.

    Episodes: like gymnasium's ``OrderEnforcing``, ``step()`` needs ``reset()`` first, and
    again after every step that returned ``terminated`` *or* ``truncated`` (the gymnasium
    convention; vector envs and stable-baselines3 reset for you): shaping from the Φ of a
    finished episode, or from a made-up Φ = 0 before the first reset, would be silently
    wrong, so it is a :class:`ResetNeededError`. The env's reward must be a real number (a
    numpy scalar or a 0-d array of one is fine), else :class:`EnvRewardError`; a nan or
    infinite reward passes through, with a ``UserWarning`` once per wrapper.

    Checks, so that Φ is never 0 by accident: a plan potential (``potential.follows_plan``,
    or one with a :meth:`~planshape.potentials.Potential.start_state`) needs ``task=``, the
    task its plan was made for, so that every atom the abstraction reports is checked
    against it (``check_atoms=False`` runs without, for potentials made from hand-written
    states); an abstraction that declares only static predicates is refused; and when the
    abstract state at a reset is not the potential's start state (compared on the potential's
    predicates), a ``UserWarning`` names both, once per wrapper.

    Args:
        env: the environment.
        potential: a :class:`~planshape.potentials.Potential`.
        gamma: the learner's discount, a real number in (0, 1] (numpy reals too; kept as a float).
        abstraction: maps ``(observation, info)`` or ``(observation, info, env)`` to atoms (an
            :class:`Abstraction` or callable).
        task: the task the atoms must belong to; when given, unknown atoms are errors.
        plan: the plan the potential was built from, kept for inspection (``None`` when there is none).
        zero_terminal: Φ(s') = 0 on termination (default; see above).
        ignore_unknown_atoms: drop atoms the task does not know, with one warning, instead of raising.
        check_atoms: ``False`` lets a plan potential run without ``task=`` (nothing checks the
            atoms, so a misspelt one silently leaves the plan); not allowed with ``task=``.

    Attributes:
        potential, gamma, abstraction, zero_terminal, check_atoms: as given.
        task: the task (``None`` when none was given).
        plan: the plan (``None`` when none was given).
        start_matched: whether the last reset's abstract state was the potential's start
            state (``None`` before a reset, or when the potential expects no start).

    Raises:
        ConfigurationError: a bad argument, or a plan potential without ``task=`` (see above).
        AbstractionError: the abstraction declares predicates the task does not define, or only static
            ones; at a step, it reports an unknown atom or something that is not an iterable of atoms.
    """

    def __init__(
        self,
        env: gym.Env,
        potential: Potential,
        gamma: float,
        *,
        abstraction: Abstraction | AbstractionFn,
        task: Task | None = None,
        plan: Plan | None = None,
        zero_terminal: bool = True,
        ignore_unknown_atoms: bool = False,
        check_atoms: bool = True,
    ) -> None:
        if not isinstance(potential, Potential):
            raise ConfigurationError(
                f"potential must be a planshape Potential (see planshape.potentials), got {potential!r}; "
                "shape_env() builds one from a name"
            )
        gamma = check_gamma(gamma)
        gym.utils.RecordConstructorArgs.__init__(
            self,
            potential=potential,
            gamma=gamma,
            abstraction=abstraction,
            task=task,
            plan=plan,
            zero_terminal=zero_terminal,
            ignore_unknown_atoms=ignore_unknown_atoms,
            check_atoms=check_atoms,
        )
        if plan is not None and not isinstance(plan, Plan):
            raise ConfigurationError(f"plan must be a planshape Plan (from planshape.solve) or None, got {plan!r}")
        if task is not None and not isinstance(task, Task):
            raise ConfigurationError(f"task must be a planshape Task (from planshape.load_task) or None, got {task!r}")
        if not isinstance(check_atoms, bool):
            raise ConfigurationError(f"check_atoms must be True or False, got {check_atoms!r}")
        if task is not None and not check_atoms:
            raise ConfigurationError(
                "check_atoms=False is for running without a task, but task= was given; drop one of them"
            )
        if check_atoms and task is None and (potential.follows_plan or potential.start_state() is not None):
            raise ConfigurationError(
                f"potential {potential!r} follows a plan, and a state that differs from a plan state by one "
                "misspelt atom is silently off the plan (Φ ≡ 0); pass task= (the planshape Task the plan was made "
                "for; shape_env passes it) so that the abstraction's atoms are checked against it, or "
                "check_atoms=False to run unchecked (a potential made from hand-written states)"
            )
        gym.Wrapper.__init__(self, env)
        self.potential = potential
        self.task = task
        self.plan = plan
        self.gamma = gamma
        self.check_atoms = check_atoms
        self.abstraction = as_abstraction(abstraction)
        predicates = self.abstraction.predicates
        if predicates is None and task is not None:
            predicates = task.fluent_predicates
        self._validate = AtomValidator(task, predicates, ignore_unknown=ignore_unknown_atoms)
        self.zero_terminal = bool(zero_terminal)
        self.start_matched: bool | None = None
        # Φ of the current state; None before the first reset and after an episode ended, so
        # that step() refuses to shape from a stale (or made-up 0) Φ with one attribute test.
        self._phi: float | None = None
        # Reward types known to be real numbers (numpy scalar types join at their first step).
        self._real_rewards: set[type] = {float, int}
        self._warned_nonfinite = False
        self._warned_start = False
        self._start_seen: dict[tuple[frozenset[str], frozenset[str]], bool] = {}
        # The fast path of each step: the function itself, the env it reads (copied along with
        # the wrapper by copy.deepcopy, so a copy reads its own env), and the canonical atoms of
        # each distinct report.
        self._fn = self.abstraction.fn
        self._takes_env = self.abstraction.takes_env
        self._abs_env = env.unwrapped
        self._atoms = CanonicalCache(
            then=self._validate, max_size=_MEMO_SIZE, source=f"abstraction {self.abstraction.name}"
        )
        # The cache's own memories (cleared in place, never replaced), looked up directly in step().
        self._memo, self._memo_items = self._atoms._memo, self._atoms._memo_items
        #: the knowledge revision (a :class:`~planshape.wrappers.revising.KnowledgeReviser`), or ``None``
        #: when it is off; ``shape_env(..., revise=...)`` sets it.
        self.revision: Any = None

    @property
    def revisions(self) -> tuple:
        """The :class:`~planshape.planning.revision.RevisionEvent` s of this env, oldest first (``()`` when off)."""
        return () if self.revision is None else tuple(self.revision.events)

    def _revision_on(self, what: str) -> Any:
        if self.revision is None:
            raise ConfigurationError(f"{what} needs knowledge revision: shape the env with shape_env(..., revise=True)")
        return self.revision

    def revision_log(self, path: str | Path) -> Path:
        """Write the revision events as JSON lines to ``path`` (atomically); the path is returned.

        Each line is one event as ``info["planshape"]["revision"]`` reports it (see
        :func:`~planshape.wrappers.revising.event_record`).

        Raises:
            ConfigurationError: revision is off, or no path is given.
        """
        return self._revision_on("revision_log()").write_log(path)

    def write_revised_problem(self, path: str | Path) -> Path:
        """Write the current (revised) knowledge's problem as PDDL to ``path`` (atomically); the path is returned.

        ``load_task(domain, path)`` reads it back. Raises ConfigurationError when revision is off.
        """
        return self._revision_on("write_revised_problem()").write_problem(path)

    @property
    def abstract_predicates(self) -> frozenset[str] | None:
        """The predicates atoms are checked on: the abstraction's, else the task's fluent ones (``None``: any)."""
        return self._validate.predicates

    def _enter(self, observation: Any, info: dict) -> tuple[float, frozenset[str]]:
        if self._takes_env:
            z = self._atoms(self._fn(observation, info, self._abs_env))
        else:
            z = self._atoms(self._fn(observation, info))
        return float(self.potential(z)), z

    def _collision(self, info: dict) -> ConfigurationError:
        return ConfigurationError(
            f"the env's info already has a {INFO_KEY!r} key ({str(info[INFO_KEY])[:80]}), where ShapeReward puts "
            "its facts: is the env shaped twice? Combine the potentials in one ShapeReward instead "
            "(potential={'plan': 1.0, 'goal-count': 0.5} in shape_env, or a WeightedSum)"
        )

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        """Reset the env and start a new episode of the potential (Fig. 1's ``last`` = 0)."""
        self._phi = None  # a reset that fails half-way leaves the wrapper needing another
        revision = self.revision
        if revision is not None:  # may switch self.potential to a revised plan's
            revision.boundary(self)
        observation, info = self.env.reset(seed=seed, options=options)
        self.potential.begin_episode(observation, info)
        self.potential.reset()
        phi, z = self._enter(observation, info)
        self._check_start(z)
        if INFO_KEY in info:
            raise self._collision(info)
        info = dict(info)
        info[INFO_KEY] = dict(self.potential.info(), potential=phi, abstract_state=z)
        if revision is not None:
            revision.start(z)
            # Absent until the first event: vector envs merge info keys across envs by type, so a
            # None in one env and a dict in another would not merge (gymnasium's _add_info).
            if revision.latest is not None:
                info[INFO_KEY]["revision"] = revision.record
        self._phi = phi
        return observation, info

    def _reset_needed(self) -> ResetNeededError:
        return ResetNeededError(
            f"ShapeReward.step() on {self.env} needs an episode in progress: call reset() first (before the "
            "first step, and after each step that returned terminated or truncated); Φ of the current state "
            "is unknown, so the shaping would be wrong"
        )

    def _env_reward(self, reward: Any) -> float:
        """The env's reward as a float, when it is a real number (a numpy scalar or 0-d array included)."""
        if isinstance(reward, numbers.Real):
            self._real_rewards.add(type(reward))
            return float(reward)
        # An ndarray is not remembered: only a 0-d one of a real dtype is a reward.
        if isinstance(reward, np.ndarray) and reward.ndim == 0 and reward.dtype.kind in "biuf":
            return float(reward)
        raise EnvRewardError(
            f"env {self.env} returned reward {reward!r:.80} ({type(reward).__name__}) from step(), which is not a "
            "real number; ShapeReward adds the shaping to a scalar reward (for a vector of rewards, shape each "
            "env of a vector env, or reduce the reward to a number in a wrapper inside ShapeReward)"
        )

    def _warn_nonfinite(self, reward: float) -> None:
        self._warned_nonfinite = True
        warnings.warn(
            f"env {self.env} returned a reward of {reward}; the shaped reward is {reward} too, which a learner "
            "cannot use. Check the env's reward. This warning is shown once per wrapper",
            UserWarning,
            stacklevel=3,
        )

    def _check_start(self, z: frozenset[str]) -> None:
        start = self.potential.start_state()
        if start is None:
            self.start_matched = None
            return
        key = (start, z)
        matched = self._start_seen.get(key)
        if matched is None:
            matched = self._start_seen[key] = start_mismatch(self.potential, z, self.abstract_predicates) is None
            if len(self._start_seen) >= _MEMO_SIZE:
                self._start_seen.clear()
        self.start_matched = matched
        if matched or self._warned_start:
            return
        diff = start_mismatch(self.potential, z, self.abstract_predicates)
        assert diff is not None
        self._warned_start = True
        expected, observed = diff
        init = sorted(self.task.init_abstract) if self.task is not None else "its :init"
        step = self.potential.info().get("plan_step", -1)
        # A later plan state at reset (a MiniGrid agent spawned facing the key) is on the plan, only not at its start.
        where = f"the episode starts at plan step {step}" if step is not None and step > 0 else "Φ starts off the plan"
        warnings.warn(
            f"the abstract state at reset, {sorted(observed)}, is not the plan's start state {sorted(expected)} "
            f"(missing {sorted(expected - observed)}, unexpected {sorted(observed - expected)}), so {where}. "
            f"Check that the abstraction's atoms match the problem's :init ({init}): the same predicates, "
            "objects and spelling. This warning is shown once per wrapper",
            UserWarning,
            stacklevel=3,
        )

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict]:
        """Step the env and add F = γΦ(s') − Φ(s) to its reward.

        Raises:
            ResetNeededError: before the first ``reset()``, or after a step that returned
                ``terminated`` or ``truncated`` (Φ of the current state is then unknown).
            EnvRewardError: the env's reward is not a real number.
        """
        phi = self._phi
        if phi is None:
            raise self._reset_needed()
        observation, reward, terminated, truncated, info = self.env.step(action)
        # _enter, inlined, with the cache's lookup first: this is the per-step cost every learner pays.
        raw = self._fn(observation, info, self._abs_env) if self._takes_env else self._fn(observation, info)
        try:
            z = self._memo_items[tuple(raw)] if type(raw) is list else self._memo[raw]
        except (KeyError, TypeError):  # not seen yet, or not hashable: the cache's full path
            z = self._atoms(raw)
        env_reward = float(reward) if type(reward) in self._real_rewards else self._env_reward(reward)
        if env_reward - env_reward and not self._warned_nonfinite:  # x − x is 0.0 (falsy) unless x is nan or ±inf
            self._warn_nonfinite(env_reward)
        revision = self.revision
        if revision is not None:  # records (z, z'); with switch="step" it may switch self.potential here, so
            # that F = γΦ_new(s') − Φ_old(s) (dynamic shaping, Devlin & Kudenko 2012); the env reward and
            # terminated are goal revision's evidence.
            revision.observe(self, z, env_reward, bool(terminated))
        potential = self.potential
        phi_next = float(potential(z))
        target = 0.0 if (terminated and self.zero_terminal) else phi_next
        shaping = self.gamma * target - phi
        self._phi = None if (terminated or truncated) else phi_next
        if INFO_KEY in info:
            raise self._collision(info)
        # A copy: a potential may keep the dict it returns, and earlier infos must stay as they were.
        facts = potential.info().copy()
        facts["env_reward"] = env_reward
        facts["shaping"] = shaping
        facts["potential"] = phi_next
        facts["abstract_state"] = z
        if revision is not None and revision.latest is not None:
            facts["revision"] = revision.record
        info = info.copy()
        info[INFO_KEY] = facts
        return observation, env_reward + shaping, terminated, truncated, info


def find_shape_reward(env: Any) -> ShapeReward | None:
    """The outermost :class:`ShapeReward` in ``env``'s wrapper chain (``env`` itself included), or ``None``."""
    seen: set[int] = set()
    while env is not None and id(env) not in seen:
        if isinstance(env, ShapeReward):
            return env
        seen.add(id(env))
        env = getattr(env, "env", None)
    return None
