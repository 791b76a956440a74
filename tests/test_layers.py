"""The import graph follows docs/architecture.md: every import points to the module's own
layer or one below it, and no two modules import each other, directly or round a circle
(imports inside functions count: they are circles all the same, only deferred)."""

from __future__ import annotations

import ast
from pathlib import Path

import zora

ROOT = Path(zora.__file__).parent

# lowest first; the app GUI modules (apps/*/view.py) sit above the GUI they extend
LAYERS = ["core", "physics", "model", "io", "facade", "apps", "sweep", "view", "app-view", "cli"]


def layer_of(module: str) -> str:
    parts = module.split(".")
    if module in ("zora", "zora._version"):
        return "facade" if module == "zora" else "core"
    if parts[1] == "apps" and parts[-1] == "view":
        return "app-view"
    if parts[1] in ("cli", "__main__"):
        return "cli"
    if parts[1] == "model":
        return "model"
    return parts[1]


def modules() -> dict[str, Path]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        name = ".".join(("zora", *path.relative_to(ROOT).with_suffix("").parts))
        out[name.removesuffix(".__init__")] = path
    return out


def imports(mods: dict[str, Path]) -> set[tuple[str, str]]:
    """(importer, imported) for every import of a zora module, outside TYPE_CHECKING."""

    def resolve(name: str) -> str:
        while name not in mods:
            name = name.rpartition(".")[0]
        return name

    edges = set()
    for name, path in mods.items():
        def visit(node: ast.AST, name: str = name) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                    continue
                targets = []
                if isinstance(child, ast.Import):
                    targets = [a.name for a in child.names]
                elif isinstance(child, ast.ImportFrom) and child.module and child.level == 0:
                    targets = [f"{child.module}.{a.name}" for a in child.names]
                for target in targets:
                    if target.startswith("zora"):
                        edges.add((name, resolve(target)))
                visit(child)

        visit(ast.parse(path.read_text()))
    return {(a, b) for a, b in edges if a != b and not b.startswith(a + ".")}


def test_every_import_points_down_the_layers():
    mods = modules()
    up = [f"{a} ({layer_of(a)}) imports {b} ({layer_of(b)})" for a, b in sorted(imports(mods))
          if LAYERS.index(layer_of(b)) > LAYERS.index(layer_of(a))]
    assert not up, "\n".join(up)


def test_no_import_circles():
    mods = modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for a, b in imports(mods):
        graph[a].add(b)
    # Tarjan's strongly connected components: any with two or more modules is a circle
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                part.append(w)
                if w == v:
                    break
            if len(part) > 1:
                circles.append(sorted(part))

    for v in graph:
        if v not in index:
            strong(v)
    assert not circles, circles
