"""Reading PDDL with unified-planning (default) or tarski into one :class:`LiftedTask`.

The reader decides what is valid PDDL. When it rejects a file, planshape's own checks
(:mod:`planshape.planning.names`) look for the cause, so that malformed files and undefined
names are reported with file, line, column and "did you mean" whichever reader was chosen;
otherwise the reader's reason is given, naming the reader, at the position it gave or the
best guess :func:`~planshape.planning.names.locate` makes. Every :class:`~planshape.errors.PDDLError`
raised here names a file and a line.

Beyond STRIPS, unified-planning's own compilers (quantifier, conditional-effect and
disjunction removers) reduce a task to conjunctions of atoms, negated atoms and
(in)equalities before planshape grounds it; what planshape does not handle is refused at
its line (see ``docs/pddl-features.md``).
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import shutil
import tempfile
import warnings
import weakref
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planshape.atoms import AtomLike, canonical_set, make_atom, parse_atom
from planshape.errors import ConfigurationError, PDDLError, UnsupportedPDDLError
from planshape.planning.names import Feature, check_files, compile_either, declared_name, find_features, locate
from planshape.planning.sexpr import nesting_error
from planshape.planning.task import ActionSchema, AtomTemplate, CostSpec, LiftedTask, Task, ground

READERS = ("up", "tarski")
_POSITION = re.compile(r"line:?\s*(\d+),?\s*col(?:umn)?:?\s*(\d+)", re.IGNORECASE)
_TARSKI_POSITION = re.compile(r"line (\d+):(\d+)")


def load_task(
    domain: str | Path | Task,
    problem: str | Path | ProblemSpec | Mapping[str, Any] | None = None,
    *,
    reader: str = "up",
) -> Task:
    """Read a PDDL domain and problem into a ground :class:`~planshape.planning.task.Task`.

    Each of ``domain`` and ``problem`` is a file or the PDDL text itself: a string is taken as
    text when it opens with ``(`` (after blank lines and ``;`` comments) or contains
    ``(define``, and as a path otherwise. Errors in text name the pseudo files
    ``<domain text>`` and ``<problem text>`` with line and column. ``problem`` may also be a
    :class:`ProblemSpec` (objects, initial atoms and goal), written out as PDDL for the domain.

    Text and specs are written to a private temporary folder (never the current folder) that
    the planner backends read; it is removed when the returned task is garbage-collected.

    Args:
        domain: the domain file or text (a relative path that does not exist here is also
            looked up among the files shipped with planshape, e.g. ``pddl/flags/domain.pddl``);
            or a :class:`Task`, returned as it is (then ``problem`` must be ``None``).
        problem: the problem file or text (looked up the same way), or a :class:`ProblemSpec`
            (or a dict with its fields).
        reader: ``"up"`` (unified-planning, the default) or ``"tarski"``. Both give the
            same ground task on the STRIPS fragment planshape supports.

    Raises:
        PDDLError: a file the chosen reader rejects, with file, line and (where known)
            column: the cause planshape's checks find (an undefined name, with the closest
            known one), or the reader's reason (naming the reader and whether the other
            one accepts the file).
        UnsupportedPDDLError: a feature planshape does not handle (with the chosen reader),
            named with its line: see ``docs/pddl-features.md``.
        ConfigurationError: an argument of another kind (a Plan, a number, ...), or a Task
            given together with a problem.
    """
    if reader not in READERS:
        raise ConfigurationError(f"reader must be one of {READERS}, got {reader!r}")
    if isinstance(domain, Task):
        if problem is not None:
            raise ConfigurationError(
                f"domain is already a loaded Task ({domain!r}); pass no problem with it, got {_preview(problem)}"
            )
        return domain
    if problem is None:
        raise ConfigurationError("load_task needs a problem (a file, PDDL text or a ProblemSpec) besides the domain")
    if isinstance(problem, Mapping):
        problem = ProblemSpec.from_dict(problem)
    staged = _Staging()
    try:
        domain_path = staged.without_either(staged.source(domain, "domain"))
        if isinstance(problem, ProblemSpec):
            problem = problem.to_pddl(_domain_name_at(domain_path, staged))
        problem_path = staged.source(problem, "problem")
        # No local holds the task: pyparsing's packrat cache keeps tracebacks whose frames link
        # back to this one, and a task held here would then never be collected (nor its files removed).
        return staged.attach(_load_paths(domain_path, problem_path, reader))
    except PDDLError as exc:
        staged.cleanup()
        raise staged.relabel(exc) from None
    except BaseException:
        staged.cleanup()
        raise


def domain_name(domain: str | Path) -> str:
    """The name a PDDL domain (a file or its text) declares, lower case.

    Raises:
        PDDLError: a malformed domain (with its position).
    """
    staged = _Staging()
    try:
        return _domain_name_at(staged.source(domain, "domain"), staged)
    except PDDLError as exc:
        raise staged.relabel(exc) from None
    finally:
        staged.cleanup()


def _domain_name_at(path: str, staged: _Staging) -> str:
    from planshape.planning.sexpr import parse_sexpr

    parse_sexpr(path)  # a malformed domain is reported with its position
    name = declared_name(path, "domain")
    if not name:
        from planshape.planning.names import check_domain

        check_domain(path)  # says what is wrong at which position
        raise PDDLError("expected (domain NAME) after define", path=path, line=1)
    return name


#: The largest PDDL file read, in MB, unless the environment variable ``PLANSHAPE_MAX_PDDL_MB`` says
#: otherwise. A 5 MB problem (95k objects) kept both readers busy for minutes (unified-planning's
#: object lookup grows with the square of the objects); the largest task of the IPC corpus we test
#: on is 9 kB, so 1 MB refuses only what would hang, and says how to raise the limit.
MAX_PDDL_MB = 1.0


def max_pddl_bytes() -> int:
    """The size limit of a PDDL file in bytes: ``PLANSHAPE_MAX_PDDL_MB`` (MB) or :data:`MAX_PDDL_MB`.

    Raises:
        ConfigurationError: the variable is set but is not a positive number.
    """
    raw = os.environ.get("PLANSHAPE_MAX_PDDL_MB")
    if raw is None or raw.strip() == "":
        return int(MAX_PDDL_MB * 1e6)
    try:
        mb = float(raw)
    except ValueError:
        mb = float("nan")
    if not (mb > 0 and mb != float("inf")):
        raise ConfigurationError(f"PLANSHAPE_MAX_PDDL_MB must be a positive number of MB, got {raw!r}")
    return int(mb * 1e6)


def _load_paths(domain: str, problem: str, reader: str) -> Task:
    limit = max_pddl_bytes()
    for path in (domain, problem):
        if not Path(path).is_file():
            raise PDDLError("file not found" + ("" if Path(path).suffix else " (PDDL files end in .pddl)"), path=path)
        size = Path(path).stat().st_size
        if size > limit:
            raise UnsupportedPDDLError(
                f"the file has {size / 1e6:.1f} MB, more than the limit of {limit / 1e6:g} MB; "
                "raise it with the environment variable PLANSHAPE_MAX_PDDL_MB (e.g. PLANSHAPE_MAX_PDDL_MB=500)",
                path=path,
            )
    for path in (domain, problem):
        deep = nesting_error(path)
        if deep is not None:
            raise deep
    _refuse_features(find_features(domain, problem), reader)
    try:
        if reader == "up":
            up_problem = _read_up(domain, problem)
        else:
            ta_problem = _read_tarski(domain, problem)
    except PDDLError as exc:
        advice = _advice(domain, problem)
        if advice is not None:
            raise advice from None
        raise _located(_with_other_reader(exc, reader, domain, problem), domain, problem) from None
    try:
        if reader == "up":
            up_problem = _simplify_up(up_problem, domain)
            lifted = _lift_up(up_problem, domain, problem, declared_name(domain, "domain"))
            return ground(lifted, reader="up", domain_path=domain, problem_path=problem, up_problem=up_problem)
        lifted = _lift_tarski(ta_problem, domain, problem)
        return ground(lifted, reader="tarski", domain_path=domain, problem_path=problem)
    except PDDLError as exc:
        raise _located(exc, domain, problem) from None
    except Exception as exc:  # a construct the translation did not foresee: say so, at a position
        raise _located(UnsupportedPDDLError(
            f"planshape cannot translate what {_LABEL[reader]} read: {type(exc).__name__}: {exc}", path=domain),
            domain, problem) from None


def _advice(domain: str, problem: str) -> PDDLError | None:
    """What planshape's own checks find wrong in files a reader rejected (``None``: nothing)."""
    try:
        check_files(domain, problem)
    except PDDLError as exc:
        return exc
    return None


