"""``ShapeReward``: adds potential-based shaping F = γΦ(s') − Φ(s) to an environment's reward."""

from __future__ import annotations

import warnings
from typing import Any, SupportsFloat

import gymnasium as gym

from planshape.abstraction import Abstraction, AbstractionFn, as_abstraction
from planshape.atoms import parse_atom
from planshape.errors import AbstractionError, ConfigurationError
from planshape.planning.names import closest
from planshape.planning.plan import Plan
from planshape.planning.task import Task
from planshape.potentials.base import Potential


class AtomValidator:
    """Checks that the atoms an abstraction reports exist in the task.

    An atom is known when its predicate is one the abstraction declared, the task defines
    it with that arity, and each argument is an object of the task. Atoms already seen are
    remembered, so the check costs a set lookup per atom after the first few steps.
    """

    def __init__(self, task: Task | None, predicates: frozenset[str] | None, *, ignore_unknown: bool = False) -> None:
        self.task = task
        self.predicates = predicates
        self.ignore_unknown = ignore_unknown
        self._known: set[str] = set()
        self._unknown: set[str] = set()
        self._warned = False
        if task is not None and predicates is not None:
            missing = [p for p in sorted(predicates) if p not in task.predicates]
            if missing:
                raise AbstractionError(
                    f"the abstraction declares predicate(s) {missing} that task {task.name} does not define "
                    f"({closest(missing[0], task.predicates)})"
                )

    def __call__(self, z: frozenset[str]) -> frozenset[str]:
        """``z`` if every atom is known; else raise, or drop the unknown atoms when ignoring them."""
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


class ShapeReward(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Adds potential-based shaping F = γΦ(s') − Φ(s) to each reward (Ng, Harada & Russell 1999).

    A :class:`gymnasium.Wrapper` rather than a ``RewardWrapper``, because Φ needs the states.
    Each time the agent enters a state, the abstraction maps ``(observation, info)`` to the
    abstract state z and the potential is evaluated on it (in order, so that potentials with
    memory, like Fig. 1's ``Max`` table, see every state).

    Terminal states: when a step ``terminated``, Φ(s') is taken as 0 in F. A non-zero terminal
    potential would change which policies are optimal in episodic tasks (Grześ 2017, "Reward
    shaping in episodic reinforcement learning"): with Φ(terminal) = 0 the shaping terms of an
    episode sum to −Φ(s0), a constant. ``zero_terminal=False`` keeps the paper's raw behaviour
    for faithful replication. When a step is only ``truncated`` the state is not terminal and
    Φ(s') is the real potential. Fig. 1's bookkeeping is done for s' in both cases.

    ``gamma`` must be the learner's discount: the telescoping that leaves optimal policies
    unchanged, Σ γᵗ F_t = γᵀΦ(s_T) − Φ(s0), only holds for the γ the learner discounts with.

    ``info`` gains ``env_reward`` (the environment's own reward), ``shaping`` (F),
    ``potential`` (Φ(s'), before any terminal zeroing), ``abstract_state`` (z') and the
    potential's own facts (``plan_step`` for plan potentials: the step of z', ``None`` off the plan).

    Args:
        env: the environment.
        potential: a :class:`~planshape.potentials.Potential`.
        gamma: the learner's discount, in (0, 1].
        abstraction: maps ``(observation, info)`` to atoms (an :class:`Abstraction` or callable).
        task: the task the atoms must belong to; when given, unknown atoms are errors.
        plan: the plan the potential was built from, kept for inspection (``None`` when there is none).
        zero_terminal: Φ(s') = 0 on termination (default; see above).
        ignore_unknown_atoms: drop atoms the task does not know, with one warning, instead of raising.

    Attributes:
        potential, gamma, abstraction, zero_terminal: as given.
        task: the task (``None`` when none was given).
        plan: the plan (``None`` when none was given).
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
    ) -> None:
        if not isinstance(potential, Potential):
            raise ConfigurationError(
                f"potential must be a planshape Potential (see planshape.potentials), got {potential!r}; "
                "shape_env() builds one from a name"
            )
        if isinstance(gamma, bool) or not isinstance(gamma, int | float) or not 0.0 < gamma <= 1.0:
            raise ConfigurationError(f"gamma must be the learner's discount, a number in (0, 1], got {gamma!r}")
        gym.utils.RecordConstructorArgs.__init__(
            self,
            potential=potential,
            gamma=gamma,
            abstraction=abstraction,
            task=task,
            plan=plan,
            zero_terminal=zero_terminal,
            ignore_unknown_atoms=ignore_unknown_atoms,
        )
        if plan is not None and not isinstance(plan, Plan):
            raise ConfigurationError(f"plan must be a planshape Plan (from planshape.solve) or None, got {plan!r}")
        gym.Wrapper.__init__(self, env)
        self.potential = potential
        self.task = task
        self.plan = plan
        self.gamma = float(gamma)
        self.abstraction = as_abstraction(abstraction)
        predicates = self.abstraction.predicates
        if predicates is None and task is not None:
            predicates = task.fluent_predicates
        self._validate = AtomValidator(task, predicates, ignore_unknown=ignore_unknown_atoms)
        self.zero_terminal = bool(zero_terminal)
        self._phi = 0.0

    def _enter(self, observation: Any, info: dict) -> tuple[float, frozenset[str]]:
        z = self._validate(self.abstraction(observation, info))
        return float(self.potential(z)), z

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        """Reset the env and start a new episode of the potential (Fig. 1's ``last`` = 0)."""
        observation, info = self.env.reset(seed=seed, options=options)
        self.potential.begin_episode(observation, info)
        self.potential.reset()
        self._phi, z = self._enter(observation, info)
        info = dict(info)
        info.update(self.potential.info())
        info["potential"] = self._phi
        info["abstract_state"] = z
        return observation, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict]:
        """Step the env and add F = γΦ(s') − Φ(s) to its reward."""
        observation, reward, terminated, truncated, info = self.env.step(action)
        phi_next, z = self._enter(observation, info)
        target = 0.0 if (terminated and self.zero_terminal) else phi_next
        shaping = self.gamma * target - self._phi
        env_reward = float(reward)
        self._phi = phi_next
        info = dict(info)
        info.update(self.potential.info())
        info["env_reward"] = env_reward
        info["shaping"] = shaping
        info["potential"] = phi_next
        info["abstract_state"] = z
        return observation, env_reward + shaping, terminated, truncated, info
