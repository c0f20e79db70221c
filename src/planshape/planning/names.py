"""Name checks over PDDL files, and the positions of the PDDL features a file uses.

The checks are advisory: :func:`planshape.load_task` runs them when a reader rejects a file,
so that the error names file, line, column and the closest known name whichever reader was
used; they never reject a file a reader accepts. :func:`find_features` locates the constructs
outside STRIPS (negations, disjunctions, quantifiers, conditional effects, derived predicates)
so that one planshape refuses is refused at its line, and :func:`compile_either` rewrites
``(either ...)`` types into fresh supertypes for the readers, which do not accept them.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from dataclasses import dataclass, field

from planshape.errors import PDDLError, UnsupportedPDDLError
from planshape.planning.sexpr import SList, Token, parse_sexpr

_CONNECTIVES = {"and", "or", "not", "imply", "forall", "exists", "when", "="}
_ACTION_KEYS = {":parameters", ":precondition", ":effect"}
_NUMERIC = {"increase", "decrease", "assign", "scale-up", "scale-down", "<", ">", "<=", ">=", "+", "-", "*", "/"}


def closest(name: str, known: Iterable[str]) -> str:
    """A hint naming the closest known spelling of ``name``, or listing a few known names."""
    known = sorted(set(known))
    match = difflib.get_close_matches(name, known, n=1, cutoff=0.5)
    if match:
        return f"did you mean {match[0]!r}?"
    if not known:
        return "none is defined"
    shown = ", ".join(known[:8]) + (", ..." if len(known) > 8 else "")
    return f"known: {shown}"


@dataclass
class DomainNames:
    """What a domain file defines."""

    types: set[str] = field(default_factory=lambda: {"object"})
    predicates: dict[str, int] = field(default_factory=dict)
    functions: dict[str, int] = field(default_factory=dict)
    constants: set[str] = field(default_factory=set)
    name: str = ""


def _section(root: SList, key: str) -> list[SList]:
    return [x for x in root.items if isinstance(x, SList) and x.head() == key]


def _typed_names(items: list, path: str, types: set[str] | None, what: str) -> list[tuple[Token, str]]:
    """Read ``a b - t c - u`` lists; check each type when ``types`` is given."""
    out: list[tuple[Token, str]] = []
    pending: list[Token] = []
    i = 0
    while i < len(items):
        item = items[i]
        if isinstance(item, Token) and item.text.startswith("-") and len(item.text) > 1:
            # "?x -t": unified-planning reads a '-' glued to the type name as the type marker.
            t = Token(item.text[1:], item.line, item.column + 1)
            items = [*items[:i], Token("-", item.line, item.column), t, *items[i + 1:]]
            continue
        if isinstance(item, Token) and item.text == "-":
            if i + 1 >= len(items):
                raise PDDLError(f"expected a type after '-' in the {what} list", path=path, line=item.line,
                                column=item.column)
            t = items[i + 1]
            if isinstance(t, SList):
                if t.head() == "either":
                    tnames = [x.text.lower() for x in t.items[1:] if isinstance(x, Token)]
                    tname = "either"
                else:
                    raise PDDLError("expected a type name after '-', found a list", path=path, line=t.line,
                                    column=t.column)
            else:
                tname, tnames = t.text.lower(), [t.text.lower()]
            if types is not None:
                for tn in tnames:
                    if tn not in types:
                        raise PDDLError(f"undefined type {tn!r} ({closest(tn, types)})", path=path,
                                        line=t.line, column=t.column)
            out.extend((p, tname) for p in pending)
            pending = []
            i += 2
            continue
        if isinstance(item, SList):
            raise PDDLError(f"expected a name in the {what} list, found a parenthesised expression", path=path,
                            line=item.line, column=item.column)
        pending.append(item)
        i += 1
    out.extend((p, "object") for p in pending)
    return out


def check_domain(path: str) -> DomainNames:
    """Check a domain file's names and return what it defines.

    Raises:
        PDDLError: malformed structure or an undefined name, with its position.
    """
    root = parse_sexpr(path)
    names = DomainNames()
    header = [x for x in root.items if isinstance(x, SList) and x.head() == "domain"]
    if not header:
        if any(isinstance(x, SList) and x.head() == "problem" for x in root.items):
            raise PDDLError("expected a domain file, this is a problem file (domain and problem swapped?)", path=path,
                            line=root.line, column=root.column)
        raise PDDLError("expected (domain NAME) after define", path=path, line=root.line, column=root.column)
    if len(header[0].items) > 1 and isinstance(header[0].items[1], Token):
        names.name = header[0].items[1].text.lower()
    for sec in _section(root, ":types"):
        declared = _typed_names(sec.items[1:], path, None, "types")
        names.types.update(tok.text.lower() for tok, _ in declared)
        for _tok, parent in declared:
            if parent != "either":
                names.types.add(parent)
        # Parents must be declared somewhere in the list or be 'object'.
    for sec in _section(root, ":constants"):
        for tok, _ in _typed_names(sec.items[1:], path, names.types, "constants"):
            names.constants.add(tok.text.lower())
    for sec in _section(root, ":predicates"):
        for p in sec.items[1:]:
            if not isinstance(p, SList) or p.head() is None:
                line, col = (p.line, p.column)
                raise PDDLError("expected a predicate declaration like (name ?x - type)", path=path, line=line,
                                column=col)
            params = _typed_names(p.items[1:], path, names.types, "predicate parameter")
            names.predicates[p.head()] = len(params)
    for sec in _section(root, ":functions"):
        items = sec.items[1:]
        for p in items:
            if isinstance(p, SList) and p.head() is not None:
                names.functions[p.head()] = len(_typed_names(p.items[1:], path, names.types, "function parameter"))
    for sec in _section(root, ":action"):
        if len(sec.items) < 2 or not isinstance(sec.items[1], Token):
            raise PDDLError("expected an action name after :action", path=path, line=sec.line, column=sec.column)
        variables: set[str] = set()
        items = sec.items
        for item in items[2:]:
            if isinstance(item, Token) and item.text.startswith(":") and item.text.lower() not in _ACTION_KEYS:
                raise PDDLError(
                    f"expected one of {', '.join(sorted(_ACTION_KEYS))} in action {items[1].text!r}, "
                    f"found {item.text!r}", path=path, line=item.line, column=item.column)
        for k, item in enumerate(items):
            if isinstance(item, Token) and item.text.lower() == ":parameters" and k + 1 < len(items):
                plist = items[k + 1]
                if isinstance(plist, SList):
                    variables = {t.text.lower() for t, _ in _typed_names(plist.items, path, names.types, "parameter")}
        for k, item in enumerate(items):
            if isinstance(item, Token) and item.text.lower() in (":precondition", ":effect") and k + 1 < len(items):
                body = items[k + 1]
                if isinstance(body, SList):
                    _check_formula(body, path, names, variables, objects=names.constants)
    return names


def _check_formula(node: SList, path: str, names: DomainNames, variables: set[str], objects: set[str]) -> None:
    head = node.head()
    if head is None:
        if not node.items:
            return  # () is the empty conjunction
        raise PDDLError("expected a predicate or connective name after '('", path=path, line=node.line,
                        column=node.column)
    if head in ("forall", "exists"):
        inner = set(variables)
        if len(node.items) > 1 and isinstance(node.items[1], SList):
            inner |= {t.text.lower() for t, _ in _typed_names(node.items[1].items, path, names.types, "variable")}
        for sub in node.items[2:]:
            if isinstance(sub, SList):
                _check_formula(sub, path, names, inner, objects)
        return
    if head in _CONNECTIVES or head in _NUMERIC:
        for sub in node.items[1:]:
            if isinstance(sub, SList):
                _check_formula(sub, path, names, variables, objects)
            elif head == "=" or head in _NUMERIC:
                _check_term(sub, path, variables, objects)
        return
    if head in names.functions:
        for sub in node.items[1:]:
            if isinstance(sub, Token):
                _check_term(sub, path, variables, objects)
        return
    if head not in names.predicates:
        tok = node.items[0]
        raise PDDLError(f"undefined predicate {head!r} ({closest(head, names.predicates)})", path=path,
                        line=tok.line, column=tok.column)
    args = node.items[1:]
    for sub in args:
        if isinstance(sub, SList):
            raise PDDLError(f"expected an object or variable as argument of {head!r}, found a list", path=path,
                            line=sub.line, column=sub.column)
        _check_term(sub, path, variables, objects)
    if len(args) != names.predicates[head]:
        tok = node.items[0]
        raise PDDLError(
            f"predicate {head!r} takes {names.predicates[head]} argument(s), found {len(args)}", path=path,
            line=tok.line, column=tok.column)


def _check_term(tok: Token, path: str, variables: set[str], objects: set[str]) -> None:
    text = tok.text.lower()
    if text.startswith("?"):
        if text not in variables:
            raise PDDLError(f"undefined variable {text!r} ({closest(text, variables)})", path=path, line=tok.line,
                            column=tok.column)
        return
    try:
        float(text)
        return
    except ValueError:
        pass
    if text not in objects:
        raise PDDLError(f"undefined object {text!r} ({closest(text, objects)})", path=path, line=tok.line,
                        column=tok.column)


def check_problem(path: str, domain: DomainNames) -> None:
    """Check a problem file's names against its domain.

    Raises:
        PDDLError: malformed structure or an undefined name, with its position.
    """
    root = parse_sexpr(path)
    if not any(isinstance(x, SList) and x.head() == "problem" for x in root.items):
        if any(isinstance(x, SList) and x.head() == "domain" for x in root.items):
            raise PDDLError("expected a problem file, this is a domain file (domain and problem swapped?)", path=path,
                            line=root.line, column=root.column)
        raise PDDLError("expected (problem NAME) after define", path=path, line=root.line, column=root.column)
    for sec in _section(root, ":domain"):
        if len(sec.items) > 1 and isinstance(sec.items[1], Token) and domain.name:
            dname = sec.items[1].text.lower()
            if dname != domain.name:
                tok = sec.items[1]
                raise PDDLError(f"problem is for domain {dname!r} but the domain file defines {domain.name!r}",
                                path=path, line=tok.line, column=tok.column)
    objects = set(domain.constants)
    for sec in _section(root, ":objects"):
        objects |= {t.text.lower() for t, _ in _typed_names(sec.items[1:], path, domain.types, "objects")}
    for sec in _section(root, ":init"):
        for fact in sec.items[1:]:
            if isinstance(fact, SList):
                _check_formula(fact, path, domain, set(), objects)
    for sec in _section(root, ":goal"):
        for g in sec.items[1:]:
            if isinstance(g, SList):
                _check_formula(g, path, domain, set(), objects)


def check_files(domain_path: str, problem_path: str) -> DomainNames:
    """Check both files; raise :class:`PDDLError` at the first problem found; return the domain's names."""
    names = check_domain(domain_path)
    check_problem(problem_path, names)
    return names