def _located(exc: PDDLError, domain: str, problem: str) -> PDDLError:
    """The error with a file and line: its own, or the best guess from its message."""
    if exc.path is not None and exc.line is not None:
        return exc
    where = locate(exc.reason, domain, problem)
    if where is None:
        return type(exc)(exc.reason, path=exc.path or domain, line=1)
    path, line, column = where
    if exc.path is not None and exc.path != path:
        # The guess is in the other file; the error is about this one: point at its start.
        return type(exc)(exc.reason, path=exc.path, line=1, column=1)
    return type(exc)(exc.reason, path=path, line=line, column=column)


#: What planshape does with each construct outside STRIPS, per reader: ``None`` is supported,
#: otherwise the reason it is refused. Kept in step with docs/pddl-features.md.
_ONLY_UP = "unified-planning's reader compiles it away: use reader='up'"
_REFUSED: dict[str, dict[str, str | None]] = {
    "negative-precondition": {"up": None, "tarski": None},
    "disjunction@precondition": {"up": None, "tarski": _ONLY_UP},
    "existential@precondition": {"up": None, "tarski": _ONLY_UP},
    "universal@precondition": {"up": None, "tarski": _ONLY_UP},
    "universal@goal": {"up": None, "tarski": _ONLY_UP},
    "conditional-effect": {"up": None, "tarski": _ONLY_UP},
    "universal-effect": {"up": None, "tarski": _ONLY_UP},
}
_GOAL_SET = ("planshape's goal is a set of atoms that must hold (the potentials count and match them); "
             "rewrite the goal as a conjunction of atoms, e.g. with a predicate that an action makes true")
