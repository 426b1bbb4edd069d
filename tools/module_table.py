"""The module table of docs/architecture.md, read from the code, and the package's architecture checks.

Reads every module of the package (``gridnav_bullet/`` by default) with :mod:`ast`: every import, at module
level, inside a function (a lazy import) or under ``if TYPE_CHECKING:`` (a type-only import), relative or
absolute, resolved to the package's modules (``from . import x`` imports the module ``x`` when there is one,
otherwise the package's ``__init__``). From that graph it

- writes the module table between ``<!-- modules:begin -->`` and ``<!-- modules:end -->`` in the doc: one
  row per module, its role (the first sentence of its docstring), what it imports inside the package
  (grouped by package) and its third-party imports;
- finds import circles (strongly connected components of the graph, lazy and type-only imports included; a
  package's ``__init__`` is a module too);
- checks the layer rules (:data:`RULES`) and the module length limit (:data:`MAX_LINES`);
- checks that the docs name only module paths that exist (:func:`stale_doc_paths`).

Usage, from the repository's root::

    python tools/module_table.py            # write the table into docs/architecture.md, report the checks
    python tools/module_table.py --check    # also exit 1 when the doc's table is stale (writes nothing)
    python tools/module_table.py --layers   # print the rules and what breaks them
    python tools/module_table.py --print    # print the table instead of writing it

The exit status is 1 when there is an import circle, a broken layer rule, an import of the package that
names no module of it, a doc (README.md, docs/*.md) that names a module path that does not exist, or
(``--check``) a stale table. Modules over the length limit are printed as warnings
(tests/suite/test_architecture.py fails on them). Standard library only, so it runs without the package's
dependencies.
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "gridnav_bullet"
DOC = REPO / "docs" / "architecture.md"
BEGIN = "<!-- modules:begin -->"
END = "<!-- modules:end -->"
#: the longest a module may be, in lines
MAX_LINES = 600
#: the name the root package's ``__init__`` has in the graph
ROOT = "__init__"

#: the kernel: flat modules every component may import; they import only each other
KERNEL = (
    "interfaces",
    "geometry",
    "grid",
    "clearance",
    "errors",
    "params",
    "registry",
    "robot_params",
    "limits",
    "paths",
)
#: the component packages: each imports only the kernel, itself and the exceptions in COMPONENT_EXCEPTIONS
COMPONENTS = ("localization", "refine", "planning", "control")
#: the one component module others may import: the scan-to-map registration; (importer, imported)
COMPONENT_EXCEPTIONS = frozenset(
    {
        ("control.robust_tunnel", "localization.scan_match"),  # corrections registered on the map
        (
            "control.dwa_field",
            "planning.fields",
        ),  # the goal distance around obstacles, as the planners' graph
    }
)
#: the packages that import no component: they build components through the registry and use the protocols
DRIVERS = ("stack", "run", "offline", "sim")
DRIVER_EXCEPTIONS = frozenset(
    {("stack.map_update", "localization.scan_match"), ("stack.recovery", "localization.scan_match")}
)
#: the order of the table's sections; packages not listed follow in alphabetical order
ORDER = (*KERNEL, *COMPONENTS, "stack", "scene", "sim", "run", "recording", "offline", "experiments")
ORDER_LAST = ("analysis", "commands", "testing", "cli", "__main__", ROOT)
#: third-party modules left out of the table: numpy is imported by nearly every module
UNLISTED = frozenset({"numpy"})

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


# ----------------------------------------------------------------------------------------------- rules


def in_package(name: str, package: str) -> bool:
    """Is the module ``name`` the package ``package`` or inside it?"""
    return name == package or name.startswith(package + ".")


def top_package(name: str) -> str:
    """The first part of a module's name: the package folder it is in, or the flat module itself."""
    return name.split(".")[0]


def is_kernel(name: str) -> bool:
    """A kernel module, or the package's ``__init__`` (the version; it imports nothing)."""
    return name in KERNEL or name == ROOT


def is_component(name: str) -> bool:
    return top_package(name) in COMPONENTS


@dataclass(frozen=True)
class Rule:
    """A layer rule: for each module ``applies`` to, an import of a package module for which ``forbids``
    (importer, imported) is true breaks it, and so does an import of a third-party module in
    ``forbidden_third_party``."""

    name: str
    text: str
    applies: Callable[[str], bool]
    forbids: Callable[[str, str], bool]
    forbidden_third_party: frozenset[str] = frozenset()


def _component_forbids(src: str, dst: str) -> bool:
    if is_kernel(dst) or top_package(dst) == top_package(src):
        return False
    return (src, dst) not in COMPONENT_EXCEPTIONS