# ----------------------------------------------------------------------------- features and locations


@dataclass(frozen=True)
class Feature:
    """A construct outside STRIPS found in a file, with its 1-based position.

    ``kind`` is one of ``negative-precondition``, ``negative-goal``, ``disjunction``,
    ``existential``, ``universal``, ``conditional-effect``, ``universal-effect``, ``derived``;
    ``section`` is ``precondition``, ``goal``, ``effect`` or ``derived``.
    """

    kind: str
    section: str
    path: str
    line: int
    column: int
    text: str


def _features_in(node: SList, section: str, path: str, out: list[Feature], negated: bool = False) -> None:
    head = node.head()
    kind = None
    if head in ("or", "imply"):
        kind = "disjunction"
    elif head == "exists":
        kind = "existential"
    elif head == "forall":
        kind = "universal-effect" if section == "effect" else "universal"
    elif head == "when":
        kind = "conditional-effect"
    elif head == "not" and section != "effect" and len(node.items) > 1 and isinstance(node.items[1], SList):
        inner = node.items[1].head()
        if inner == "=":
            pass
        elif inner in (None, "and", "or", "imply", "exists", "forall", "not"):
            # (not (and a b)) is a disjunction once the negation is pushed inwards.
            kind = "disjunction" if inner in ("and", "exists") else None
        elif inner not in _NUMERIC:
            kind = "negative-goal" if section == "goal" else "negative-precondition"
    if kind is not None:
        out.append(Feature(kind, section, path, node.line, node.column, f"({head} ...)"))
    for sub in node.items[1:]:
        if isinstance(sub, SList):
            # Effects hold atoms under 'when'; its first argument is a condition.
            sub_section = section
            if head == "when" and sub is node.items[1]:
                sub_section = "precondition"
            _features_in(sub, sub_section, path, out, negated)