_ALWAYS_REFUSED = {
    "negative-goal": f"a negative goal (not (...)) is not supported: {_GOAL_SET}",
    "disjunction@goal": f"a disjunctive goal (or/imply) is not supported: {_GOAL_SET}",
    "existential@goal": f"an existential goal (exists ...) is not supported: {_GOAL_SET}",
    "derived": ("derived predicates (:derived ...) are not supported: neither reader reads them; "
                "replace the derived predicate by its definition in the preconditions"),
}
_FEATURE_NAMES = {
    "negative-precondition": "a negative precondition (not (...))",
    "disjunction": "a disjunctive condition (or/imply)",
    "existential": "an existential condition (exists ...)",
    "universal": "a universal condition (forall ...)",
    "conditional-effect": "a conditional effect (when ...)",
    "universal-effect": "a universal effect (forall ...)",
}


def _refuse_features(features: list[Feature], reader: str) -> None:
    for f in features:
        key = f.kind if f.kind in _REFUSED or f.kind in _ALWAYS_REFUSED else f"{f.kind}@{f.section}"
        if key in _ALWAYS_REFUSED:
            raise UnsupportedPDDLError(_ALWAYS_REFUSED[key], path=f.path, line=f.line, column=f.column)
        why = _REFUSED.get(key, {}).get(reader, "planshape does not handle it")
        if why is not None:
            what = _FEATURE_NAMES.get(f.kind, f.kind)
            raise UnsupportedPDDLError(f"{what} in the {f.section} is not supported with {_LABEL[reader]}: {why}",
                                       path=f.path, line=f.line, column=f.column)


# ----------------------------------------------------------------------------- text and problem specs

#: The pseudo file names errors in PDDL text are reported under.
TEXT_LABELS = {"domain": "<domain text>", "problem": "<problem text>"}
# A path is one line of modest length; longer strings or strings with a newline are never paths.
_MAX_PATH_CHARS = 1024
_LEADING_COMMENTS = re.compile(r"\A(?:\s|;[^\n]*(?:\n|\Z))*")


def is_pddl_text(value: object) -> bool:
    """Whether a string is PDDL text rather than a path.

    Text opens with ``(`` once leading blanks and ``;`` comments are skipped, or contains
    ``(define`` anywhere (any case). A :class:`~pathlib.Path` is never text.
    """
    if not isinstance(value, str):
        return False
    body = value[_LEADING_COMMENTS.match(value).end():]
    return body.startswith("(") or "(define" in value.lower()


def _preview(value: object, limit: int = 60) -> str:
    """A short, one-line rendering of a value for error messages (never a whole file)."""
    text = " ".join((value if isinstance(value, str) else repr(value)).split())
    short = text if len(text) <= limit else text[:limit] + "..."
    return repr(short) if isinstance(value, str) else short


