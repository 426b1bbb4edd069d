"""docs/plugins.md, the contract for component authors, is generated from interfaces.py: it must be what
tools/interfaces_page.py writes today (a changed field, unit or protocol makes this fail until the page is
rewritten), every message field must have its unit and meaning, and the page covers every message,
protocol, capability and entry-point group."""

from __future__ import annotations

import dataclasses
import importlib.util
import inspect
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gridnav_bullet import interfaces, registry

REPO = Path(__file__).resolve().parents[2]
TOOL = REPO / "tools" / "interfaces_page.py"
PAGE = REPO / "docs" / "plugins.md"


def load_tool():
    spec = importlib.util.spec_from_file_location("interfaces_page", TOOL)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


tool = load_tool()


def messages() -> list[type]:
    return [
        c
        for c in vars(interfaces).values()
        if inspect.isclass(c) and dataclasses.is_dataclass(c) and c.__module__ == interfaces.__name__
    ]


def test_the_page_is_what_the_tool_writes() -> None:
    text = PAGE.read_text(encoding="utf-8")
    assert tool.page_with(text, tool.render()) == text, (
        "docs/plugins.md is stale: run python tools/interfaces_page.py"
    )


def test_check_fails_on_a_stale_page_and_passes_on_a_fresh_one(tmp_path: Path) -> None:
    page = tmp_path / "plugins.md"
    page.write_text(
        PAGE.read_text(encoding="utf-8").replace("| `stamp` | `float` | s |", "| `stamp` | `float` | ms |")
    )
    cmd = [sys.executable, str(TOOL), "--check", "--page", str(page)]
    stale = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert stale.returncode == 1 and "is stale" in stale.stderr
    subprocess.run(
        [sys.executable, str(TOOL), "--page", str(page)], check=True, capture_output=True, timeout=120
    )
    assert subprocess.run(cmd, capture_output=True, text=True, timeout=120).returncode == 0
    assert page.read_text(encoding="utf-8") == PAGE.read_text(encoding="utf-8")


@pytest.mark.parametrize("cls", messages(), ids=lambda c: c.__name__)
def test_every_field_of_every_message_has_a_unit_and_a_meaning(cls: type) -> None:
    docs = tool.field_docs(cls)
    assert list(docs) == [f.name for f in dataclasses.fields(cls) if not f.name.startswith("_")]
    page = PAGE.read_text(encoding="utf-8")
    for name, (unit, _) in docs.items():
        assert f"| `{name}` |" in page and unit


def test_a_field_without_its_entry_cannot_be_rendered() -> None:
    @dataclasses.dataclass(frozen=True)
    class Half:
        """A message.

        Fields:
            a [m]: documented.
        """

        a: float
        b: float

    with pytest.raises(tool.PageError, match="Half: no 'name \\[unit\\]: meaning' entry under Fields: for b"):
        tool.field_docs(Half)

    @dataclasses.dataclass(frozen=True)
    class Stale:
        """A message.

        Fields:
            a [m]: documented.
            gone [s]: a field it no longer has.
        """

        a: float

    with pytest.raises(tool.PageError, match="Stale: Fields: names gone"):
        tool.field_docs(Stale)


def test_the_page_covers_every_message_protocol_capability_and_group() -> None:
    page = PAGE.read_text(encoding="utf-8")
    for cls in messages():
        assert f"### `{cls.__name__}`" in page
    protocols = [
        c
        for c in vars(interfaces).values()
        if inspect.isclass(c) and getattr(c, "_is_protocol", False) and c.__module__ == interfaces.__name__
    ]
    optional = {c for c in protocols if (c.__doc__ or "").startswith("Optional:")}
    listed = [cap for caps in interfaces.KIND_CAPABILITIES.values() for cap in caps]
    assert sorted(c.__name__ for c in listed) == sorted(c.__name__ for c in optional)  # each once
    assert tuple(interfaces.KIND_PROTOCOLS) == registry.KINDS
    for proto in protocols:
        assert f"`{proto.__name__}`" in page
        for name, fn in vars(proto).items():
            if inspect.isfunction(fn) and (not name.startswith("_") or name == "__call__"):
                assert fn.__doc__, f"{proto.__name__}.{name} has no docstring"
    for kind in registry.KINDS:
        assert f"`gridnav_bullet.{kind}`" in page
    assert "def make_x(params: Mapping[str, Any], ctx: ComponentContext) -> Any" in page
    assert "PlanningError" in page and "NoPathFound" in page


@pytest.mark.parametrize("kind", registry.KINDS)
def test_every_builtin_implements_its_kinds_protocol(kind: str) -> None:
    ctx = interfaces.ComponentContext(rng=np.random.default_rng(0))
    for name in registry.builtin_names(kind):
        component = registry.create(kind, {"type": name}, ctx)
        assert isinstance(component, interfaces.KIND_PROTOCOLS[kind]), f"{kind} {name}"
        assert isinstance(registry.factory(kind, name), interfaces.ComponentFactory)