RULES: tuple[Rule, ...] = (
    Rule(
        "kernel",
        "the kernel ("
        + ", ".join(f"`{k}`" for k in KERNEL)
        + ", and the package's `__init__`) imports only the kernel",
        is_kernel,
        lambda src, dst: not is_kernel(dst),
    ),
    Rule(
        "components",
        "a component (" + ", ".join(f"`{c}/`" for c in COMPONENTS) + ") imports only the kernel and its own "
        "package; " + "; ".join(f"`{a}` also `{b}`" for a, b in sorted(COMPONENT_EXCEPTIONS)),
        is_component,
        _component_forbids,
    ),
    Rule(
        "stack",
        "`stack/` imports no simulator (`sim/`, pybullet), no `run/`, no `recording/`, no matplotlib",
        lambda src: in_package(src, "stack"),
        lambda src, dst: top_package(dst) in ("sim", "run", "recording"),
        frozenset({"pybullet", "matplotlib"}),
    ),
    Rule(
        "protocols",
        ", ".join(f"`{d}/`" for d in DRIVERS)
        + " import no component (components are built through the registry and driven through the protocols "
        "of `interfaces`); " + "; ".join(f"`{a}` also `{b}`" for a, b in sorted(DRIVER_EXCEPTIONS)),
        lambda src: top_package(src) in DRIVERS,
        lambda src, dst: is_component(dst) and (src, dst) not in DRIVER_EXCEPTIONS,
    ),
    Rule(
        "recording",
        "`recording/` (the log) imports only the kernel and itself: it knows the messages, not who sends them",
        lambda src: in_package(src, "recording"),
        lambda src, dst: not (is_kernel(dst) or in_package(dst, "recording")),
    ),
    Rule(
        "leaves",
        "no component and no kernel module imports `analysis/` or `sim/`",
        lambda src: is_component(src) or is_kernel(src),
        lambda src, dst: top_package(dst) in ("analysis", "sim"),
    ),
)


@dataclass(frozen=True)
class Violation:
    """A broken rule: which rule, the importing module, what it imports and where."""

    rule: str
    module: str
    target: str
    kind: str
    where: str

    def __str__(self) -> str:
        return f"{self.rule}: {self.module} imports {self.target} ({self.kind}, {self.where})"


def check_rules(modules: dict[str, Module], rules: Iterable[Rule] = RULES) -> list[Violation]:
    """Every import that breaks a rule, lazy and type-only imports included."""
    out = []
    for rule in rules:
        for name in sorted(modules):
            if not rule.applies(name):
                continue
            mod = modules[name]
            for imp in mod.internal:
                if rule.forbids(name, imp.target):
                    out.append(Violation(rule.name, name, imp.target, imp.kind, f"{mod.file}:{imp.line}"))
            for imp in mod.external:
                if imp.target in rule.forbidden_third_party:
                    out.append(Violation(rule.name, name, imp.target, imp.kind, f"{mod.file}:{imp.line}"))
    return out


def long_modules(modules: dict[str, Module], limit: int = MAX_LINES) -> list[tuple[str, int]]:
    """The modules over ``limit`` lines: (file, lines), longest first."""
    long = [(m.file, m.lines) for m in modules.values() if m.lines > limit]
    return sorted(long, key=lambda t: (-t[1], t[0]))


def unresolved(modules: dict[str, Module]) -> list[str]:
    """Imports of the package that name no module of it (a typo, a moved module)."""
    return [
        f"{name} imports {i.target} ({m.file}:{i.line})"
        for name, m in sorted(modules.items())
        for i in m.unresolved
    ]


#: names ``gridnav_bullet.<x>`` that are not modules: the registry's entry-point groups
ENTRY_POINT_GROUPS = frozenset({"localizer", "planner", "controller", "refiner"})