class _Staging:
    """Turns PDDL text into files in a private temporary folder, and file names back into labels."""

    def __init__(self) -> None:
        self.folder: str | None = None
        self.labels: dict[str, str] = {}

    def source(self, value: object, role: str) -> str:
        """The path to read for ``value`` (a path, or text written to the temporary folder)."""
        from planshape.resources import resolve

        if isinstance(value, Path):
            return str(resolve(value))
        if not isinstance(value, str):
            extra = "; a Plan goes to shape_env(plan=...)" if type(value).__name__ == "Plan" else ""
            raise ConfigurationError(
                f"{role} must be a PDDL file path or PDDL text, got {type(value).__name__} {_preview(value)}{extra}"
            )
        if is_pddl_text(value):
            if self.folder is None:
                self.folder = tempfile.mkdtemp(prefix="planshape-pddl-")
            path = os.path.join(self.folder, f"{role}.pddl")
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(value)
            self.labels[path] = TEXT_LABELS[role]
            return path
        if "\n" in value or len(value) > _MAX_PATH_CHARS:
            raise PDDLError(
                f"{role} is neither a file path nor PDDL text (text opens with '(' or contains '(define'); "
                f"got {len(value)} characters starting {_preview(value)}",
                path=TEXT_LABELS[role],
            )
        return str(resolve(value))

    def without_either(self, path: str) -> str:
        """``path``, or a rewritten copy in the temporary folder when the domain uses ``(either ...)`` types.

        The copy keeps the lines of the original (see :func:`~planshape.planning.names.compile_either`),
        and errors in it name the original file.
        """
        try:
            if Path(path).stat().st_size > max_pddl_bytes():
                return path  # refused by the size guard
            text = Path(path).read_text(encoding="utf-8", errors="replace")
        except OSError:
            return path  # reported as not found by the reader step
        try:
            rewritten = compile_either(text, path)
        except PDDLError as exc:
            if "either" in exc.reason:
                raise
            return path  # not even an s-expression: the reader and the checks report it
        if rewritten is None:
            return path
        if self.folder is None:
            self.folder = tempfile.mkdtemp(prefix="planshape-pddl-")
        out = os.path.join(self.folder, "domain-either.pddl")
        with open(out, "w", encoding="utf-8") as fh:
            fh.write(rewritten)
        self.labels[out] = self.labels.get(path, path)
        return out

    def relabel(self, exc: PDDLError) -> PDDLError:
        """The same error, naming ``<domain text>``/``<problem text>`` instead of the temporary files."""
        if not self.labels:
            return exc
        reason = exc.reason
        for path, label in self.labels.items():
            reason = reason.replace(path, label)
        path = self.labels.get(str(exc.path), exc.path) if exc.path is not None else None
        return type(exc)(reason, path=path, line=exc.line, column=exc.column)

    def attach(self, task: Task) -> Task:
        """Keep the temporary files as long as ``task`` lives (planner backends read them); return it."""
        if self.folder is not None:
            weakref.finalize(task, shutil.rmtree, self.folder, ignore_errors=True)
        return task

    def cleanup(self) -> None:
        if self.folder is not None:
            shutil.rmtree(self.folder, ignore_errors=True)
            self.folder = None


@dataclass(frozen=True, init=False)
class ProblemSpec:
    """A PDDL problem given by its parts, for problems made in code (e.g. one per episode).

    Fields are normalised on construction: names lower case, atoms canonical (any spelling
    :mod:`planshape.atoms` accepts: ``"taxi-at(c00)"``, ``"(taxi-at c00)"``, ``("taxi-at", "c00")``),
    objects sorted. Two specs with the same objects, init and goal are equal and hash alike
    (the name is left out), so they can key a cache of plans.

    Args:
        objects: ``{name: type}``, or names (of type ``object``). Constants of the domain
            need not be repeated.
        init: the true atoms of the initial state, static ones included.
        goal: the goal atoms (a conjunction).
        name: the problem's name in the PDDL text.
    """

    objects: tuple[tuple[str, str], ...]
    init: frozenset[str]
    goal: frozenset[str]
    # Not "problem": tarski's grammar reserves it.
    name: str = field(default="spec-problem", compare=False)

    def __init__(
        self,
        objects: Mapping[str, str] | Iterable[str],
        init: Iterable[AtomLike],
        goal: Iterable[AtomLike],
        name: str = "spec-problem",
    ) -> None:
        if isinstance(objects, Mapping):
            pairs = [(str(k).lower(), str(v).lower()) for k, v in objects.items()]
        elif isinstance(objects, str) or not isinstance(objects, Iterable):
            raise ConfigurationError(f"objects must be a {{name: type}} dict or a list of names, got {objects!r}")
        else:
            pairs = [(str(o).lower(), "object") for o in objects]
        if isinstance(init, str) or isinstance(goal, str):
            raise ConfigurationError(
                f"init and goal must be collections of atoms, got init={_preview(init)}, goal={_preview(goal)}"
            )
        goal_set = canonical_set(goal)
        if not goal_set:
            raise ConfigurationError("a problem needs at least one goal atom, got an empty goal")
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_-]*", name):
            raise ConfigurationError(f"name must be a PDDL name (a letter, then letters, digits, - or _), got {name!r}")
        object.__setattr__(self, "objects", tuple(sorted(set(pairs))))
        object.__setattr__(self, "init", canonical_set(init))
        object.__setattr__(self, "goal", goal_set)
        object.__setattr__(self, "name", name.lower())

    _FIELDS = ("objects", "init", "goal", "name")

    @classmethod
    def from_dict(cls, spec: Mapping[str, Any]) -> ProblemSpec:
        """A spec from ``{"objects": ..., "init": ..., "goal": ..., "name": ...}`` (``name`` optional).

        Raises:
            ConfigurationError: a missing or unknown key.
        """
        unknown = sorted(set(spec) - set(cls._FIELDS))
        missing = [k for k in ("objects", "init", "goal") if k not in spec]
        if unknown or missing:
            raise ConfigurationError(
                f"a problem dict takes the keys objects, init, goal and optionally name; got keys {sorted(spec)}"
                + (f" (unknown: {unknown})" if unknown else "") + (f" (missing: {missing})" if missing else "")
            )
        return cls(**spec)

    def to_pddl(self, domain: str) -> str:
        """The problem as PDDL text for the domain named ``domain``."""

        def lisp(atom: str) -> str:
            pred, args = parse_atom(atom)
            return "(" + " ".join((pred, *args)) + ")"

        by_type: dict[str, list[str]] = {}
        for obj, typ in self.objects:
            by_type.setdefault(typ, []).append(obj)
        objects = " ".join(" ".join(names) + f" - {typ}" for typ, names in sorted(by_type.items()))
        init = "\n    ".join(lisp(a) for a in sorted(self.init))
        goal = " ".join(lisp(a) for a in sorted(self.goal))
        return (
            f"(define (problem {self.name})\n  (:domain {domain})\n  (:objects {objects})\n"
            f"  (:init\n    {init})\n  (:goal (and {goal})))\n"
        )


