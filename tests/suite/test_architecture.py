"""The package's architecture, checked from its imports (tools/module_table.py): the module table of
docs/architecture.md is current, no import circle (lazy and type-only imports included), every layer rule
kept, no module over 600 lines, no doc naming a module path that does not exist. Each check is also run on
a small synthetic package (or doc) that breaks it, so a check that cannot fail would fail here."""

from __future__ import annotations

import importlib.util
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _load_tool():
    spec = importlib.util.spec_from_file_location("module_table", REPO / "tools" / "module_table.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["module_table"] = module  # dataclasses resolve their module by name
    spec.loader.exec_module(module)
    return module


mt = _load_tool()
FIX = "regenerate with: python tools/module_table.py"


@pytest.fixture(scope="module")
def package():
    return mt.scan_package(mt.PACKAGE)


def make_package(root: Path, files: dict[str, str], name: str = "pkg") -> Path:
    """A package folder under ``root`` with the given files (relative path -> source); every folder gets an
    ``__init__.py`` unless one is given."""
    pkg = root / name
    for rel, text in files.items():
        path = pkg / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text), encoding="utf-8")
    for folder in [pkg, *(p for p in pkg.rglob("*") if p.is_dir())]:
        init = folder / "__init__.py"
        if not init.exists():
            init.write_text(f'"""The {folder.name} package."""\n', encoding="utf-8")
    return pkg


# ------------------------------------------------------------------------------------- the real package


def test_doc_table_is_current(package):
    doc = mt.DOC.read_text(encoding="utf-8")
    why = mt.stale(doc, mt.table(package))
    assert why is None, f"docs/architecture.md's module table is stale: {why}; {FIX}"


def test_no_import_circle(package):
    found = [" ; ".join(mt.circle_path(package, c)) for c in mt.circles(package)]
    assert not found, "import circles (lazy and type-only imports count):\n" + "\n".join(found)


@pytest.mark.parametrize("rule", mt.RULES, ids=lambda r: r.name)
def test_layer_rule(package, rule):
    broken = [str(v) for v in mt.check_rules(package, [rule])]
    assert not broken, f"rule: {rule.text}\n" + "\n".join(broken)


def test_no_module_over_600_lines(package):
    long = mt.long_modules(package, 600)
    assert not long, "modules over 600 lines: " + ", ".join(f"{f} ({n})" for f, n in long)


def test_every_import_of_the_package_resolves(package):
    assert not mt.unresolved(package)


def test_the_docs_name_only_modules_that_exist(package):
    stale = mt.stale_doc_paths(package, mt.doc_files())
    assert not stale, "module paths in the docs that do not exist:\n" + "\n".join(stale)


def test_every_module_has_a_role(package):
    """The table's role column is the docstring's first sentence: every module needs one."""
    missing = [m.file for m in package.values() if not m.role]
    assert not missing, "modules without a docstring: " + ", ".join(missing)


# ------------------------------------------------------------------------------------- the checks can fail


def test_the_scanner_sees_every_kind_of_import(tmp_path):
    pkg = make_package(
        tmp_path,
        {
            "core.py": '"""Core."""\n',
            "other.py": '"""Other."""\n',
            "sub/__init__.py": '"""Sub."""\nfrom .leaf import X\n',
            "sub/leaf.py": '"""Leaf."""\nX = 1\n',
            "user.py": """\
                '''User.'''
                from typing import TYPE_CHECKING

                import yaml
                from . import core
                from .sub import X
                from pkg.sub.leaf import X as Y

                if TYPE_CHECKING:
                    from .other import Thing
                else:
                    import scipy


                def f():
                    import matplotlib
                    from . import sub
                    from .sub import leaf
                """,
        },
    )
    user = mt.scan_package(pkg)["user"]
    assert user.imports() == {"core": "top", "sub": "top", "sub.leaf": "top", "other": "type"}
    assert user.third_party() == {"yaml": "top", "scipy": "top", "matplotlib": "lazy"}
    assert mt.format_imports(user, "pkg") == "core; other (types); sub, sub.leaf"


def test_a_two_module_circle_is_found(tmp_path):
    pkg = make_package(
        tmp_path,
        {
            "a.py": '"""A."""\nfrom .b import g\n',
            "b.py": '"""B."""\ndef g():\n    from .a import x\n',
            "c.py": '"""C, imports a: not in the circle."""\nfrom . import a\n',
        },
    )
    modules = mt.scan_package(pkg)
    assert mt.circles(modules) == [["a", "b"]]
    assert mt.circle_path(modules, ["a", "b"]) == ["a -> b (top, a.py:2)", "b -> a (lazy, b.py:3)"]
    assert mt.main(["--print", "--package", str(pkg)]) == 1


def test_a_type_only_circle_through_a_package_init_is_found(tmp_path):
    pkg = make_package(
        tmp_path,
        {
            "scene/__init__.py": '"""Scene."""\nfrom .loader import load\n',
            "scene/loader.py": '"""Loader."""\nfrom ..sim.events import E\ndef load(): ...\n',
            "sim/events.py": (
                '"""Events."""\nfrom typing import TYPE_CHECKING\nif TYPE_CHECKING:\n'
                "    from pkg.scene import Scene\nE = 1\n"
            ),
        },
    )
    modules = mt.scan_package(pkg)
    assert mt.circles(modules) == [["scene", "scene.loader", "sim.events"]]
    assert "sim.events -> scene (type, sim/events.py:4)" in mt.circle_path(modules, mt.circles(modules)[0])