def stale_doc_paths(modules: dict[str, Module], docs: Iterable[Path], pkg: str = PACKAGE.name) -> list[str]:
    """Module paths named in the docs that do not exist, one "doc:line: name" each: a file
    ``gridnav_bullet/x/y.py`` (or ``x/y.py`` with ``x`` a folder of the package), or a dotted
    ``gridnav_bullet.x.y.name`` whose modules do not exist or whose last module binds no ``name``."""
    files = {m.file for m in modules.values()}
    folders = {
        m.name.split(".")[0] for m in modules.values() if m.path.name == "__init__.py" and m.name != ROOT
    }
    full_path = re.compile(rf"\b{re.escape(pkg)}/((?:[a-z_]+/)*[a-z_]+\.py)\b")
    short_path = re.compile(r"(?<![\w/.-])((?:[a-z_]+/)+[a-z_]+\.py)\b")
    dotted = re.compile(rf"\b{re.escape(pkg)}((?:\.[A-Za-z_]\w*)+)")
    out = []
    for doc in docs:
        for n, line in enumerate(doc.read_text(encoding="utf-8").splitlines(), 1):
            for m in full_path.finditer(line):
                if m.group(1) not in files:
                    out.append(f"{doc.name}:{n}: {m.group(0)}")
            for m in short_path.finditer(line):
                if m.group(1).split("/")[0] in folders and m.group(1) not in files:
                    out.append(f"{doc.name}:{n}: {m.group(0)}")
            for m in dotted.finditer(line):
                parts = m.group(1)[1:].split(".")
                known, rest = "", parts
                while rest and (f"{known}.{rest[0]}" if known else rest[0]) in modules:
                    known, rest = (f"{known}.{rest[0]}" if known else rest[0]), rest[1:]
                if not known:
                    ok = len(parts) == 1 and parts[0] in ENTRY_POINT_GROUPS | {"__version__"}
                else:
                    ok = not rest or _defines(modules[known], rest[0])
                if not ok:
                    out.append(f"{doc.name}:{n}: {m.group(0)}")
    return out


def _defines(mod: Module, name: str) -> bool:
    """Does a module bind ``name`` at its top level (a def, a class, an assignment or an import)?"""
    tree = ast.parse(mod.path.read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef) and node.name == name:
            return True
        if isinstance(node, ast.Import | ast.ImportFrom):
            if any((a.asname or a.name.split(".")[0]) == name for a in node.names):
                return True
        if isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(t, ast.Name) and t.id == name for t in targets):
                return True
    return False


def doc_files(repo: Path = REPO) -> list[Path]:
    """The docs whose module paths are checked: README.md and docs/*.md (the changelog is history)."""
    return [repo / "README.md", *sorted((repo / "docs").glob("*.md"))]


# ----------------------------------------------------------------------------------------------- the table


def _sort_key(name: str) -> tuple[int, int, str]:
    top = top_package(name)
    if top in ORDER:
        rank = ORDER.index(top)
    elif top in ORDER_LAST:
        rank = len(ORDER) + 1 + ORDER_LAST.index(top)
    else:
        rank = len(ORDER)
    # a package's __init__ first, then its modules
    return (rank, 0 if name == top else 1, name)


def display_name(mod: Module) -> str:
    """How the table names a module: ``grid.py``, ``stack/`` for a package's __init__, ``stack/navigator.py``."""
    if mod.path.name == "__init__.py":
        return "`__init__.py`" if mod.name == ROOT else f"`{mod.name.replace('.', '/')}/`"
    return f"`{mod.name.replace('.', '/')}.py`"


def _mark(kind: str) -> str:
    return {"top": "", "lazy": " (lazy)", "type": " (types)"}[kind]


def format_imports(mod: Module, pkg: str) -> str:
    """What a module imports inside the package, grouped: the kernel first, then one group per package,
    groups separated by "; "; a lazy import is marked "(lazy)", a type-only one "(types)"."""
    groups: dict[str, list[str]] = {}
    for target, kind in sorted(mod.imports().items()):
        shown = pkg if target == ROOT else target
        group = "" if is_kernel(target) else top_package(target)
        groups.setdefault(group, []).append(shown + _mark(kind))
    ordered = sorted(groups, key=lambda g: (g != "", _sort_key(g) if g else (0, 0, "")))
    return "; ".join(", ".join(groups[g]) for g in ordered) or "—"


def format_third_party(mod: Module) -> str:
    items = [t + _mark(k) for t, k in sorted(mod.third_party().items()) if t not in UNLISTED]
    return ", ".join(items) or "—"


def markdown(text: str) -> str:
    """reST inline markup of a docstring as Markdown: ``x`` -> `x`, :class:`~a.b.C` -> `C`, :mod:`.x` -> `.x`."""
    text = re.sub(r":[a-z]+:`~([^`]+)`", lambda m: f"`{m.group(1).rsplit('.', 1)[-1]}`", text)
    text = re.sub(r":[a-z]+:`([^`]+)`", r"`\1`", text)
    return re.sub(r"``([^`]+)``", r"`\1`", text)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def table(modules: dict[str, Module], pkg: str = PACKAGE.name, rules: Iterable[Rule] = RULES) -> str:
    """The generated block of the doc: the module table and the rules it is checked against."""
    lines = [
        "| module | role | imports inside the package | third-party |",
        "|---|---|---|---|",
    ]
    for name in sorted(modules, key=_sort_key):
        mod = modules[name]
        lines.append(
            f"| {display_name(mod)} | {_cell(markdown(mod.role)) or '—'} | {_cell(format_imports(mod, pkg))} "
            f"| {_cell(format_third_party(mod))} |"
        )
    lines += [
        "",
        "The rules the imports keep (each one a check of the tool and of "
        "`tests/suite/test_architecture.py`):",
        "",
    ]
    lines += [f"- {r.text};" for r in rules]
    lines += [
        "- no import circle among the package's modules, lazy and type-only imports included;",
        f"- no module over {MAX_LINES} lines.",
    ]
    return "\n".join(lines)


