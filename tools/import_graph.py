"""The package's import graph, read with :mod:`ast` (tools/module_table.py builds its table and checks on it).

Every module of the package is read: every import, at module level, inside a function (a lazy import) or
under ``if TYPE_CHECKING:`` (a type-only import), relative or absolute, resolved to the package's modules
(``from . import x`` imports the module ``x`` when there is one, otherwise the package's ``__init__``); and
the graph's import circles (strongly connected components, lazy and type-only imports included; a package's
``__init__`` is a module too). Standard library only.
"""

from __future__ import annotations

import ast
import re
import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "gridnav_bullet"
#: the name of the package root's own __init__
ROOT = "__init__"

KIND_RANK = {"top": 0, "lazy": 1, "type": 2}


@dataclass(frozen=True)
class Import:
    """One import of a module: ``target`` is a module of the package (relative dotted name) or a third-party
    top-level name; ``kind`` is "top" (module level), "lazy" (inside a function) or "type" (under
    ``if TYPE_CHECKING:``); ``line`` is where it stands."""

    target: str
    kind: str
    line: int


@dataclass
class Module:
    """One module of the package: its relative dotted name (a package's ``__init__`` is named after the
    package, the root's is ``__init__``), its path (``file``: relative to the package folder), its length,
    its docstring's first sentence and its imports."""

    name: str
    path: Path
    file: str
    lines: int
    role: str
    internal: list[Import] = field(default_factory=list)
    external: list[Import] = field(default_factory=list)
    unresolved: list[Import] = field(default_factory=list)

    @property
    def package(self) -> str:
        """The package the module is in ("" for the root's flat modules); a package's ``__init__`` is in
        its own package."""
        if self.path.name == "__init__.py":
            return "" if self.name == ROOT else self.name
        return self.name.rpartition(".")[0]

    def imports(self) -> dict[str, str]:
        """Inside the package: imported module -> the strongest kind it is imported with."""
        return _strongest(self.internal)

    def third_party(self) -> dict[str, str]:
        """Third-party top-level module -> the strongest kind it is imported with."""
        return _strongest(self.external)


def _strongest(imports: Iterable[Import]) -> dict[str, str]:
    out: dict[str, str] = {}
    for imp in imports:
        if imp.target not in out or KIND_RANK[imp.kind] < KIND_RANK[out[imp.target]]:
            out[imp.target] = imp.kind
    return out


# ----------------------------------------------------------------------------------------------- reading


def first_sentence(doc: str | None) -> str:
    """The first sentence of a docstring's first paragraph, on one line ("" without a docstring). A
    sentence ends at a full stop followed by a capital letter or the end of the paragraph, so "Fig. 7" and
    "e.g. x" do not end one."""
    if not doc:
        return ""
    paragraph = " ".join(doc.strip().split("\n\n", 1)[0].split())
    match = re.search(r"\.(?=\s+[A-Z`(\"]|$)", paragraph)
    sentence = paragraph[: match.end()] if match else paragraph
    return sentence.strip()


def _module_name(path: Path, root: Path) -> str:
    rel = path.relative_to(root).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts) if parts else ROOT


def _is_type_checking(test: ast.expr) -> bool:
    if isinstance(test, ast.Name):
        return test.id == "TYPE_CHECKING"
    return isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"