def _with_other_reader(exc: PDDLError, reader: str, domain: str, problem: str) -> PDDLError:
    """Say whether the other reader accepts the files, so the user knows which one to use."""
    other = "tarski" if reader == "up" else "up"
    try:
        if other == "up":
            _read_up(domain, problem)
        else:
            _read_tarski(domain, problem)
    except PDDLError as second:
        hint = f"; {_LABEL[other]} rejects it too: {second.args[0]}"
    else:
        hint = f"; {_LABEL[other]} accepts it: use reader={other!r}"
    err = PDDLError(exc.reason + hint, path=exc.path, line=exc.line, column=exc.column)
    return err


_LABEL = {"up": "unified-planning's reader", "tarski": "tarski's reader"}


def read_up_problem(domain: str, problem: str) -> Any:
    """The unified-planning problem of two files (for the UP planner backends), compiled.

    It is compiled as :func:`load_task` compiles it, so that its actions are those of the task's
    ground actions.
    """
    return _simplify_up(_read_up(str(domain), str(problem)), str(domain))


#: The unified-planning compilers planshape applies, in this order, when a task has the feature.
_UP_COMPILERS = (
    ("QuantifiersRemover", "QUANTIFIERS_REMOVING", ("EXISTENTIAL_CONDITIONS", "UNIVERSAL_CONDITIONS", "FORALL_EFFECTS"),
     "quantifiers (forall/exists)"),
    ("ConditionalEffectsRemover", "CONDITIONAL_EFFECTS_REMOVING", ("CONDITIONAL_EFFECTS",),
     "conditional effects (when)"),
    ("DisjunctiveConditionsRemover", "DISJUNCTIVE_CONDITIONS_REMOVING", ("DISJUNCTIVE_CONDITIONS",),
     "disjunctive conditions (or/imply)"),
)


def _simplify_up(up: Any, domain: str) -> Any:
    """The problem with quantifiers, conditional effects and disjunctions compiled away by UP.

    What remains are conjunctions of atoms, negated atoms and (in)equalities, which
    :func:`_lift_up` translates. The compilers split an action into one action per case (a
    disjunct, a combination of effect conditions), named ``move``, ``move_0``, ...; plans name
    those actions.
    """
    from unified_planning.engines import CompilationKind, compilers

    for cls_name, kind_name, features, what in _UP_COMPILERS:
        if not any(f in up.kind.features for f in features):
            continue
        compiler = getattr(compilers, cls_name)()
        if not compiler.supports(up.kind):
            extra = sorted(set(up.kind.features) - set(compiler.supported_kind().features))
            raise UnsupportedPDDLError(
                f"unified-planning's {cls_name} cannot compile away the {what} of this task, which also uses "
                f"{', '.join(extra)}; planshape grounds conjunctions of atoms only", path=domain)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            up = compiler.compile(up, getattr(CompilationKind, kind_name)).problem
    return up


# ----------------------------------------------------------------------------- unified-planning


