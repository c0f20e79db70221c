"""Abstractions: the paper's f_abs, from a low-level step to the true atoms of an abstract state."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

from planshape.atoms import AtomLike, canonical_set, parse_atom
from planshape.errors import ConfigurationError

AbstractionFn = Callable[[Any, Mapping[str, Any]], Iterable[AtomLike]]


class Abstraction:
    """Maps ``(observation, info)`` of a low-level step to the set of true ground atoms.

    An abstraction declares the predicates it reports. Abstract states of a plan and
    observed states are compared on those predicates only, so an abstraction that reports
    ``robot-in`` and ``taken`` matches plan states that also hold ``flag-in``.

    Args:
        fn: ``fn(observation, info)`` returning atoms as strings or tuples, any case.
        predicates: the predicates ``fn`` reports. ``None`` means "the fluent predicates of
            the task" and is resolved when the abstraction is bound to a task.
        name: a label used in messages and ``repr``.
    """

    def __init__(self, fn: AbstractionFn, predicates: Iterable[str] | None = None, name: str | None = None) -> None:
        if not callable(fn):
            raise ConfigurationError(f"an abstraction needs a callable fn(observation, info), got {fn!r}")
        if isinstance(predicates, str):
            predicates = [predicates]
        self.fn = fn
        self.predicates: frozenset[str] | None = (
            None if predicates is None else frozenset(p.strip().lower() for p in predicates)
        )
        self.name = name or getattr(fn, "__name__", "abstraction")

    def __call__(self, observation: Any, info: Mapping[str, Any]) -> frozenset[str]:
        """The canonical atoms true in the abstract state of this step."""
        return canonical_set(self.fn(observation, info))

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
        f"abstraction must be a planshape.Abstraction or a callable fn(observation, info) -> atoms, got {obj!r}"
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


__all__ = ["Abstraction", "AbstractionFn", "as_abstraction", "from_info", "parse_atom"]
