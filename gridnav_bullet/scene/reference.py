"""The parameter reference, read from the code: every value a scene can set, with its type, default, bounds
and one line of doc, rendered as docs/parameters.md (``gridnav params`` writes it, ``--check`` says whether
it is stale).

Where each column comes from:

- name: the dotted key a scene file (or ``--set``) writes, e.g. ``safety.margin``,
  ``localizer.motion.alpha1``, ``events[].at_time``; a nested dataclass is flattened under its field's name,
  a list of dataclasses under ``name[]``.
- type: the field's annotation in the scene's words (float, int, bool, str, list[float], float or null,
  {a, b} for a Literal).
- default: the dataclass default (a nested dataclass's default instance gives its fields' defaults).
- bounds: the messages of the ``require(condition, "field", "message")`` calls in the class's (and its
  bases') ``__post_init__`` (:func:`~gridnav_bullet.scene.paramdoc.field_bounds`).
- doc: the class docstring's "name (unit): text" piece for the field
  (:func:`~gridnav_bullet.scene.paramdoc.field_docs`). :func:`missing_docs` lists the fields without one (a
  test keeps it empty): a new field needs a piece in its class docstring.

The sections are :data:`SECTIONS`, in the page's order. A new scene section is one entry there:
``Section("recovery[]", "gridnav_bullet.stack.recovery:RECOVERY_PARAMS", "the recoveries, in order")``, where the
``"module:attribute"`` names either one parameter dataclass (one table) or a mapping {type name: dataclass}
(one table per type, chosen by the entry's ``type`` key, as for the components), imported only when the
page is built. A field whose dotted name is a section's key (``world``, ``robot.drive``, ``events[]`` for
a list) is one row that links to that section. Component sections come from the registry's built-in table: each type's parameter
dataclass is the first argument of the ``parse_params(Class, ...)`` call in its factory.

The stacks (scene.py ``STACKS``) and localizer presets (``LOCALIZER_PRESETS``) are listed as the dotted
values they set.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import re
import textwrap
import types
import typing
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from ..registry import KINDS, builtin_names, factory
from .paramdoc import callee, field_bounds, field_docs

#: how to regenerate the page (written into its header)
COMMAND = "gridnav params"


@dataclass(frozen=True)
class Param:
    """One row of the reference. name: the dotted key in a scene; type, default, bounds, doc: the table's
    text (bounds "" when the class states none); owner: the dataclass that declares the field; link: the
    section key this row points to ("" for a plain value)."""

    name: str
    type: str
    default: str
    bounds: str
    doc: str
    owner: type
    link: str = ""


@dataclass(frozen=True)
class Section:
    """One part of the page. key: the dotted prefix of its names ("" for the scene's top level, "safety",
    "events[]"). params: "module:attribute" naming a parameter dataclass or a {type name: dataclass} mapping,
    or a function returning either. intro: a sentence under its heading."""

    key: str
    params: str | Callable[[], type | Mapping[str, type]]
    intro: str = ""

    def resolve(self) -> dict[str, type]:
        """{type name: dataclass}; the one entry of a plain section is named ""."""
        found = self.params() if callable(self.params) else _import(self.params)
        return dict(found) if isinstance(found, Mapping) else {"": found}


def _import(spec: str) -> Any:
    module, _, attr = spec.partition(":")
    return getattr(importlib.import_module(module), attr)


def component_params(kind: str) -> dict[str, type]:
    """{type name: parameter dataclass} of every built-in component of ``kind``, in the registry's order."""
    return {name: factory_params(factory(kind, name)) for name in builtin_names(kind)}


