"""Name checks over PDDL files: every type, predicate, function and object must be defined.

Run before the PDDL readers so that an undefined name is reported the same way whichever
reader is used: with file, line, column and the closest known name.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from dataclasses import dataclass, field

from planshape.errors import PDDLError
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