def _read_up(domain: str, problem: str) -> Any:
    from unified_planning.io import PDDLReader

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return PDDLReader().parse_problem(domain, problem)
    except Exception as exc:  # UP raises pyparsing, SyntaxError, KeyError, UPException...
        message = str(exc).strip() or type(exc).__name__
        line = getattr(exc, "lineno", None)
        column = getattr(exc, "col", None)
        m = _POSITION.search(message)
        if line is None and m:
            line, column = int(m.group(1)), int(m.group(2))
        raise PDDLError(
            f"unified-planning's reader rejects this task: {message}",
            path=_guess_file(domain, problem),
            line=line,
            column=column,
        ) from None


def _guess_file(domain: str, problem: str) -> str:
    # UP does not say which file failed: parse the domain alone to tell.
    from unified_planning.io import PDDLReader

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            PDDLReader().parse_problem(domain)
    except Exception:
        return domain
    return problem


def _up_term(node: Any) -> str:
    if node.is_parameter_exp():
        return "?" + node.parameter().name.lower()
    if node.is_object_exp():
        return node.object().name.lower()
    if node.is_variable_exp():
        return "?" + node.variable().name.lower()
    raise UnsupportedPDDLError(f"unsupported term {node} (planshape handles objects and parameters)")


def _up_atom(node: Any) -> AtomTemplate:
    return node.fluent().name.lower(), tuple(_up_term(a) for a in node.args)


#: A pair of terms that are never equal: a condition that is false whatever the binding
#: (e.g. ``(= a b)`` of two objects) is kept as this equality, so that no grounding satisfies it.
NEVER_EQUAL = ("<false>", "<true>")


def _up_conditions(node: Any, pre: list, neg: list, distinct: list, equal: list, where: str) -> None:
    if node.is_and():
        for a in node.args:
            _up_conditions(a, pre, neg, distinct, equal, where)
    elif node.is_fluent_exp():
        pre.append(_up_atom(node))
    elif node.is_equals():
        equal.append(tuple(_up_term(a) for a in node.args))
    elif node.is_not() and node.arg(0).is_equals():
        distinct.append(tuple(_up_term(a) for a in node.arg(0).args))
    elif node.is_not() and node.arg(0).is_fluent_exp():
        neg.append(_up_atom(node.arg(0)))
    elif node.is_not() and node.arg(0).is_not():
        _up_conditions(node.arg(0).arg(0), pre, neg, distinct, equal, where)
    elif node.is_bool_constant():
        if not node.bool_constant_value():
            equal.append(NEVER_EQUAL)
    else:
        raise UnsupportedPDDLError(
            f"{where}: condition {node} is outside what planshape grounds "
            "(conjunctions of atoms, negated atoms, equalities and inequalities)"
        )


def _static_goal(atoms: list, neg: list, distinct: list, equal: list, where: str) -> frozenset[str]:
    """The goal atoms, with the (in)equalities of objects decided.

    A true one is left out; a false one is kept as the atom ``=(a,b)`` (which no state holds),
    so that the task has no plan.
    """
    if neg:
        pred, args = neg[0]
        raise UnsupportedPDDLError(f"{where}: the negative goal (not ({pred} {' '.join(args)})) is not supported; "
                                   f"{_GOAL_SET}")
    goal = {make_atom(p, args) for p, args in atoms}
    for pairs, holds_when_same in ((equal, True), (distinct, False)):
        for x, y in pairs:
            if x.startswith("?") or y.startswith("?"):
                raise UnsupportedPDDLError(f"{where}: (= {x} {y}) names a variable outside a quantifier")
            if (x == y) != holds_when_same:
                goal.add(make_atom("=", (x, y)) if (x, y) != NEVER_EQUAL else "=(false,true)")
    return frozenset(goal)


