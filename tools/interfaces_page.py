"""Write the reference part of docs/plugins.md from gridnav_bullet/interfaces.py and the registry.

The reference lists every message (a frozen dataclass) with each field's type, unit, default and meaning
(from the ``Fields:`` section of its docstring), the types the protocols use (``Pose2``, ``OccupancyGrid``),
the type aliases, constants and functions of interfaces.py, the typed planning failures, the protocol of
each component kind with its optional capabilities, the factory signature and the registry's entry-point
groups. Only the text between the page's two markers is written; the guide around it is edited by hand.

    python tools/interfaces_page.py           # rewrite the reference in docs/plugins.md
    python tools/interfaces_page.py --check   # exit 1 when the page is not what this script writes

Stdlib and the package only. A field without a ``name [unit]: meaning`` entry is an error, so the page
cannot be written with a field left out.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import re
import sys
import typing
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script from a checkout
    sys.path.insert(0, str(ROOT))

from gridnav_bullet import grid, interfaces, registry  # noqa: E402
from gridnav_bullet.geometry import Pose2  # noqa: E402

PAGE = ROOT / "docs" / "plugins.md"
BEGIN = (
    "<!-- BEGIN generated reference: tools/interfaces_page.py writes what follows; do not edit by hand -->"
)
END = "<!-- END generated reference -->"

#: one entry of a ``Fields:`` section: "name [unit]: meaning", continued on lines indented further
_ENTRY = re.compile(r"^(\w+) \[([^\]]+)\]: (.*)$")


class PageError(Exception):
    """The interfaces cannot be rendered: a field without its entry, an entry without its field."""


# ----------------------------------------------------------------------------------------------------------
# Reading docstrings and signatures
# ----------------------------------------------------------------------------------------------------------


def _md(text: str) -> str:
    """reST inline markup as Markdown: ``x`` -> `x`, :class:`~a.b.C` -> `C`, :meth:`a.b` -> `a.b`."""
    text = re.sub(r":\w+:`~[\w.]*?(\w+)`", r"`\1`", text)
    text = re.sub(r":\w+:`([^`]+)`", r"`\1`", text)
    return text.replace("``", "`")


def _split_doc(obj: Any) -> tuple[str, list[str]]:
    """(the docstring before its ``Fields:`` line, the section's lines, dedented)."""
    doc = inspect.cleandoc(obj.__doc__ or "")
    head, sep, rest = doc.partition("\nFields:\n")
    if not sep:
        return doc, []
    return head.strip(), inspect.cleandoc(rest).splitlines()


def paragraph(text: str) -> str:
    """A docstring's text as Markdown paragraphs (lines joined, blank lines kept)."""
    paras = [" ".join(p.split()) for p in re.split(r"\n\s*\n", text.strip()) if p.strip()]
    return "\n\n".join(_md(p) for p in paras)


def field_docs(cls: type) -> dict[str, tuple[str, str]]:
    """{field: (unit, meaning)} from the ``Fields:`` section of ``cls``'s docstring; PageError when a public
    field has no entry, an entry names no field, or an entry's unit or meaning is empty."""
    _, lines = _split_doc(cls)
    entries: dict[str, list[str]] = {}
    current: str | None = None
    for line in lines:
        m = _ENTRY.match(line)
        if m:
            current = m.group(1)
            entries[current] = [m.group(2).strip(), m.group(3).strip()]
        elif current is not None and line.startswith(" ") and line.strip():
            entries[current][1] += " " + line.strip()
        elif line.strip():
            raise PageError(f"{cls.__name__}: cannot read the Fields: line {line!r}")
    names = [f.name for f in dataclasses.fields(cls) if not f.name.startswith("_")]
    missing = [n for n in names if n not in entries]
    if missing:
        raise PageError(
            f"{cls.__name__}: no 'name [unit]: meaning' entry under Fields: for {', '.join(missing)}"
        )
    extra = [n for n in entries if n not in names]
    if extra:
        raise PageError(f"{cls.__name__}: Fields: names {', '.join(extra)}, which it does not have")
    for name, (unit, text) in entries.items():
        if not unit or not text:
            raise PageError(f"{cls.__name__}.{name}: the entry needs a unit ('-' for none) and a meaning")
    return {n: (entries[n][0], entries[n][1]) for n in names}


def _annotation(a: Any) -> str:
    if a is inspect.Parameter.empty:
        return ""
    if isinstance(a, str):
        return a
    return inspect.formatannotation(a)


def signature(fn: Any, name: str | None = None) -> str:
    """``name(a: T, b: U = 1) -> R`` with the annotations as written (``self`` left out)."""
    sig = inspect.signature(fn)
    parts: list[str] = []
    star_done = False
    for p in sig.parameters.values():
        if p.name == "self":
            continue
        if p.kind is p.KEYWORD_ONLY and not star_done:
            parts.append("*")
            star_done = True
        if p.kind is p.VAR_POSITIONAL:
            star_done = True
        text = ("*" if p.kind is p.VAR_POSITIONAL else "**" if p.kind is p.VAR_KEYWORD else "") + p.name
        ann = _annotation(p.annotation)
        if ann:
            text += f": {ann}"
        if p.default is not p.empty:
            text += f" = {p.default!r}" if ann else f"={p.default!r}"
        parts.append(text)
    ret = _annotation(sig.return_annotation)
    return f"{name or fn.__name__}({', '.join(parts)})" + (f" -> {ret}" if ret else "")


def _default(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        return repr(f.default)
    if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        value = f.default_factory()  # type: ignore[misc]
        shape = getattr(value, "shape", None)
        if shape is not None:
            return f"zeros({tuple(shape)})" if not value.any() else "an array"
        return repr(value)
    return "required"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _doc_first(obj: Any, where: str) -> str:
    """The first paragraph of ``obj``'s docstring; PageError when it has none."""
    doc = inspect.cleandoc(obj.__doc__ or "")
    if not doc:
        raise PageError(f"{where} has no docstring")
    return paragraph(doc.split("\n\n")[0])


# ----------------------------------------------------------------------------------------------------------
# Sections
# ----------------------------------------------------------------------------------------------------------


def message_section(cls: type, level: str = "###") -> list[str]:
    docs = field_docs(cls)
    head, _ = _split_doc(cls)
    frozen = "frozen dataclass" if cls.__dataclass_params__.frozen else "dataclass"  # type: ignore[attr-defined]
    out = [f"{level} `{cls.__name__}`", "", f"*{frozen}, `{cls.__module__}`.* {paragraph(head)}", ""]
    out += ["| field | type | unit | default | meaning |", "|---|---|---|---|---|"]
    for f in dataclasses.fields(cls):
        if f.name.startswith("_"):
            continue
        unit, text = docs[f.name]
        out.append(
            f"| `{f.name}` | `{_cell(_annotation(f.type))}` | {_cell(unit)} | `{_cell(_default(f))}` "
            f"| {_cell(_md(text))} |"
        )
    members = []
    for name, value in vars(cls).items():
        if name.startswith("_") or name in {f.name for f in dataclasses.fields(cls)}:
            continue
        where = f"{cls.__name__}.{name}"
        if isinstance(value, property):
            ret = _annotation(inspect.signature(value.fget).return_annotation)
            members.append(f"- `{name}` (property) -> `{ret}`: {_doc_first(value.fget, where)}")
        elif isinstance(value, staticmethod):
            members.append(
                f"- `{signature(value.__func__, name)}` (static): {_doc_first(value.__func__, where)}"
            )
        elif inspect.isfunction(value):
            members.append(f"- `{signature(value, name)}`: {_doc_first(value, where)}")
    if members:
        out += ["", *members]
    return [*out, ""]


def _module_assignments(module: Any) -> list[tuple[str, str]]:
    """(name, its ``#:`` comment) of the module's top-level assignments that have one, in source order."""
    source = inspect.getsource(module)
    lines = source.splitlines()
    out = []
    for node in ast.parse(source).body:
        target = None
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            target = node.targets[0].id
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            target = node.target.id
        if target is None:
            continue
        comment, k = [], node.lineno - 2
        while k >= 0 and lines[k].startswith("#:"):
            comment.insert(0, lines[k][2:].strip())
            k -= 1
        out.append((target, " ".join(comment)))
    return out


def aliases_and_constants(module: Any) -> list[str]:
    aliases, constants = [], []
    for name, comment in _module_assignments(module):
        value = getattr(module, name)
        if typing.get_origin(value) is typing.Literal:
            values = ", ".join(f"`{v!r}`" for v in typing.get_args(value))
            aliases.append(f"- `{name}`: one of {values}.")
        elif isinstance(value, (int, float, str)):
            constants.append(f"- `{name} = {value!r}`: {_md(comment)}")
    out = ["### Type aliases", "", *aliases, ""] if aliases else []
    if constants:
        out += ["### Constants", "", *constants, ""]
    functions = [
        f for f in vars(module).values() if inspect.isfunction(f) and f.__module__ == module.__name__
    ]
    if functions:
        out += ["### Functions", ""]
        out += [f"- `{signature(f)}`: {paragraph(inspect.cleandoc(f.__doc__ or ''))}" for f in functions]
        out.append("")
    return out


def failures_section(module: Any) -> list[str]:
    errors = [
        c
        for c in vars(module).values()
        if inspect.isclass(c) and issubclass(c, Exception) and c.__module__ == module.__name__
    ]
    out = ["## Typed failures", ""]
    out.append(
        "A planner raises these; the navigator turns each into the run's outcome (`outcome`) and its reason "
        "(the message)."
    )
    out.append("")
    for c in errors:
        base = c.__bases__[0].__name__
        ctor = signature(c.__init__, c.__name__).removesuffix(" -> None")
        ctor = ctor if "__init__" in vars(c) else ""
        line = f"- `{c.__name__}` ({base}; outcome `{c.outcome}`): {paragraph(inspect.cleandoc(c.__doc__ or ''))}"
        out.append(line + (f" Raised as `{ctor}`." if ctor else ""))
    return [*out, ""]


def protocol_lines(proto: type, indent: str = "") -> list[str]:
    """One bullet per method of ``proto``: its signature and docstring."""
    out = []
    for name, value in vars(proto).items():
        if name.startswith("_") and name != "__call__" or not inspect.isfunction(value):
            continue
        sig = signature(value, name)
        out.append(f"{indent}- `{sig}`: {_doc_first(value, f'{proto.__name__}.{name}')}")
    return out


def protocols_section() -> list[str]:
    out = ["## Protocols", ""]
    out.append(
        "Every protocol is `typing.runtime_checkable`: the navigator tests a component with `isinstance`, so "
        "a component implements one by having its methods; no base class is needed. An optional capability "
        "is used only when the component has it."
    )
    out.append("")
    for kind in registry.KINDS:
        proto = interfaces.KIND_PROTOCOLS[kind]
        out += [f"### {kind}: `{proto.__name__}`", "", paragraph(inspect.cleandoc(proto.__doc__ or "")), ""]
        out += protocol_lines(proto)
        caps = interfaces.KIND_CAPABILITIES[kind]
        if caps:
            out += ["", "Optional capabilities:", ""]
            for cap in caps:
                text = paragraph(inspect.cleandoc(cap.__doc__ or "")).removeprefix("Optional: ")
                out.append(f"- `{cap.__name__}`: {text}")
                out += protocol_lines(cap, "  ")
        out.append("")
    return out


def registry_section() -> list[str]:
    factory = interfaces.ComponentFactory
    out = ["## Factories and the registry", ""]
    out.append(f"`{factory.__name__}`: " + paragraph(inspect.cleandoc(factory.__doc__ or "")))
    out += [
        "",
        "```python",
        f"def make_x{signature(factory.__call__).removeprefix('__call__')}",
        "```",
        "",
    ]
    out += ["| kind | entry-point group | protocol | built-in types (names a plugin cannot take) |"]
    out += ["|---|---|---|---|"]
    for kind in registry.KINDS:
        builtin = ", ".join(f"`{n}`" for n in registry.builtin_names(kind))
        proto = interfaces.KIND_PROTOCOLS[kind].__name__
        out.append(f"| {kind} | `gridnav_bullet.{kind}` | `{proto}` | {builtin} |")
    out.append("")
    for fn in (registry.register, registry.check_params):
        out.append(f"- `registry.{signature(fn)}`: {paragraph(inspect.cleandoc(fn.__doc__ or ''))}")
    out.append(f"- `registry.ANY_PARAMS`: {_md(dict(_module_assignments(registry)).get('ANY_PARAMS', ''))}")
    return [*out, ""]


def render() -> str:
    """The generated reference (between the markers, without them)."""
    out = ["## Reference", ""]
    about = inspect.cleandoc(interfaces.__doc__ or "").split("\n\n")[1]
    out.append(
        "Generated from `gridnav_bullet/interfaces.py` and `gridnav_bullet/registry.py` by "
        "`tools/interfaces_page.py`. "
        + paragraph(about.replace("This module", "`gridnav_bullet.interfaces`"))
    )
    out += ["", "### Types the messages and protocols use", ""]
    for cls in (Pose2, grid.OccupancyGrid):
        out += message_section(cls, "####")
    out += ["## Messages", ""]
    for value in vars(interfaces).values():
        if (
            inspect.isclass(value)
            and dataclasses.is_dataclass(value)
            and value.__module__ == interfaces.__name__
        ):
            out += message_section(value)
    out += aliases_and_constants(interfaces)
    out += failures_section(interfaces)
    out += protocols_section()
    out += registry_section()
    return "\n".join(out).rstrip() + "\n"


# ----------------------------------------------------------------------------------------------------------
# The page
# ----------------------------------------------------------------------------------------------------------


def page_with(text: str, reference: str) -> str:
    """``text`` (the page) with its generated part replaced by ``reference``."""
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise PageError(f"the page lacks the markers {BEGIN!r} ... {END!r}")
    return text[: start + len(BEGIN)] + "\n" + reference + text[end:]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--check", action="store_true", help="exit 1 when the page differs from what is generated"
    )
    ap.add_argument("--page", type=Path, default=PAGE, help="the page (default: docs/plugins.md)")
    args = ap.parse_args(argv)
    try:
        current = args.page.read_text(encoding="utf-8")
        wanted = page_with(current, render())
    except (OSError, PageError) as exc:
        print(f"interfaces_page: error: {exc}", file=sys.stderr)
        return 2
    if args.check:
        if current != wanted:
            print(
                f"interfaces_page: {args.page} is stale: run python tools/interfaces_page.py",
                file=sys.stderr,
            )
            return 1
        return 0
    if current != wanted:
        args.page.write_text(wanted, encoding="utf-8")
        print(f"wrote {args.page}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
