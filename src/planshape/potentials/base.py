"""The potential interface: Φ over abstract states, composable by weighted sums.

A potential is called with the abstract state z (a frozenset of canonical atoms) each
time the agent enters a state, in order, so that potentials with memory (Fig. 1 of the
paper) can keep it. ``begin_episode(observation, info)`` hands the episode's first low-level
observation to potentials that depend on the episode (one plan per problem); ``reset()`` marks
the start of an episode; ``reset_memory()`` forgets what is kept across episodes;
``start_state()`` is the abstract state the episode should start in (a plan's z0), which
:class:`~planshape.wrappers.ShapeReward` compares with the state it observes at reset.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping
from numbers import Real
from typing import Any

from planshape.atoms import restrict
from planshape.errors import ConfigurationError

_VIEW_CACHE_SIZE = 100_000


class Potential(ABC):
    """Base class of potentials.

    Attributes:
        predicates: the predicates the potential reads (``None``: all it is given).
        is_static: ``True`` when Φ(z) depends on z alone (no memory); the guarantees of
            Ng, Harada & Russell (1999) hold for static potentials.
        follows_plan: ``True`` when Φ is read off a plan's abstract trajectory. Observed
            states must then equal plan states atom for atom, so an atom the task does not
            know silently leaves the plan (Φ ≡ 0); :class:`~planshape.wrappers.ShapeReward`
            therefore asks for the task to check atoms against.
        name: a short label.
    """

    predicates: frozenset[str] | None = None
    is_static: bool = True
    follows_plan: bool = False
    name: str = "potential"

    def start_state(self) -> frozenset[str] | None:
        """The abstract state an episode should start in (a plan's z0), on this potential's predicates.

        ``None`` (the default) when the potential expects no particular start. Potentials that
        follow the episode answer for the episode chosen by the last :meth:`begin_episode`.
        """
        return None

    def begin_episode(self, observation: Any, info: Mapping[str, Any]) -> None:  # noqa: B027
        """See the episode's first observation and info, before ``reset()`` and Φ(z0).

        :class:`~planshape.wrappers.ShapeReward` calls it at every reset. Potentials that
        follow the episode (a plan per problem) choose their plan here; others ignore it.
        """

    def reset(self) -> None:  # noqa: B027 - a no-op is the right default for potentials without memory
        """Start a new episode (potentials without memory ignore it)."""

    def reset_memory(self) -> None:  # noqa: B027
        """Forget what is kept across episodes (potentials without memory ignore it)."""

    @abstractmethod
    def __call__(self, z: frozenset[str]) -> float:
        """Φ of the abstract state ``z`` the agent has just entered."""

    def view(self, z: frozenset[str]) -> frozenset[str]:
        """``z`` restricted to the predicates this potential reads.

        Views are remembered per state (the abstraction reports the same few states again and
        again); the memory follows ``predicates`` when it is replaced.
        """
        preds = self.predicates
        if preds is None:
            return z if type(z) is frozenset else frozenset(z)
        if type(z) is not frozenset:
            return restrict(z, preds)
        cache = self.__dict__.get("_view_cache")
        if cache is None or cache[0] is not preds:
            cache = self._view_cache = (preds, {})
        memo = cache[1]
        v = memo.get(z)
        if v is None:
            v = restrict(z, preds)
            if len(memo) >= _VIEW_CACHE_SIZE:  # a bound on memory for abstractions that never repeat
                memo.clear()
            memo[z] = v
        return v

    def info(self) -> dict:
        """Extra per-step facts for the wrapper's ``info`` (e.g. the plan step).

        :class:`~planshape.wrappers.ShapeReward` copies the dict into ``info["planshape"]``, so a
        potential may return the same dict every time.
        """
        return {}

    def __add__(self, other: Potential) -> WeightedSum:
        return WeightedSum([(1.0, self)]) + other

    def __radd__(self, other: object) -> Potential:
        if other == 0:  # sum([...]) starts from 0
            return self
        return NotImplemented

    def __mul__(self, weight: float) -> WeightedSum:
        if not isinstance(weight, Real):
            return NotImplemented
        return WeightedSum([(float(weight), self)])

    __rmul__ = __mul__


class WeightedSum(Potential):
    """Φ(z) = Σ wᵢ Φᵢ(z): every term is called at every step, so each keeps its own memory."""

    name = "weighted-sum"

    def __init__(self, terms: Iterable[tuple[float, Potential]]) -> None:
        self.terms: list[tuple[float, Potential]] = []
        for w, p in terms:
            if not isinstance(p, Potential):
                raise ConfigurationError(f"a weighted sum takes (weight, Potential) pairs, got {p!r}")
            if isinstance(p, WeightedSum):
                self.terms.extend((w * w2, p2) for w2, p2 in p.terms)
            else:
                self.terms.append((float(w), p))
        if not self.terms:
            raise ConfigurationError("a weighted sum needs at least one term")
        preds = [p.predicates for _, p in self.terms]
        self.predicates = None if any(x is None for x in preds) else frozenset().union(*preds)
        self.is_static = all(p.is_static for _, p in self.terms)
        self.follows_plan = any(p.follows_plan for _, p in self.terms)

    def start_state(self) -> frozenset[str] | None:
        """The first start state a term expects (``None`` when none does)."""
        for _, p in self.terms:
            z = p.start_state()
            if z is not None:
                return z
        return None

    def __add__(self, other: Potential) -> WeightedSum:
        if not isinstance(other, Potential):
            return NotImplemented
        return WeightedSum([*self.terms, (1.0, other)])

    def begin_episode(self, observation: Any, info: Mapping[str, Any]) -> None:
        """Hand the episode's start to every term."""
        for _, p in self.terms:
            p.begin_episode(observation, info)

    def reset(self) -> None:
        """Reset every term."""
        for _, p in self.terms:
            p.reset()

    def reset_memory(self) -> None:
        """Reset every term's memory."""
        for _, p in self.terms:
            p.reset_memory()

    def __call__(self, z: frozenset[str]) -> float:
        """Σ wᵢ Φᵢ(z)."""
        return float(sum(w * p(z) for w, p in self.terms))

    def info(self) -> dict:
        """The union of the terms' info."""
        out: dict = {}
        for _, p in self.terms:
            out.update(p.info())
        return out

    def __repr__(self) -> str:
        return " + ".join(f"{w:g}*{p!r}" for w, p in self.terms)


class ConstantPotential(Potential):
    """Φ(z) = c for every z: a level with no information (static, reads no predicate).

    Its shaping term is F = γc − c = −(1 − γ)c on every non-terminal step: the level matters
    only through that constant and through the Q values it is compared with (see
    :class:`OffsetPotential`).
    """

    name = "constant"

    def __init__(self, value: float) -> None:
        if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(float(value)):
            raise ConfigurationError(f"a constant potential needs a finite number, got {value!r}")
        self.value = float(value)
        self.predicates = frozenset()

    def __call__(self, z: frozenset[str]) -> float:
        """The constant."""
        return self.value

    def __repr__(self) -> str:
        return f"ConstantPotential({self.value:g})"


class OffsetPotential(WeightedSum):
    """Φ'(z) = Φ(z) + c: a potential moved up (or down) by a constant level c.

    A weighted sum of the base potential (weight 1) and a :class:`ConstantPotential`, so the
    base keeps its own memory (Fig. 1's ``last`` and ``Max``) and composed potentials are
    moved once, not term by term. On a non-terminal step F changes by −(1 − γ)c; on a step into
    a terminal state with Φ(terminal) taken as 0 (``zero_terminal``) it changes by −c. The
    policy-invariance guarantees do not change, but with Q initialised to 0 a higher level is
    like a higher initial Q (Wiewiora 2003), which changes what the learner explores.

    Attributes:
        base: the potential moved.
        offset: c, in reward units (added after the base's scale).
    """

    name = "offset"

    def __init__(self, base: Potential, offset: float) -> None:
        if not isinstance(base, Potential):
            raise ConfigurationError(f"an offset potential moves a Potential, got {base!r}")
        constant = ConstantPotential(offset)
        super().__init__([(1.0, base), (1.0, constant)])
        self.base = base
        self.offset = constant.value

    def __repr__(self) -> str:
        return f"{self.base!r} + {self.offset:g}"
