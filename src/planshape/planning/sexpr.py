"""A small PDDL s-expression reader that keeps line and column of every token.

The PDDL readers planshape relies on (unified-planning, tarski) report errors in
different shapes, some without a position. This module gives planshape its own view of
the file so that every error can name file, line and column; it is not a second PDDL
semantics, only the tree the checks in :mod:`planshape.planning.names` walk over.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from planshape.errors import PDDLError

#: Deepest nesting of parentheses read. Real PDDL stays far below it (about 10); the readers behind
#: planshape walk formulas recursively (unified-planning exhausts Python's stack near depth 50)
#: so a deeper file is refused with its position instead.
MAX_DEPTH = 40


@dataclass
class Token:
    """An atom of the s-expression with its 1-based position."""

    text: str
    line: int
    column: int


@dataclass
class SList:
    """A parenthesised list with the position of its opening parenthesis."""

    items: list[SList | Token] = field(default_factory=list)
    line: int = 0
    column: int = 0
    #: Offsets of the opening parenthesis and just past the closing one in the text.
    start: int = 0
    end: int = 0

    def head(self) -> str | None:
        """The lower-cased first token, if the list starts with one."""
        if self.items and isinstance(self.items[0], Token):
            return self.items[0].text.lower()
        return None


def nesting_error(path: str | Path) -> PDDLError | None:
    """The error for parentheses nested deeper than :data:`MAX_DEPTH` in a file, if they are.

    Checked before any reader runs, whatever else the file holds: the readers walk formulas
    recursively and would exhaust Python's stack on such a file.
    """
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError:
        return None
    depth, line, col, i, n = 0, 1, 1, 0, len(text)
    while i < n:
        ch = text[i]
        if ch == ";":
            while i < n and text[i] != "\n":
                i += 1
            continue
        if ch == "\n":
            line, col = line + 1, 0
        elif ch == "(":
            depth += 1
            if depth > MAX_DEPTH:
                return PDDLError(
                    f"expressions nest deeper than {MAX_DEPTH} levels here; planshape reads PDDL formulas "
                    "up to that depth: flatten the formula (e.g. one (and ...) of all its conjuncts)",
                    path=str(path), line=line, column=col,
                )
        elif ch == ")":
            depth = max(depth - 1, 0)
        i, col = i + 1, col + 1
    return None


def parse_sexpr(path: str | Path) -> SList:
    """Read a PDDL file into its top-level s-expression.

    Raises:
        PDDLError: unbalanced parentheses, text outside the top-level expression, or
            parentheses nested deeper than :data:`MAX_DEPTH`.
    """
    path = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise PDDLError("file not found", path=path) from None
    except OSError as exc:
        raise PDDLError(f"cannot read file: {exc.strerror}", path=path) from None
    return parse_text(text, path)


def parse_text(text: str, path: str) -> SList:
    """Read PDDL text into its top-level s-expression; errors name ``path``.

    Raises:
        PDDLError: as :func:`parse_sexpr`.
    """
    stack: list[SList] = []
    top: list[SList] = []
    i, line, col, n = 0, 1, 1, len(text)
    while i < n:
        ch = text[i]
        if ch == "\n":
            line, col, i = line + 1, 1, i + 1
            continue
        if ch.isspace():
            i, col = i + 1, col + 1
            continue
        if ch == ";":
            while i < n and text[i] != "\n":
                i += 1
            continue
        if ch == "(":
            node = SList(line=line, column=col, start=i)
            if stack:
                stack[-1].items.append(node)
            stack.append(node)
            if len(stack) > MAX_DEPTH:
                raise PDDLError(
                    f"expressions nest deeper than {MAX_DEPTH} levels here; planshape reads PDDL formulas "
                    "up to that depth: flatten the formula (e.g. one (and ...) of all its conjuncts)",
                    path=path, line=line, column=col,
                )
            i, col = i + 1, col + 1
            continue
        if ch == ")":
            if stack:
                stack[-1].end = i + 1
            if not stack:
                raise PDDLError("unexpected ')': no expression is open here", path=path, line=line, column=col)
            node = stack.pop()
            if not stack:
                top.append(node)
            i, col = i + 1, col + 1
            continue
        start, start_col = i, col
        while i < n and not text[i].isspace() and text[i] not in "();":
            i += 1
        col += i - start
        token = Token(text[start:i], line, start_col)
        if not stack:
            raise PDDLError(
                f"expected '(' to open the (define ...) expression, found {token.text!r}",
                path=path,
                line=line,
                column=start_col,
            )
        stack[-1].items.append(token)
    if stack:
        opened = stack[-1]
        raise PDDLError(
            f"expected ')': the expression opened here is never closed (file ends at line {line})",
            path=path,
            line=opened.line,
            column=opened.column,
        )
    if not top:
        raise PDDLError("expected a (define ...) expression, the file holds none", path=path, line=1, column=1)
    if len(top) > 1:
        extra = top[1]
        raise PDDLError(
            "expected the end of the file after the (define ...) expression", path=path, line=extra.line,
            column=extra.column,
        )
    root = top[0]
    if root.head() != "define":
        raise PDDLError(
            f"expected (define ...), found ({root.head() or '(...)'} ...)",
            path=path,
            line=root.line,
            column=root.column,
        )
    return root