def _lift_up(up: Any, domain: str, problem: str, domain_name: str) -> LiftedTask:
    from unified_planning.model.metrics import MinimizeActionCosts

    types: dict[str, str | None] = {"object": None}
    for t in up.user_types:
        father = t.father.name.lower() if t.father is not None else "object"
        types[t.name.lower()] = father
    objects = {o.name.lower(): (o.type.name.lower() if o.type.is_user_type() else "object") for o in up.all_objects}
    predicates: dict[str, int] = {}
    for f in up.fluents:
        if f.type.is_bool_type():
            predicates[f.name.lower()] = f.arity
    costs: dict[str, Any] = {}
    uses_costs = False
    for metric in up.quality_metrics:
        if isinstance(metric, MinimizeActionCosts):
            uses_costs = True
            costs = {a.name: metric.get_action_cost(a) for a in up.actions}
        else:
            raise UnsupportedPDDLError(f"metric {metric} is not supported (only minimize total-cost)", path=problem)
    actions = []
    for a in up.actions:
        where = f"action {a.name}"
        if not hasattr(a, "preconditions"):
            raise UnsupportedPDDLError(f"{where}: only instantaneous actions are supported", path=domain)
        pre: list = []
        neg: list = []
        distinct: list = []
        equal: list = []
        for c in a.preconditions:
            _up_conditions(c, pre, neg, distinct, equal, where)
        add, delete = [], []
        for e in a.effects:
            if e.is_conditional() or e.is_forall():
                raise UnsupportedPDDLError(f"{where}: conditional and universal effects are not supported",
                                           path=domain)
            if not e.fluent.type.is_bool_type():
                continue  # numeric effects: total-cost is read from the metric
            value = e.value
            (add if value.is_true() else delete).append(_up_atom(e.fluent))
        cost = CostSpec()
        if uses_costs:
            expr = costs.get(a.name)
            cost = _up_cost(expr, where, domain)
        actions.append(
            ActionSchema(
                name=a.name.lower(),
                parameters=tuple(("?" + p.name.lower(), p.type.name.lower() if p.type.is_user_type() else "object")
                                 for p in a.parameters),
                pre=tuple(pre),
                add=tuple(add),
                delete=tuple(delete),
                cost=cost,
                distinct=tuple(distinct),
                equal=tuple(equal),
                pre_neg=tuple(neg),
            )
        )
    init: set[str] = set()
    numeric: dict[tuple[str, tuple[str, ...]], float] = {}
    for k, v in up.explicit_initial_values.items():
        if not k.is_fluent_exp():
            continue
        name = k.fluent().name.lower()
        args = tuple(_up_term(x) for x in k.args)
        if v.is_bool_constant():
            if v.bool_constant_value():
                init.add(make_atom(name, args))
        elif v.is_int_constant() or v.is_real_constant():
            numeric[(name, args)] = float(v.constant_value())
    goal: list = []
    goal_neg: list = []
    distinct = []
    equal = []
    for g in up.goals:
        _up_conditions(g, goal, goal_neg, distinct, equal, "goal")
    try:
        goal_atoms = _static_goal(goal, goal_neg, distinct, equal, "goal")
    except UnsupportedPDDLError as exc:
        raise UnsupportedPDDLError(exc.reason, path=problem) from None
    return LiftedTask(
        domain_name=domain_name,
        problem_name=up.name.lower(),
        type_parents=types,
        objects=objects,
        predicates=predicates,
        actions=actions,
        init=frozenset(init),
        goal=goal_atoms,
        numeric_init=numeric,
        uses_costs=uses_costs,
    )


def _up_cost(expr: Any, where: str, domain: str) -> CostSpec:
    if expr is None:
        return CostSpec(constant=0.0)
    if expr.is_int_constant() or expr.is_real_constant():
        return CostSpec(constant=float(expr.constant_value()))
    if expr.is_fluent_exp():
        return CostSpec(function=expr.fluent().name.lower(), terms=tuple(_up_term(a) for a in expr.args))
    raise UnsupportedPDDLError(f"{where}: cost {expr} must be a number or a static function", path=domain)


# ----------------------------------------------------------------------------- tarski


def _read_tarski(domain: str, problem: str) -> Any:
    from tarski.io import PDDLReader

    reader = PDDLReader(raise_on_error=True, strict_with_requirements=False)
    for path, parse in ((domain, reader.parse_domain), (problem, reader.parse_instance)):
        sink = io.StringIO()
        try:
            with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                parse(path)
        except Exception as exc:
            message = str(exc).strip() or type(exc).__name__
            m = _TARSKI_POSITION.search(message)
            line, column = (int(m.group(1)), int(m.group(2)) + 1) if m else (None, None)
            raise PDDLError(
                f"tarski's reader rejects this file: {message}", path=path, line=line, column=column
            ) from None
    return reader.problem


def _tarski_term(t: Any) -> str:
    from tarski.syntax import Constant, Variable

    if isinstance(t, Variable):
        return t.symbol.lower() if t.symbol.startswith("?") else "?" + t.symbol.lower()
    if isinstance(t, Constant):
        return str(t.name).lower()
    raise UnsupportedPDDLError(f"unsupported term {t}")


