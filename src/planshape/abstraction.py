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
        return canonical_set(self.raw(observation, info, env), source=f"abstraction {self.name}")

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


class InfoAtoms:
    """The function of :func:`from_info`: atoms read from ``info`` keys.

    A module-level class rather than a closure, so that an abstraction made by
    :func:`from_info` can be pickled (vector-env workers, ``multiprocessing``).

    Args:
        mapping: predicate (canonical, hyphens) -> the ``info`` key holding its argument(s).

    Attributes:
        mapping: as given.
        __name__: ``from_info(pred=key, ...)``, the abstraction's name.
    """

    def __init__(self, mapping: Mapping[str, str]) -> None:
        self.mapping = dict(mapping)
        self.__name__ = "from_info(" + ", ".join(f"{p}={k}" for p, k in self.mapping.items()) + ")"

    def __call__(self, observation: Any, info: Mapping[str, Any]) -> list[tuple]:
        """The atoms of this step: one per argument found under each predicate's ``info`` key.

        Raises:
            ConfigurationError: ``info`` lacks one of the keys.
        """
        atoms: list[tuple] = []
        for pred, key in self.mapping.items():
            if key not in info:
                raise ConfigurationError(f"abstraction {self.__name__}: info has no key {key!r} (keys: {sorted(info)})")
            value = info[key]
            values = [value] if isinstance(value, str) else list(value)
            for v in values:
                args = (v,) if isinstance(v, str) else tuple(v)
                atoms.append((pred, *args))
        return atoms

    def __eq__(self, other: object) -> bool:
        return isinstance(other, InfoAtoms) and other.mapping == self.mapping

    def __hash__(self) -> int:
        return hash(tuple(self.mapping.items()))

    def __repr__(self) -> str:
        return self.__name__


def from_info(**keys: str) -> Abstraction:
    """The common case: atoms read from ``info`` keys.

    Each keyword names a predicate (underscores stand for hyphens) and the ``info`` key
    whose value gives its argument, or an iterable of arguments (one atom each)::

        from_info(robot_in="area", taken="flags")
        # info = {"area": "roomB", "flags": ["flagE", "flagF"]}
        # -> {"robot-in(roomb)", "taken(flage)", "taken(flagf)"}

    A value that is a tuple of strings inside the iterable gives a multi-argument atom.
    The abstraction can be pickled (its function is an :class:`InfoAtoms`).

    Raises:
        ConfigurationError: no keyword given.
    """
    if not keys:
        raise ConfigurationError("from_info() needs at least one predicate=info_key pair")
    fn = InfoAtoms({pred.replace("_", "-").lower(): key for pred, key in keys.items()})
    return Abstraction(fn, predicates=fn.mapping.keys(), name=fn.__name__)


def abstraction_spec(obj: Any) -> str | dict | None:
    """A JSON form of an abstraction, or ``None`` when it has none.

    ``"module:name"`` for an abstraction (or a plain function) bound to a module-level name,
    ``{"from_info": {predicate: info_key, ...}}`` for one made by :func:`from_info`. Closures,
    lambdas and objects without a module-level name have no JSON form.
    """
    import sys

    fn = obj.fn if isinstance(obj, Abstraction) else obj
    if isinstance(fn, InfoAtoms):
        return {"from_info": dict(fn.mapping)}
    module = sys.modules.get(getattr(fn, "__module__", "") or "")
    if module is None:
        return None
    for name, value in vars(module).items():
        if value is obj and not name.startswith("__"):
            return f"{module.__name__}:{name}"
    return None


def abstraction_from_spec(spec: str | dict | Abstraction | AbstractionFn) -> Abstraction:
    """The abstraction of a JSON form made by :func:`abstraction_spec` (other values pass through).

    Raises:
        ConfigurationError: the form names nothing importable, or is not one of the two forms.
    """
    import importlib

    if isinstance(spec, dict):
        if set(spec) != {"from_info"} or not isinstance(spec["from_info"], dict):
            raise ConfigurationError(f"an abstraction given as a dict is {{'from_info': {{pred: key}}}}, got {spec!r}")
        return from_info(**spec["from_info"])
    if isinstance(spec, str):
        module_name, _, attr = spec.partition(":")
        try:
            value = getattr(importlib.import_module(module_name), attr) if attr else None
        except (ImportError, AttributeError):
            value = None
        if value is None:
            raise ConfigurationError(
                f"abstraction {spec!r} names nothing importable; give 'module:name', "
                "e.g. 'planshape.envs.flag_maze:flag_maze_abstraction'"
            )
        return as_abstraction(value)
    return as_abstraction(spec)


__all__ = [
    "Abstraction",
    "AbstractionFn",
    "InfoAtoms",
    "abstraction_from_spec",
    "abstraction_spec",
    "as_abstraction",
    "from_info",
    "parse_atom",
    "takes_env",
]
