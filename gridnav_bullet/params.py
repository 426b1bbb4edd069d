"""Parameters of every component and scene section: frozen dataclasses parsed from mappings, errors named.

:func:`parse_params` turns a mapping into a frozen dataclass (an unknown key, a wrong type or a NaN is a
:class:`~gridnav_bullet.errors.BadInput` naming the field, in the user's words), :func:`require` states a
field's bounds in ``__post_init__``. It depends on nothing but errors, so algorithm code can use it without
the component loader (:mod:`registry`).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from .errors import BadInput

P = TypeVar("P")


def _check_value(value: Any, tp: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        for alt in args:
            try:
                return _check_value(value, alt, where)
            except BadInput:
                continue
        raise BadInput(None, where, f"expected {_describe_union(args)}, got {value!r}")
    if tp is type(None):
        if value is None:
            return None
        raise BadInput(None, where, f"expected null, got {value!r}")
    if origin is typing.Literal:
        if value in args:
            return value
        raise BadInput(None, where, f"got {value!r}; allowed: {', '.join(map(repr, args))}")
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise BadInput(None, where, f"expected true or false, got {value!r}")
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
        raise BadInput(None, where, f"expected an integer, got {value!r}")
    if tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            v = float(value)
            if not math.isfinite(v):
                raise BadInput(None, where, f"must be finite, got {value!r}")
            return v
        raise BadInput(None, where, f"expected a number, got {value!r}")
    if tp is str:
        if isinstance(value, str):
            return value
        raise BadInput(None, where, f"expected a string, got {value!r}")
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise BadInput(None, where, f"expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_check_value(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise BadInput(None, where, f"expected a list of {len(args)} values, got {len(value)}")
        return tuple(
            _check_value(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True))
        )
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise BadInput(None, where, f"expected a mapping, got {value!r}")
        return parse_params(tp, value, prefix=where)
    if origin is dict or tp is dict:
        if not isinstance(value, Mapping):
            raise BadInput(None, where, f"expected a mapping, got {value!r}")
        return dict(value)
    return value


def _describe(tp: Any) -> str:
    """What a value of annotation ``tp`` looks like in a scene file, in the user's words (no Python types)."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is type(None):
        return "null"
    if tp is bool:
        return "true or false"
    if tp is int:
        return "an integer"
    if tp is float:
        return "a number"
    if tp is str:
        return "a string"
    if origin is typing.Literal:
        return "one of " + ", ".join(map(repr, args))
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_plural(args[0])}"
        return f"a list of {len(args)} values"
    if origin in (typing.Union, types.UnionType):
        return _describe_union(args)
    if dataclasses.is_dataclass(tp) or origin is dict or tp is dict:
        return "a mapping"
    return "a value"


def _plural(tp: Any) -> str:
    """ "numbers", "lists of 2 values", ... for the items of a list."""
    words = {int: "integers", float: "numbers", str: "strings", bool: "true/false values"}
    if tp in words:
        return words[tp]
    text = _describe(tp)
    if not text.startswith(("a ", "an ")):
        return text
    first, _, rest = text.split(" ", 1)[1].partition(" ")
    return f"{first}s {rest}".rstrip()


def _describe_union(args: tuple[Any, ...]) -> str:
    """ "a number or null": the alternatives' descriptions, each once, nulls last."""
    texts = list(dict.fromkeys(_describe(a) for a in args if a is not type(None)))
    if type(None) in args:
        texts.append("null")
    return " or ".join(texts)


def parse_params(cls: type[P], mapping: Mapping[str, Any] | None, *, prefix: str = "") -> P:
    """Build the frozen dataclass ``cls`` from a mapping, checking names and types.

    Unknown keys name the known ones; values are checked against the annotations (int, float, bool, str,
    Literal, tuple[...], nested dataclasses, Optional). A dataclass may validate ranges in __post_init__
    by raising ValueError("field: message"), which becomes a BadInput for that field.
    """
    mapping = mapping or {}
    if not isinstance(mapping, Mapping):
        raise BadInput(None, prefix or None, f"expected a mapping, got {mapping!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    kwargs: dict[str, Any] = {}
    for key, value in mapping.items():
        where = f"{prefix}.{key}" if prefix else str(key)
        if key not in fields:
            close = difflib.get_close_matches(str(key), list(fields), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise BadInput(None, where, f"unknown parameter{hint}; known: {', '.join(fields)}")
        kwargs[key] = _check_value(value, hints[key], where)
    for name, f in fields.items():
        if (
            name not in kwargs
            and f.default is dataclasses.MISSING
            and f.default_factory is dataclasses.MISSING
        ):
            raise BadInput(None, f"{prefix}.{name}" if prefix else name, "missing (required)")
    try:
        return cls(**kwargs)
    except ValueError as exc:
        text = str(exc)
        name, _, msg = text.partition(": ")
        if name in fields and msg:
            raise BadInput(None, f"{prefix}.{name}" if prefix else name, msg) from None
        raise BadInput(None, prefix or None, text) from None
    except TypeError as exc:
        raise BadInput(None, prefix or None, str(exc)) from None


def require(cond: bool, name: str, message: str) -> None:
    """For __post_init__ range checks: ``require(self.n > 0, "n", "must be positive")``."""
    if not cond:
        raise ValueError(f"{name}: {message}")