def _tarski_conditions(f: Any, pre: list, neg: list, distinct: list, equal: list, where: str) -> None:
    from tarski.syntax import Atom, CompoundFormula, Connective, Contradiction, Tautology

    if isinstance(f, Tautology):
        return
    if isinstance(f, Contradiction):
        equal.append(NEVER_EQUAL)
        return
    if isinstance(f, CompoundFormula) and f.connective == Connective.And:
        for sub in f.subformulas:
            _tarski_conditions(sub, pre, neg, distinct, equal, where)
        return
    if isinstance(f, Atom):
        name = f.predicate.name
        sym = getattr(name, "value", name)
        if sym == "=":
            equal.append(tuple(_tarski_term(t) for t in f.subterms))
        elif sym == "!=":
            distinct.append(tuple(_tarski_term(t) for t in f.subterms))
        else:
            pre.append((str(sym).lower(), tuple(_tarski_term(t) for t in f.subterms)))
        return
    if isinstance(f, CompoundFormula) and f.connective == Connective.Not:
        sub = f.subformulas[0]
        if isinstance(sub, Atom):
            sym = getattr(sub.predicate.name, "value", sub.predicate.name)
            terms = tuple(_tarski_term(t) for t in sub.subterms)
            if sym == "=":
                distinct.append(terms)
            elif sym == "!=":
                equal.append(terms)
            else:
                neg.append((str(sym).lower(), terms))
            return
    raise UnsupportedPDDLError(
        f"{where}: condition {f} is outside what planshape grounds with tarski's reader "
        "(conjunctions of atoms, negated atoms, equalities and inequalities); unified-planning's reader "
        "compiles quantifiers and disjunctions away: use reader='up'"
    )


def _lift_tarski(p: Any, domain: str, problem: str) -> LiftedTask:
    from tarski.fstrips import AddEffect, DelEffect
    from tarski.syntax import Atom

    if getattr(p, "plan_metric", None) is not None or "action-costs" in {str(r).lstrip(":") for r in
                                                                       getattr(p, "requirements", ())}:
        # tarski parses (increase (total-cost) ...) but leaves it out of the actions' effects.
        raise UnsupportedPDDLError(
            "tarski's reader rejects this task for planshape: it drops the action costs (:action-costs); "
            "use reader='up', which reads them",
            path=domain,
        )
    lang = p.language
    builtin = {"Real", "Integer", "Natural", "number"}
    types: dict[str, str | None] = {"object": None}
    for sort, parent in lang.immediate_parent.items():
        if sort.name in builtin or sort.name == "object":
            continue
        types[sort.name.lower()] = parent.name.lower() if parent is not None else "object"
    objects = {c.name.lower(): c.sort.name.lower() for c in lang.constants() if c.sort.name not in builtin}
    predicates = {
        str(x.name).lower(): x.arity for x in lang.predicates if not getattr(x, "builtin", False)
    }
    actions = []
    for a in p.actions.values():
        where = f"action {a.name}"
        pre: list = []
        neg: list = []
        distinct: list = []
        equal: list = []
        _tarski_conditions(a.precondition, pre, neg, distinct, equal, where)
        add, delete = [], []
        cost = CostSpec()
        for e in a.effects:
            if isinstance(e, AddEffect | DelEffect):
                if str(e.condition) not in ("T", "True", "⊤") and type(e.condition).__name__ != "Tautology":
                    raise UnsupportedPDDLError(f"{where}: conditional effects are not supported", path=domain)
                atom = (str(e.atom.predicate.name).lower(), tuple(_tarski_term(t) for t in e.atom.subterms))
                (add if isinstance(e, AddEffect) else delete).append(atom)
            elif type(e).__name__ in ("IncreaseEffect", "FunctionalEffect"):
                continue
            else:
                raise UnsupportedPDDLError(f"{where}: effect {e} is not supported", path=domain)
        actions.append(
            ActionSchema(
                name=a.name.lower(),
                parameters=tuple((_tarski_term(v), v.sort.name.lower()) for v in a.parameters),
                pre=tuple(pre),
                add=tuple(add),
                delete=tuple(delete),
                cost=cost,
                distinct=tuple(distinct),
                equal=tuple(equal),
                pre_neg=tuple(neg),
            )
        )
    init = set()
    for atom in p.init.as_atoms():
        if isinstance(atom, Atom):
            init.add(make_atom(str(atom.predicate.name), (_tarski_term(t) for t in atom.subterms)))
    goal: list = []
    goal_neg: list = []
    distinct = []
    equal = []
    _tarski_conditions(p.goal, goal, goal_neg, distinct, equal, "goal")
    try:
        goal_atoms = _static_goal(goal, goal_neg, distinct, equal, "goal")
    except UnsupportedPDDLError as exc:
        raise UnsupportedPDDLError(exc.reason, path=problem) from None
    return LiftedTask(
        domain_name=str(p.domain_name).lower(),
        problem_name=str(p.name).lower(),
        type_parents=types,
        objects=objects,
        predicates=predicates,
        actions=actions,
        init=frozenset(init),
        goal=goal_atoms,
    )