def _rows(block: str) -> dict[str, str]:
    rows = {}
    for line in block.splitlines():
        if line.startswith("| `"):
            rows[line.split("|")[1].strip()] = line
    return rows


def stale(doc_text: str, generated: str) -> str | None:
    """None when the doc's block equals ``generated``, else what differs, in one line."""
    if BEGIN not in doc_text or END not in doc_text:
        return f"the markers {BEGIN} / {END} are missing"
    current = doc_text.split(BEGIN, 1)[1].split(END, 1)[0].strip("\n")
    if current == generated:
        return None
    old, new = _rows(current), _rows(generated)
    missing = [k for k in new if k not in old]
    extra = [k for k in old if k not in new]
    changed = [k for k in new if k in old and old[k] != new[k]]
    parts = []
    if missing:
        parts.append("rows missing: " + ", ".join(missing))
    if extra:
        parts.append("rows of no module: " + ", ".join(extra))
    if changed:
        parts.append("rows out of date: " + ", ".join(changed))
    return "; ".join(parts) or "the text around the rows differs (rules, header or order)"


def write(doc_text: str, generated: str) -> str:
    """The doc with its block replaced by ``generated``."""
    head, rest = doc_text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{generated}\n{END}{tail}"


# ----------------------------------------------------------------------------------------------- command


def report(modules: dict[str, Module], rules: Iterable[Rule] = RULES) -> list[str]:
    """Every problem the checks find, one line each (empty when the package keeps every rule)."""
    problems = []
    for comp in circles(modules):
        problems.append("import circle: " + "; ".join(circle_path(modules, comp)))
    problems += [f"broken rule {v}" for v in check_rules(modules, rules)]
    problems += [f"unresolved import: {u}" for u in unresolved(modules)]
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--check", action="store_true", help="exit 1 when the doc's table is stale; write nothing"
    )
    parser.add_argument("--layers", action="store_true", help="print the rules and what breaks them")
    parser.add_argument(
        "--print", action="store_true", dest="print_table", help="print the table, write nothing"
    )
    parser.add_argument(
        "--package", type=Path, default=PACKAGE, help="the package folder (default: %(default)s)"
    )
    parser.add_argument(
        "--doc", type=Path, default=DOC, help="the doc with the markers (default: %(default)s)"
    )
    args = parser.parse_args(argv)

    modules = scan_package(args.package)
    generated = table(modules, args.package.name)
    status = 0
    if args.print_table:
        print(generated)
    elif args.check:
        why = stale(args.doc.read_text(encoding="utf-8"), generated)
        if why:
            print(f"{args.doc.name}: the module table is stale ({why}); run python tools/module_table.py")
            status = 1
    else:
        text = args.doc.read_text(encoding="utf-8")
        if BEGIN not in text or END not in text:
            print(f"{args.doc}: the markers {BEGIN} / {END} are missing")
            return 1
        new = write(text, generated)
        if new != text:
            args.doc.write_text(new, encoding="utf-8")
            print(f"wrote the module table of {args.doc.name} ({len(modules)} modules)")
    if args.layers:
        broken = {v.rule for v in check_rules(modules)}
        for rule in RULES:
            print(f"[{'broken' if rule.name in broken else 'kept'}] {rule.name}: {rule.text}")
        print(f"[{'broken' if circles(modules) else 'kept'}] circles: no import circle")
        print(f"[{'broken' if long_modules(modules) else 'kept'}] length: no module over {MAX_LINES} lines")
    problems = report(modules)
    if args.package.resolve() == PACKAGE:
        problems += [f"a doc names no module: {x}" for x in stale_doc_paths(modules, doc_files())]
    for p in problems:
        print(p)
    # the length limit is tests/suite/test_architecture.py's to enforce; here it is reported, so that --check
    # says only whether the table and the imports are right
    for f, n in long_modules(modules):
        print(f"warning: over {MAX_LINES} lines: {f} ({n} lines)")
    return 1 if problems or status else status


if __name__ == "__main__":
    sys.exit(main())