def _walk_imports(node: ast.AST, kind: str = "top") -> Iterator[tuple[ast.Import | ast.ImportFrom, str]]:
    """Every import statement under ``node`` with its kind: a function body makes it lazy, the body of
    ``if TYPE_CHECKING:`` type-only (its ``else`` runs)."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.Import | ast.ImportFrom):
            yield child, kind
        elif isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            yield from _walk_imports(child, "lazy" if kind == "top" else kind)
        elif isinstance(child, ast.If) and _is_type_checking(child.test):
            for stmt in child.body:
                yield from _walk_imports(ast.Module(body=[stmt], type_ignores=[]), "type")
            for stmt in child.orelse:
                yield from _walk_imports(ast.Module(body=[stmt], type_ignores=[]), kind)
        else:
            yield from _walk_imports(child, kind)


def _resolve(dotted: str, modules: set[str]) -> str | None:
    """A dotted name inside the package -> the deepest module of the package it names (None if none)."""
    name = dotted or ROOT
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return ROOT if ROOT in modules else None


def scan_package(root: Path = PACKAGE) -> dict[str, Module]:
    """Read every module under ``root`` (a package folder) and resolve its imports; name -> module."""
    pkg = root.name
    paths = sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts)
    names = {_module_name(p, root): p for p in paths}
    known = set(names)
    stdlib = set(sys.stdlib_module_names) | {"__future__"}
    out: dict[str, Module] = {}
    for name, path in names.items():
        text = path.read_text(encoding="utf-8")
        tree = ast.parse(text, filename=str(path))
        mod = Module(
            name,
            path,
            path.relative_to(root).as_posix(),
            len(text.splitlines()),
            first_sentence(ast.get_docstring(tree)),
        )
        # the package a relative import starts from
        here = name if path.name == "__init__.py" else name.rpartition(".")[0]
        here_parts = [] if here == ROOT else (here.split(".") if here else [])
        for node, kind in _walk_imports(tree):
            line = node.lineno
            if isinstance(node, ast.Import):
                for alias in node.names:
                    top = alias.name.split(".")[0]
                    if top == pkg:
                        rel = alias.name[len(pkg) + 1 :]
                        target = _resolve(rel, known)
                        (mod.internal if target else mod.unresolved).append(
                            Import(target or alias.name, kind, line)
                        )
                    elif top not in stdlib:
                        mod.external.append(Import(top, kind, line))
                continue
            if node.level:
                base = here_parts[: len(here_parts) - (node.level - 1)] if node.level > 1 else here_parts
                if node.level - 1 > len(here_parts):
                    mod.unresolved.append(Import("." * node.level + (node.module or ""), kind, line))
                    continue
                rel = ".".join([*base, *(node.module.split(".") if node.module else [])])
            elif node.module and node.module.split(".")[0] == pkg:
                rel = node.module[len(pkg) + 1 :]
            else:
                top = (node.module or "").split(".")[0]
                if top and top not in stdlib:
                    mod.external.append(Import(top, kind, line))
                continue
            for alias in node.names:
                sub = f"{rel}.{alias.name}" if rel else alias.name
                if sub in known:
                    mod.internal.append(Import(sub, kind, line))
                    continue
                target = rel or ROOT
                if target in known:
                    mod.internal.append(Import(target, kind, line))
                else:
                    mod.unresolved.append(Import(f"{pkg}.{rel}" if rel else pkg, kind, line))
        out[name] = mod
    return out


# ----------------------------------------------------------------------------------------------- circles


def circles(modules: dict[str, Module]) -> list[list[str]]:
    """The import circles: every strongly connected component of more than one module, and every module
    that imports itself; each sorted, the list sorted (Tarjan's algorithm, iterative)."""
    graph = {name: sorted(m.imports()) for name, m in modules.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found: list[list[str]] = []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work: list[tuple[str, Iterator[str]]] = [(start, iter(graph[start]))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, it = work[-1]
            advanced = False
            for nxt in it:
                if nxt not in graph:
                    continue
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(graph[nxt])))
                    advanced = True
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    top = stack.pop()
                    on_stack.discard(top)
                    comp.append(top)
                    if top == node:
                        break
                if len(comp) > 1 or node in graph[node]:
                    found.append(sorted(comp))
    return sorted(found)


def circle_path(modules: dict[str, Module], component: list[str]) -> list[str]:
    """One closed path through a circle, as "a -> b (lazy, a.py:12)" steps: a shortest cycle through the
    component's first module."""
    members = set(component)
    start = component[0]
    prev: dict[str, str] = {}
    frontier, last = [start], None
    while frontier and last is None:
        following = []
        for node in frontier:
            targets = sorted(modules[node].imports())
            if start in targets:
                last = node
                break
            for target in targets:
                if target in members and target not in prev and target != start:
                    prev[target] = node
                    following.append(target)
        frontier = following
    assert last is not None, f"{component} is not a circle"
    path = [last]
    while path[-1] != start:
        path.append(prev[path[-1]])
    path.reverse()
    steps = []
    for a, b in zip(path, [*path[1:], start], strict=True):
        imp = min(
            (i for i in modules[a].internal if i.target == b), key=lambda i: (KIND_RANK[i.kind], i.line)
        )
        steps.append(f"{a} -> {b} ({imp.kind}, {modules[a].file}:{imp.line})")
    return steps
