"""No test module imports another test module or conftest.py: what several modules share lives in
tests/helpers/ (on sys.path through pyproject.toml's ``pythonpath``), fixtures in tests/conftest.py. The
check reads every Python file under tests/ with ``ast`` (imports inside functions included)."""

from __future__ import annotations

import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]


def _is_test_module(name: str) -> bool:
    """A dotted module name that names a test module, conftest or the tests folder as a package."""
    parts = name.split(".")
    return parts[0] == "tests" or any(p.startswith("test_") or p == "conftest" for p in parts)


def cross_imports(root: Path) -> list[str]:
    """Every import of a test module (``test_*``), of conftest or of the ``tests`` package in the Python
    files under ``root``, as "path:line: module"."""
    found = []
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = "." * node.level + (node.module or "")
                names = [base] if node.module and _is_test_module(node.module) else []
                names += [f"{base}.{alias.name}".replace("..", ".") for alias in node.names]
            else:
                continue
            for name in names:
                if _is_test_module(name.lstrip(".")):
                    found.append(f"{path.relative_to(root)}:{node.lineno}: {name}")
    return sorted(set(found))


def test_no_test_module_imports_another_test_module() -> None:
    assert cross_imports(TESTS) == []


def test_the_check_finds_every_form_of_such_an_import(tmp_path: Path) -> None:
    (tmp_path / "part").mkdir()
    (tmp_path / "part" / "test_a.py").write_text(
        "import test_b\n"
        "from test_c import helper\n"
        "from conftest import shared\n"
        "from . import test_d\n"
        "from .test_e import thing\n"
        "from tests.part.test_f import other\n"
        "def late():\n"
        "    import part.test_g as g\n"
        "from helpers.unicycle import drive\n"
        "import testing_tools\n",
        encoding="utf-8",
    )
    got = sorted(line.split(": ", 1)[1] for line in cross_imports(tmp_path))
    assert got == [
        ".test_d",
        ".test_e",
        ".test_e.thing",
        "conftest",
        "conftest.shared",
        "part.test_g",
        "test_b",
        "test_c",
        "test_c.helper",
        "tests.part.test_f",
        "tests.part.test_f.other",
    ]