def find_features(domain_path: str, problem_path: str) -> list[Feature]:
    """The constructs outside STRIPS (with equality) in a domain and problem, in file order.

    Files that cannot be parsed as s-expressions give no features (the reader reports them).
    """
    out: list[Feature] = []
    for path, role in ((domain_path, "domain"), (problem_path, "problem")):
        try:
            root = parse_sexpr(path)
        except PDDLError:
            continue
        for sec in root.items:
            if not isinstance(sec, SList):
                continue
            head = sec.head()
            if head == ":derived":
                out.append(Feature("derived", "derived", path, sec.line, sec.column, "(:derived ...)"))
            elif head == ":action":
                items = sec.items
                for k, item in enumerate(items[:-1]):
                    if isinstance(item, Token) and item.text.lower() in (":precondition", ":effect"):
                        body = items[k + 1]
                        if isinstance(body, SList):
                            _features_in(body, item.text.lower()[1:], path, out)
            elif head == ":goal" and role == "problem":
                for g in sec.items[1:]:
                    if isinstance(g, SList):
                        _features_in(g, "goal", path, out)
    return out


def declared_name(path: str, key: str) -> str:
    """The name a file declares with ``(domain NAME)`` or ``(problem NAME)`` (``key``), lower case, or ``""``."""
    try:
        root = parse_sexpr(path)
    except PDDLError:
        return ""
    for sec in root.items:
        if isinstance(sec, SList) and sec.head() == key and len(sec.items) > 1 and isinstance(sec.items[1], Token):
            return sec.items[1].text.lower()
    return ""


