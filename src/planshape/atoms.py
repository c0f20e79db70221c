"""One spelling for ground atoms: lower case ``predicate(arg1,arg2)``.

Every user-facing function accepts atoms as strings in any case and spacing
(``"robot-in(roomB)"``, ``"(robot-in roomB)"``, ``"Robot-In( roomB )"``) or as tuples
(``("robot-in", "roomB")``); inside planshape an atom is always the canonical string.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable

from planshape.errors import AbstractionError, ConfigurationError

AtomLike = str | tuple

_FUNCTIONAL = re.compile(r"^\s*([^\s(),]+)\s*\(\s*(.*?)\s*\)\s*$")
_LISP = re.compile(r"^\s*\(\s*([^\s()]+)((?:\s+[^\s()]+)*)\s*\)\s*$")
_BARE = re.compile(r"^\s*([^\s(),]+)\s*$")


def make_atom(predicate: str, args: Iterable[str] = ()) -> str:
    """Build the canonical spelling of ``predicate(args...)``."""
    return f"{predicate.lower()}({','.join(a.lower() for a in args)})"


def parse_atom(atom: AtomLike) -> tuple[str, tuple[str, ...]]:
    """Split an atom, given in any accepted form, into lower-case predicate and arguments.

    Raises:
        ConfigurationError: when the value is not an atom in any accepted form.
    """
    if isinstance(atom, tuple | list):
        if not atom or not all(isinstance(x, str) for x in atom):
            raise ConfigurationError(f"an atom tuple must hold strings (predicate, args...), got {atom!r}")
        return atom[0].strip().lower(), tuple(a.strip().lower() for a in atom[1:])
    if not isinstance(atom, str):
        raise ConfigurationError(f"an atom must be a string or a tuple, got {type(atom).__name__}: {atom!r}")
    m = _FUNCTIONAL.match(atom)
    if m:
        args = tuple(a.strip().lower() for a in m.group(2).split(",")) if m.group(2).strip() else ()
        if any(not a for a in args):
            raise ConfigurationError(f"empty argument in atom {atom!r}")
        return m.group(1).lower(), args
    m = _LISP.match(atom)
    if m:
        return m.group(1).lower(), tuple(a.lower() for a in m.group(2).split())
    m = _BARE.match(atom)
    if m:
        return m.group(1).lower(), ()
    raise ConfigurationError(
        f"cannot read {atom!r} as an atom; write it as 'predicate(arg1,arg2)', "
        "'(predicate arg1 arg2)' or a tuple ('predicate', 'arg1', 'arg2')"
    )


def canonical(atom: AtomLike) -> str:
    """The canonical spelling of an atom given in any accepted form."""
    predicate, args = parse_atom(atom)
    return make_atom(predicate, args)


def not_atoms(atoms: object, source: str | None = None) -> ConfigurationError | AbstractionError:
    """The error for a value that is not an iterable of atoms (``None``, a number, ...).

    Args:
        atoms: the value received.
        source: what produced it, e.g. ``"abstraction flag_maze_abstraction"``; the error is then
            an :class:`~planshape.errors.AbstractionError` naming it, else a ``ConfigurationError``.
    """
    shown = f"{type(atoms).__name__}: {atoms!r:.80}"
    if source is None:
        return ConfigurationError(f"atoms must be an iterable of atoms (strings or tuples), got {shown}")
    return AbstractionError(
        f"{source} returned {shown}, not an iterable of atoms: return a list, set or frozenset of atoms "
        "such as ['robot-in(roomb)'] or [('robot-in', 'roomb')] (an empty list when no atom is true)"
    )


def canonical_set(atoms: Iterable[AtomLike], *, source: str | None = None) -> frozenset[str]:
    """Canonical spellings of several atoms, as a frozenset (a single string or tuple is one atom).

    Raises:
        ConfigurationError: an atom in no accepted form, or ``atoms`` not iterable (an
            :class:`~planshape.errors.AbstractionError` naming ``source`` when it is given).
    """
    if isinstance(atoms, str | tuple):
        atoms = [atoms]
    try:
        items = iter(atoms)
    except TypeError:
        raise not_atoms(atoms, source) from None
    return frozenset(canonical(a) for a in items)


class CanonicalCache:
    """:func:`canonical_set` with a memory: an abstraction reports the same few atom sets again and again.

    Reports of the immutable kinds (a ``frozenset``, a single string or tuple, which is one
    atom as for :func:`canonical_set`) are remembered as they are, lists and sets by their
    items; anything else (a generator, say) is read into a list and canonicalised every time,
    as are reports whose atoms cannot be hashed. ``then``, when given, is applied to the
    canonical set before it is remembered (the wrapper checks atoms against the task there),
    so a repeated report costs one dictionary lookup. The memory is cleared when it holds
    ``max_size`` reports, so an abstraction that never repeats itself costs time, not
    unbounded memory.

    Args:
        then: a function of the canonical set whose result is returned (and remembered).
        max_size: the most reports remembered.
        source: what reports the atoms, named in the error for a report that is not an
            iterable (``None``, a number): e.g. ``"abstraction flag_maze_abstraction"``.
    """

    def __init__(
        self,
        then: Callable[[frozenset[str]], frozenset[str]] | None = None,
        max_size: int = 100_000,
        *,
        source: str | None = None,
    ) -> None:
        self.then = then
        self.max_size = int(max_size)
        self.source = source
        # Separate memories, so that a list of atoms and a tuple (one atom) with the same items differ.
        # Both are cleared in place, never replaced: callers may keep references for a quicker lookup.
        self._memo: dict[object, frozenset[str]] = {}
        self._memo_items: dict[object, frozenset[str]] = {}

    def __call__(self, atoms: Iterable[AtomLike]) -> frozenset[str]:
        """The canonical spellings of ``atoms``, as :func:`canonical_set` gives them (then ``then``)."""
        t = type(atoms)
        if t is frozenset or t is str or t is tuple:
            memo, key = self._memo, atoms
        elif t is list:
            memo, key = self._memo_items, tuple(atoms)
        elif t is set:
            memo, key = self._memo_items, frozenset(atoms)
        else:
            try:
                items = iter(atoms)
            except TypeError:  # None or a number: say which abstraction, not "object is not iterable"
                raise not_atoms(atoms, self.source) from None
            return self._compute(list(items))  # read once: it may be a generator
        try:
            return memo[key]
        except KeyError:
            z = self._compute(atoms)
            if len(memo) >= self.max_size:
                memo.clear()
            memo[key] = z
            return z
        except TypeError:  # unhashable atoms (lists): no memory for them
            return self._compute(atoms)

    def _compute(self, atoms: Iterable[AtomLike]) -> frozenset[str]:
        z = canonical_set(atoms, source=self.source)
        return z if self.then is None else self.then(z)


def predicate_of(atom: str) -> str:
    """The predicate of a canonical atom."""
    return atom[: atom.index("(")]


def restrict(atoms: Iterable[str], predicates: frozenset[str] | None) -> frozenset[str]:
    """Keep only the canonical atoms whose predicate is in ``predicates`` (all when ``None``)."""
    if predicates is None:
        return frozenset(atoms)
    return frozenset(a for a in atoms if predicate_of(a) in predicates)
