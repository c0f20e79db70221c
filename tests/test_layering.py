"""The package's layering, checked on the source: no upward import and no import cycle.

The layers are stated in docs/index.md ("How the package is laid out"); this test is the
check. Every ``import`` of a planshape module counts, at module level or inside a function,
because a deferred import still ties the two modules together.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "planshape"

#: Lowest first. A module may import from its own layer or a lower one.
LAYERS: list[tuple[str, ...]] = [
    ("planshape.errors", "planshape.atoms", "planshape.fileio", "planshape.resources", "planshape.abstraction"),
    ("planshape.planning",),
    ("planshape.potentials",),
    ("planshape.wrappers",),
    ("planshape.envs",),
    ("planshape.agents",),
    ("planshape.experiments.stats", "planshape.experiments.executors", "planshape.experiments.provenance"),
    ("planshape.experiments.compiled",),
    ("planshape.experiments.reproduction",),
    ("planshape.experiments.studies",),
    ("planshape", "planshape.experiments"),  # the package roots re-export what is below them
    ("planshape.cli",),
]


def _layer(module: str) -> int:
    best, best_len = None, -1
    for i, prefixes in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best_len:
                best, best_len = i, len(p)
    if best is None:
        raise AssertionError(f"module {module} is in no layer; add it to LAYERS and docs/index.md")
    return best


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(SRC).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(module: str, path: Path, known: set[str]) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_pkg = path.name == "__init__.py"
    found: set[str] = set()
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = module.split(".") if is_pkg else module.split(".")[:-1]
                pkg = pkg[: len(pkg) - (node.level - 1)]
                base = ".".join([*pkg, base]) if base else ".".join(pkg)
            # "from planshape.envs import routes" imports a module; "from planshape.envs import X" the package
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        for t in targets:
            if t == "planshape" or t.startswith("planshape."):
                while t not in known and "." in t:
                    t = t.rsplit(".", 1)[0]
                if t in known and t != module:
                    found.add(t)
    return found


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    mods = _modules()
    known = set(mods)
    return {m: _imports(m, p, known) for m, p in mods.items()}


def test_the_graph_sees_the_package(graph):
    # Guards the test itself: the walk found the modules and their imports.
    assert "planshape.wrappers.shape_reward" in graph
    assert "planshape.potentials.base" in graph["planshape.wrappers.shape_reward"]
    assert "planshape.experiments.compiled.engine" in graph["planshape.experiments.reproduction.runner"]


def test_no_upward_import(graph):
    bad = [
        f"{m} (layer {_layer(m)}) imports {t} (layer {_layer(t)})"
        for m, targets in sorted(graph.items())
        for t in sorted(targets)
        if _layer(t) > _layer(m)
    ]
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_no_import_cycle(graph):
    # Tarjan's strongly connected components; a component of more than one module is a cycle.
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_the_layers_are_documented():
    text = (Path(__file__).resolve().parents[1] / "docs" / "index.md").read_text(encoding="utf-8")
    for prefixes in LAYERS:
        for p in prefixes:
            assert f"`{p}`" in text, f"docs/index.md does not name the layer {p}"