def _all_lists(node: SList) -> Iterable[SList]:
    yield node
    for sub in node.items:
        if isinstance(sub, SList):
            yield from _all_lists(sub)


def locate(reason: str, domain_path: str, problem_path: str) -> tuple[str, int, int] | None:
    """A best guess at where a reader's error without a position is: ``(path, line, column)``.

    Tries, in order: an ``action NAME`` the message names (its ``(:action`` line); the goal when
    the message is about it; the first token of either file that the message quotes; the
    opening ``(define`` of the domain. ``None`` only when neither file can be parsed.
    """
    import re

    trees: list[tuple[str, SList]] = []
    for path in (domain_path, problem_path):
        try:
            trees.append((path, parse_sexpr(path)))
        except PDDLError:
            continue
    if not trees:
        return None
    lowered = reason.lower()
    m = re.search(r"action ([^\s:(),']+)", lowered)
    if m:
        for path, root in trees:
            for sec in root.items:
                if (isinstance(sec, SList) and sec.head() == ":action" and len(sec.items) > 1
                        and isinstance(sec.items[1], Token) and sec.items[1].text.lower() == m.group(1)):
                    return path, sec.line, sec.column
    if lowered.startswith("goal") or "in the goal" in lowered:
        for path, root in trees:
            for sec in root.items:
                if isinstance(sec, SList) and sec.head() == ":goal":
                    return path, sec.line, sec.column
    quoted = [q.lower() for q in re.findall(r"'([^'\s]+)'|\"([^\"\s]+)\"", reason) for q in q if q]
    for name in quoted:
        for path, root in trees:
            for node in _all_lists(root):
                for tok in node.items:
                    if isinstance(tok, Token) and tok.text.lower() == name:
                        return path, tok.line, tok.column
    path, root = trees[0]
    return path, root.line, root.column


# ----------------------------------------------------------------------------- (either ...) types