def test_no_circle_without_one(tmp_path):
    pkg = make_package(tmp_path, {"a.py": '"""A."""\nfrom . import b\n', "b.py": '"""B."""\nimport pkg.c\n'})
    pkg.joinpath("c.py").write_text('"""C."""\n')
    assert mt.circles(mt.scan_package(pkg)) == []


def test_a_stale_table_is_named(tmp_path, capsys):
    pkg = make_package(tmp_path, {"a.py": '"""The a module."""\n', "b.py": '"""The b module."""\n'})
    doc = tmp_path / "architecture.md"
    doc.write_text(f"# Architecture\n\n{mt.BEGIN}\n{mt.END}\n\nprose after\n", encoding="utf-8")
    assert mt.main(["--check", "--package", str(pkg), "--doc", str(doc)]) == 1
    assert mt.main(["--package", str(pkg), "--doc", str(doc)]) == 0
    assert mt.main(["--check", "--package", str(pkg), "--doc", str(doc)]) == 0
    assert doc.read_text(encoding="utf-8").endswith(f"{mt.END}\n\nprose after\n")
    capsys.readouterr()

    pkg.joinpath("a.py").write_text('"""The a module."""\nfrom . import b\n')  # a new import
    pkg.joinpath("c.py").write_text('"""The c module."""\n')  # a new module
    assert mt.main(["--check", "--package", str(pkg), "--doc", str(doc)]) == 1
    out = capsys.readouterr().out.strip()
    assert len(out.splitlines()) == 1
    assert "rows missing: `c.py`" in out and "rows out of date: `a.py`" in out

    pkg.joinpath("c.py").unlink()
    pkg.joinpath("a.py").write_text('"""The a module."""\n')
    pkg.joinpath("b.py").write_text('"""The b module, with a better first sentence."""\n')
    assert "rows out of date: `b.py`" in mt.stale(
        doc.read_text(encoding="utf-8"), mt.table(mt.scan_package(pkg))
    )


def test_a_stale_module_path_in_a_doc_is_found(tmp_path):
    pkg = make_package(
        tmp_path,
        {
            "registry.py": '"""R."""\ndef register(): ...\n',
            "stack/navigator.py": '"""N."""\nclass Navigator: ...\n',
        },
    )
    doc = tmp_path / "page.md"
    doc.write_text(
        "kept: `pkg/stack/navigator.py`, `stack/navigator.py`, pkg.stack.navigator.Navigator,\n"
        "pkg.registry.register(), the entry-point group pkg.planner, `tests/test_x.py`.\n"
        "stale: `pkg/navigator.py`, `stack/runner.py`, pkg.runner, pkg.stack.navigator.Planner.\n",
        encoding="utf-8",
    )
    assert mt.stale_doc_paths(mt.scan_package(pkg), [doc], "pkg") == [
        "page.md:3: pkg/navigator.py",
        "page.md:3: stack/runner.py",
        "page.md:3: pkg.runner",
        "page.md:3: pkg.stack.navigator.Planner",
    ]


#: for each rule, a package that breaks it once (and keeps the others' own cases apart)
BREAKS = {
    "kernel": {"geometry.py": '"""G."""\nfrom .stack import navigator\n', "stack/navigator.py": '"""N."""\n'},
    "components": {
        "control/tunnel.py": '"""T."""\nfrom ..localization.scan_match import match\n',
        "control/robust_tunnel.py": '"""R, allowed."""\nfrom ..localization.scan_match import match\n',
        "localization/scan_match.py": '"""S."""\n',
    },
    "stack": {"stack/navigator.py": '"""N."""\ndef draw():\n    import matplotlib.pyplot\n'},
    "protocols": {
        "run/episode.py": '"""E."""\nfrom ..planning import lattice\n',
        "planning/lattice.py": '"""L."""\n',
    },
    "recording": {
        "recording/writer.py": '"""W."""\nfrom ..scene import Scene\n',
        "scene/__init__.py": '"""S."""\n',
    },
    "leaves": {
        "planning/lattice.py": '"""L."""\nfrom typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..sim import world\n',
        "sim/world.py": '"""W."""\n',
    },
}


@pytest.mark.parametrize("rule", mt.RULES, ids=lambda r: r.name)
def test_each_rule_can_fail(tmp_path, rule):
    modules = mt.scan_package(make_package(tmp_path, BREAKS[rule.name]))
    broken = mt.check_rules(modules, [rule])
    assert [v.rule for v in broken] == [rule.name], broken


def test_every_rule_has_a_breaking_case():
    assert set(BREAKS) == {r.name for r in mt.RULES}


def test_a_long_module_is_found(tmp_path):
    pkg = make_package(
        tmp_path, {"ok.py": '"""Ok."""\n' + "x = 1\n" * 599, "long.py": '"""L."""\n' + "x = 1\n" * 600}
    )
    assert mt.long_modules(mt.scan_package(pkg), 600) == [("long.py", 601)]


def test_first_sentence():
    assert (
        mt.first_sentence("Figures like the paper's Fig. 7 and 8. More.")
        == "Figures like the paper's Fig. 7 and 8."
    )
    assert (
        mt.first_sentence("One line,\nwrapped: e.g. this. Second.\n\nBody.")
        == "One line, wrapped: e.g. this."
    )
    assert mt.first_sentence("No full stop") == "No full stop"
    assert mt.first_sentence(None) == ""


def test_docstring_markup_becomes_markdown():
    assert mt.markdown("The :class:`~pkg.a.Scene` of :mod:`.loader`, ``x = 1``, :func:`run`.") == (
        "The `Scene` of `.loader`, `x = 1`, `run`."
    )
