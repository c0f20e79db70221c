"""Abstractions: the paper's f_abs, from a low-level step to the true atoms of an abstract state."""

from __future__ import annotations

import inspect
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from planshape.atoms import AtomLike, canonical_set, parse_atom
from planshape.errors import AbstractionError, ConfigurationError

#: ``fn(observation, info)`` or ``fn(observation, info, env)``, returning atoms.
AbstractionFn = (
    Callable[[Any, Mapping[str, Any]], Iterable[AtomLike]] | Callable[[Any, Mapping[str, Any], Any], Iterable[AtomLike]]
)


def takes_env(fn: Callable[..., Any]) -> bool:
    """Whether an abstraction function takes the env as a third positional parameter.

    ``fn(observation, info)`` does not; ``fn(observation, info, env)`` (the third parameter
    may have a default) does. A function with ``*args`` and fewer than three named positional
    parameters is called with two, as before env-aware abstractions existed.

    Raises:
        ConfigurationError: ``fn`` cannot be called with two or with three positional arguments.
    """
    try:
        params = list(inspect.signature(fn).parameters.values())
    except (TypeError, ValueError):  # builtins without a signature: the two-argument contract
        return False
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    required = [p for p in positional if p.default is p.empty]
    required_kw = [p for p in params if p.kind is p.KEYWORD_ONLY and p.default is p.empty]
    var_positional = any(p.kind is p.VAR_POSITIONAL for p in params)
    if required_kw or len(required) > 3 or (len(positional) < 2 and not var_positional):
        shown = getattr(fn, "__name__", repr(fn))
        raise ConfigurationError(
            f"an abstraction function is called as fn(observation, info) or fn(observation, info, env); "
            f"{shown}{inspect.signature(fn)} cannot be called either way"
        )
    return len(positional) >= 3


class Abstraction:
    """Maps ``(observation, info)`` of a low-level step, and possibly the env, to the true ground atoms.

    An abstraction declares the predicates it reports. Abstract states of a plan and
    observed states are compared on those predicates only, so an abstraction that reports
    ``robot-in`` and ``taken`` matches plan states that also hold ``flag-in``.

    The env: a function with a third parameter, ``fn(observation, info, env)``, is called with
    the env it is bound to. :class:`~planshape.wrappers.ShapeReward` passes its inner env's
    ``.unwrapped`` (for MiniGrid, the ``MiniGridEnv`` with ``carrying``, ``agent_pos`` and
    ``grid``), read afresh at every step, so ``copy.deepcopy`` of a shaped env and
    ``gym.make(shaped.spec)`` read their own env, which a closure over one env cannot do.

    Args:
        fn: ``fn(observation, info)`` or ``fn(observation, info, env)`` returning atoms as
            strings or tuples, any case.
        predicates: the predicates ``fn`` reports. ``None`` means "the fluent predicates of
            the task" and is resolved when the abstraction is bound to a task.
        name: a label used in messages and ``repr``.

    Attributes:
        fn, predicates, name: as given (predicates lower case).
        takes_env: whether ``fn`` takes the env (read from its signature).
    """

    def __init__(self, fn: AbstractionFn, predicates: Iterable[str] | None = None, name: str | None = None) -> None:
        if not callable(fn):
            raise ConfigurationError(
                f"an abstraction needs a callable fn(observation, info) or fn(observation, info, env), got {fn!r}"
            )
        if isinstance(predicates, str):
            predicates = [predicates]
        self.fn = fn
        self.takes_env = takes_env(fn)
        self.predicates: frozenset[str] | None = (
            None if predicates is None else frozenset(p.strip().lower() for p in predicates)
        )
        self.name = name or getattr(fn, "__name__", "abstraction")

    def raw(self, observation: Any, info: Mapping[str, Any], env: Any = None) -> Iterable[AtomLike]:
        """What ``fn`` returns for this step, not yet canonical (the wrapper's fast path caches the rest).

        Raises:
            AbstractionError: ``fn`` takes the env and ``env`` is ``None``.
        """
        if self.takes_env:
            if env is None:
                raise AbstractionError(
                    f"abstraction {self.name} reads the env (fn(observation, info, env)) but was called without one; "
                    "pass env= (ShapeReward passes its inner env's .unwrapped)"
                )
            return self.fn(observation, info, env)
        return self.fn(observation, info)

    def __call__(self, observation: Any, info: Mapping[str, Any], env: Any = None) -> frozenset[str]:
        """The canonical atoms true in the abstract state of this step.

        Args:
            observation: the step's observation.
            info: the step's info.
            env: the env the step happened in; needed when ``fn`` takes it, ignored otherwise.
        """
        return canonical_set(self.raw(observation, info, env))

    def __repr__(self) -> str:
        preds = "task fluents" if self.predicates is None else sorted(self.predicates)
        return f"Abstraction({self.name}, predicates={preds})"


def as_abstraction(obj: Abstraction | AbstractionFn) -> Abstraction:
    """Accept an :class:`Abstraction` or a plain callable (its predicates are then inferred)."""
    if isinstance(obj, Abstraction):
        return obj
    if callable(obj):
        preds = getattr(obj, "predicates", None)
        return Abstraction(obj, predicates=preds)
    raise ConfigurationError(
        "abstraction must be a planshape.Abstraction or a callable fn(observation, info) or "
        f"fn(observation, info, env) -> atoms, got {obj!r}"
    )


def from_info(**keys: str) -> Abstraction:
    """The common case: atoms read from ``info`` keys.

    Each keyword names a predicate (underscores stand for hyphens) and the ``info`` key
    whose value gives its argument, or an iterable of arguments (one atom each)::

        from_info(robot_in="area", taken="flags")
        # info = {"area": "roomB", "flags": ["flagE", "flagF"]}
        # -> {"robot-in(roomb)", "taken(flage)", "taken(flagf)"}

    A value that is a tuple of strings inside the iterable gives a multi-argument atom.
    """
    if not keys:
        raise ConfigurationError("from_info() needs at least one predicate=info_key pair")
    mapping = {pred.replace("_", "-").lower(): key for pred, key in keys.items()}

    def fn(observation: Any, info: Mapping[str, Any]) -> list[tuple]:
        atoms: list[tuple] = []
        for pred, key in mapping.items():
            if key not in info:
                raise ConfigurationError(f"abstraction from_info: info has no key {key!r} (keys: {sorted(info)})")
            value = info[key]
            values = [value] if isinstance(value, str) else list(value)
            for v in values:
                args = (v,) if isinstance(v, str) else tuple(v)
                atoms.append((pred, *args))
        return atoms

    fn.__name__ = "from_info(" + ", ".join(f"{p}={k}" for p, k in mapping.items()) + ")"
    return Abstraction(fn, predicates=mapping.keys())


__all__ = ["Abstraction", "AbstractionFn", "as_abstraction", "from_info", "parse_atom", "takes_env"]