def compile_either(text: str, path: str) -> str | None:
    """The domain text with every ``(either t1 t2 ...)`` type replaced by a fresh supertype.

    Each distinct set of types gets one new type, ``either-t1-t2`` (sorted), declared in
    ``:types`` with the members' common parent as its parent, and the members become its
    subtypes. Line numbers are kept (the ``:types`` section is rewritten within its own
    lines, each ``(either ...)`` is replaced on its line, padded to its width), so errors
    still point into the user's file. ``None`` when the text holds no ``either``.

    Raises:
        PDDLError: naming ``either`` and the line, when the sets cannot be compiled: a type in
            two different sets, members with different parents, or no ``:types`` section.
    """
    from planshape.planning.sexpr import parse_text

    if "either" not in text.lower():
        return None
    root = parse_text(text, path)
    uses = [n for n in _all_lists(root) if n.head() == "either"]
    if not uses:
        return None
    type_secs = _section(root, ":types")
    first = uses[0]
    if len(type_secs) != 1:
        raise UnsupportedPDDLError(
            "(either ...) types need one (:types ...) section to declare the supertype planshape compiles "
            f"them into; found {len(type_secs)}", path=path, line=first.line, column=first.column)
    sec = type_secs[0]
    inside = [n for n in uses if sec.start <= n.start < sec.end]
    if inside:
        raise UnsupportedPDDLError("(either ...) cannot be the parent of a type in :types; list the types instead",
                                   path=path, line=inside[0].line, column=inside[0].column)
    declared = _typed_names(sec.items[1:], path, None, "types")
    parent = {tok.text.lower(): p for tok, p in declared}
    order = [tok.text.lower() for tok, _ in declared]
    for p in list(parent.values()):
        if p not in parent and p != "object":
            parent[p] = "object"
            order.append(p)
    taken = set(parent) | {"object"}
    fresh: dict[tuple[str, ...], str] = {}
    owner: dict[str, tuple[str, ...]] = {}
    for node in uses:
        members = tuple(sorted({x.text.lower() for x in node.items[1:] if isinstance(x, Token)}))
        bad = [x for x in node.items[1:] if isinstance(x, SList)]
        if not members or bad:
            raise UnsupportedPDDLError("expected type names in (either ...)", path=path, line=node.line,
                                         column=node.column)
        if members in fresh:
            continue
        for m in members:
            if m not in parent:
                raise UnsupportedPDDLError(f"(either ...) names the undefined type {m!r} ({closest(m, parent)})",
                                             path=path, line=node.line, column=node.column)
            if m in owner:
                raise UnsupportedPDDLError(
                    f"type {m!r} is in two different (either ...) sets ({' '.join(owner[m])}) and "
                    f"({' '.join(members)}); planshape compiles each set into a supertype and a type has one "
                    "parent: declare the supertype yourself in :types", path=path, line=node.line, column=node.column)
        parents = {parent[m] for m in members}
        if len(parents) != 1:
            raise UnsupportedPDDLError(
                f"the types of (either {' '.join(members)}) have different parents ({', '.join(sorted(parents))}); "
                "planshape compiles an either-set into a supertype under their common parent: declare the "
                "supertype yourself in :types", path=path, line=node.line, column=node.column)
        name = "either-" + "-".join(members)
        while name in taken:
            name += "-t"
        taken.add(name)
        fresh[members] = name
        parent[name] = parents.pop()
        order.append(name)
        for m in members:
            owner[m] = members
            parent[m] = name
    # Rewrite from the end so that earlier offsets stay valid.
    edits = [(n.start, n.end, fresh[tuple(sorted({x.text.lower() for x in n.items[1:]}))]) for n in uses]
    by_parent: dict[str, list[str]] = {}
    for t in order:
        by_parent.setdefault(parent[t], []).append(t)

    def depth(t: str) -> int:
        d = 0
        while t != "object" and d <= len(parent):
            t, d = parent.get(t, "object"), d + 1
        return d

    # Parents before children: tarski wants a type declared before it is used as a parent.
    decl = " ".join(" ".join(ts) + f" - {p}" for p, ts in sorted(by_parent.items(), key=lambda kv: depth(kv[0])))
    old = text[sec.start:sec.end]
    edits.append((sec.start, sec.end, f"(:types {decl})" + "\n" * old.count("\n")))
    out = text
    for start, end, new in sorted(edits, reverse=True):
        width = end - start
        if "\n" not in new and len(new) < width:
            new = new.ljust(width)
        out = out[:start] + new + out[end:]
    return out