def factory_params(make: Callable[..., Any]) -> type:
    """The dataclass a registry factory parses its parameters into: the first argument of its
    ``parse_params(Class, ...)`` call, looked up in the factory's module."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(make)))
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and callee(node) == "parse_params" and node.args:
            cls = make.__globals__.get(ast.unparse(node.args[0]).split(".")[0])
            for part in ast.unparse(node.args[0]).split(".")[1:]:
                cls = getattr(cls, part)
            if dataclasses.is_dataclass(cls):
                return cls
    raise LookupError(f"{make.__module__}.{make.__qualname__} calls no parse_params(Class, ...)")


SECTIONS: tuple[Section, ...] = (
    Section("", "gridnav_bullet.scene.schema:SceneBody", "The scene file's top-level keys."),
    Section("world", "gridnav_bullet.scene.schema:WorldSpec", "What the simulated world holds."),
    Section("prior", "gridnav_bullet.scene.schema:PriorSpec", "The map the robot is given."),
    Section(
        "prior.noise", "gridnav_bullet.scene.prior:PriorNoise", "How the given map differs from the world."
    ),
    Section("rates", "gridnav_bullet.scene.schema:RatesSpec", "Loop rates."),
    Section("robot", "gridnav_bullet.scene.schema:RobotSpec", "The robot's body, drive and lidar."),
    Section("robot.drive", "gridnav_bullet.robot_params:DriveParams", "Drive limits and wheel odometry."),
    Section("robot.lidar", "gridnav_bullet.robot_params:LidarParams", "The simulated lidar."),
    Section("events[]", "gridnav_bullet.scene.schema:EventSpec", "Scheduled obstacles and faults, a list."),
    Section(
        "safety", "gridnav_bullet.stack.safety:SafetyParams", "The safety monitor, the same for every stack."
    ),
    Section(
        "recovery",
        "gridnav_bullet.stack.recovery:RECOVERY_PARAMS",
        "The recoveries, by name: `recovery: [name, {name: {param: value}}, ...]` in order (docs/scenes.md).",
    ),
    *(
        Section(kind, partial(component_params, kind), f"`{kind}: {{type: NAME, ...}}`, by type.")
        for kind in KINDS
    ),
)


# ----------------------------------------------------------------------------------------------------------
# The walk
# ----------------------------------------------------------------------------------------------------------


def walk(sections: tuple[Section, ...] = SECTIONS) -> Iterator[tuple[Section, str, type, list[Param]]]:
    """(section, type name, dataclass, rows) for every table of the page, in order."""
    keys = {s.key for s in sections}
    for section in sections:
        for type_name, cls in section.resolve().items():
            yield section, type_name, cls, list(params_of(cls, section.key, keys))


def params_of(
    cls: type, prefix: str = "", sections: set[str] | frozenset[str] = frozenset()
) -> Iterator[Param]:
    """The rows of dataclass ``cls`` under the dotted ``prefix``; a field whose name is in ``sections`` is
    one row linking there, a nested dataclass (or a list of them) is flattened after its own row."""
    yield from _rows(cls, prefix, _default_instance(cls), sections)


def _rows(cls: type, prefix: str, instance: Any, sections: set[str] | frozenset[str]) -> Iterator[Param]:
    hints = typing.get_type_hints(cls)
    docs, bounds = field_docs(cls), field_bounds(cls)
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        name = f"{prefix}.{f.name}" if prefix else f.name
        tp = hints[f.name]
        value = _field_default(f, instance)
        item = _list_item(tp)
        link = name if name in sections else f"{name}[]" if f"{name}[]" in sections else ""
        owner = next(k for k in cls.__mro__ if f.name in k.__dict__.get("__annotations__", {}))
        common = {"doc": docs.get(f.name, ""), "bounds": bounds.get(f.name, ""), "owner": owner}
        if link:
            yield Param(name, type_name(tp), "", link=link, **common)
        elif dataclasses.is_dataclass(tp):
            yield Param(name, "mapping", "", **common)
            yield from _rows(tp, name, value, sections)  # type: ignore[arg-type]
        elif item is not None:
            yield Param(name, "list[mapping]", format_value(value), **common)
            yield from _rows(item, f"{name}[]", _default_instance(item), sections)
        else:
            yield Param(name, type_name(tp), format_value(value), **common)


_REQUIRED = object()


def _default_instance(cls: type) -> Any:
    try:
        return cls()
    except (TypeError, ValueError):  # required fields (a scene's name, an event's type)
        return None


def _field_default(f: dataclasses.Field[Any], instance: Any) -> Any:
    if instance is not None:
        return getattr(instance, f.name)
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return _REQUIRED


def _list_item(tp: Any) -> type | None:
    """The dataclass of a ``tuple[Class, ...]`` annotation, else None."""
    args = typing.get_args(tp)
    if typing.get_origin(tp) is tuple and len(args) == 2 and args[1] is Ellipsis:
        return args[0] if dataclasses.is_dataclass(args[0]) else None
    return None


def type_name(tp: Any) -> str:
    """An annotation in a scene's words: float, list[float], [float, float], float or null, {a, b}."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is type(None):
        return "null"
    if tp in (bool, int, float, str):
        return tp.__name__
    if origin is typing.Literal:
        return "{" + ", ".join(str(a) for a in args) + "}"
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"list[{type_name(args[0])}]"
        return "[" + ", ".join(type_name(a) for a in args) + "]"
    if origin in (typing.Union, types.UnionType):
        names = [type_name(a) for a in args if a is not type(None)]
        return " or ".join(names + (["null"] if type(None) in args else []))
    if dataclasses.is_dataclass(tp) or origin is dict or tp is dict:
        return "mapping"
    return "any"


def format_value(value: Any) -> str:
    """A default as a scene writes it: true, null, 0.05, "paper", [0.0, 0.0], {}."""
    if value is _REQUIRED:
        return "required"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        text = repr(value)
        return text if len(text) <= 8 else f"{value:.6g}"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {format_value(v)}" for k, v in value.items()) + "}"
    return str(value)


def flatten(values: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """{dotted name: value} of a nested mapping (a stack or a preset)."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, Mapping):
            out.update(flatten(value, name))
        else:
            out[name] = value
    return out


def is_value(p: Param) -> bool:
    """A row that holds a value itself, not a link to a section or the group row of a mapping or list."""
    return not p.link and "mapping" not in p.type


def stack_counts(tables: list[tuple[Section, str, type, list[Param]]]) -> dict[str, int]:
    """{stack: how many values a scene of that stack can set}: every section's values and those of the
    stack's component types."""
    from .presets import STACKS

    shared = sum(is_value(p) for s, _, _, rows in tables if s.key not in KINDS for p in rows)
    per_type = {(s.key, t): sum(map(is_value, rows)) for s, t, _, rows in tables if s.key in KINDS}
    return {
        name: shared + sum(per_type.get((kind, stack[kind]["type"]), 0) for kind in KINDS if kind in stack)
        for name, stack in STACKS.items()
    }


def missing_docs(sections: tuple[Section, ...] = SECTIONS) -> list[str]:
    """The dotted names with no doc piece, each with the class whose docstring needs it ("Class.field")."""
    missing = (
        f"{p.name} ({p.owner.__name__}.{p.name.rsplit('.', 1)[-1]})"
        for *_, rows in walk(sections)
        for p in rows
        if not p.doc
    )
    return list(dict.fromkeys(missing))


# ----------------------------------------------------------------------------------------------------------
# The page
# ----------------------------------------------------------------------------------------------------------

_COLUMNS = "| name | type | default | bounds | description |\n|---|---|---|---|---|"


def anchor(key: str) -> str:
    """The page's anchor of a section key ("robot.drive" -> "robot-drive", "" -> "top-level")."""
    return re.sub(r"[^a-z0-9]+", "-", key.lower()).strip("-") or "top-level"


def _source(cls: type) -> str:
    return cls.__module__.replace(".", "/") + ".py"


def _cell(text: str) -> str:
    """Prose as a markdown table cell: reST's double backticks as code, pipes and tag-like ``<`` escaped."""
    return re.sub(r"<(?=[A-Za-z/!])", "&lt;", text.replace("``", "`")).replace("|", "\\|")


def _row(p: Param) -> str:
    default = f"see [{p.link}](#{anchor(p.link)})" if p.link else f"`{p.default}`" if p.default else ""
    return f"| `{p.name}` | {_cell(p.type)} | {default} | {_cell(p.bounds)} | {_cell(p.doc)} |"


def _matrix(columns: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """A table of dotted names (rows) by layer (columns), each cell the value the layer sets."""
    flat = {col: flatten(values) for col, values in columns.items()}
    names = list(dict.fromkeys(k for values in flat.values() for k in values))
    lines = ["| name | " + " | ".join(f"`{c}`" for c in flat) + " |", "|---|" + "---|" * len(flat)]
    for name in names:
        cells = [f"`{format_value(v[name])}`" if name in v else "" for v in flat.values()]
        lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    return lines


def render(sections: tuple[Section, ...] = SECTIONS) -> str:
    """The whole page (markdown)."""
    from .presets import DEFAULT_LOCALIZER, LOCALIZER_PRESETS, STACKS

    tables = list(walk(sections))
    count = sum(is_value(p) for *_, rows in tables for p in rows)
    per_stack = ", ".join(f"`{name}` {n}" for name, n in stack_counts(tables).items())
    out = [
        "# Parameter reference",
        "",
        f"<!-- generated by `{COMMAND}` (gridnav_bullet/scene/reference.py); do not edit by hand -->",
        "",
        f"This page is generated from the parameter dataclasses by `{COMMAND}`, which rewrites it; "
        f"`{COMMAND} --check` exits 1 when it is stale (and tests/scene/test_paramref.py fails). To change a "
        "row, change the code: the field's default, the class docstring's `name (unit): text` piece, the "
        "`require(...)` in its `__post_init__`.",
        "",
        "A value is resolved in this order, later wins: the defaults below < the `stack` preset < the "
        "`localizer.preset` < the scene file < `--set` overrides (docs/scenes.md). A component whose `type` "
        "differs from the layer below starts again from that type's defaults.",
        "",
        f"{count} settable values in {len(tables)} tables; a scene of one stack can set (with that "
        f"stack's component types): {per_stack}.",
        "",
        "- [Stacks](#stacks), [localizer presets](#localizer-presets)",
    ]
    for section in sections:
        out.append(f"- [{section.key or 'top level'}](#{anchor(section.key)})")
    out += [
        "",
        '<a id="stacks"></a>',
        "",
        "## Stacks",
        "",
        "What each `stack` sets over the defaults (scene.py `STACKS`; an empty cell keeps the default of "
        "that stack's component type). Every stack starts from "
        + ", ".join(f"`localizer.{k}: {format_value(v)}`" for k, v in DEFAULT_LOCALIZER.items())
        + ".",
        "",
        *_matrix(STACKS),
        "",
        '<a id="localizer-presets"></a>',
        "",
        "## Localizer presets",
        "",
        "`localizer.preset: NAME` merges these values over the stack and under the scene's own keys "
        "(scene.py `LOCALIZER_PRESETS`; docs/localization.md).",
        "",
        *_matrix(LOCALIZER_PRESETS),
    ]
    current = None
    for section, type_name_, cls, rows in tables:
        if section is not current:
            current = section
            title = f"`{section.key}`" if section.key else "Top level"
            out += ["", f'<a id="{anchor(section.key)}"></a>', "", f"## {title}", "", section.intro]
        where = f"`{cls.__name__}` in {_source(cls)}"
        if type_name_:
            key = f"{section.key}.type"
            out += ["", f'<a id="{anchor(section.key + "-" + type_name_)}"></a>', ""]
            out += [f"### `{section.key}: {type_name_}`", "", f"`{key}: {type_name_}`: {where}.", ""]
        else:
            out += ["", f"{where}.", ""]
        out += [_COLUMNS, *(_row(p) for p in rows)]
    return "\n".join(out) + "\n"


def stale(path: str | Path) -> str | None:
    """None when ``path`` holds what :func:`render` gives, else a one-line reason."""
    target = Path(path)
    if not target.is_file():
        return f"{target} does not exist; run `{COMMAND}`"
    if target.read_text(encoding="utf-8") != render():
        return f"{target} is stale; run `{COMMAND}` to regenerate it"
    return None


def count_params(sections: tuple[Section, ...] = SECTIONS) -> int:
    """How many values the page documents (rows that hold a value, not links or group rows)."""
    return sum(is_value(p) for *_, rows in walk(sections) for p in rows)
