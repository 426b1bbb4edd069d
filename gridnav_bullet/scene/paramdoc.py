"""What a parameter dataclass's source says about its fields, for the parameter reference
(:mod:`gridnav_bullet.scene.reference`): the doc piece of each field in the class docstring
(:func:`field_docs`) and the bounds its ``__post_init__`` states with ``require`` (:func:`field_bounds`).

Docs: the docstring is cut into pieces that start with "name: ", "name (unit): " or a chain "a, b (unit): "
(names separated by ",", "/" or "and", optionally in double backticks), each at the start of the text, of
a line or of a clause (after ". ", "; ", ": " or ") "); a piece runs to the next one or to a blank line. A
class's own docstring wins over its dataclass bases'.

Bounds: the message of every ``require(condition, "field", "message")``; a ``for name in ("a", "b")``
loop gives each name the message, a require under an ``if`` is prefixed "when <condition>:", a call of a
module function that requires on one of its parameters (scene.py's ``_check_rect``) counts for the field
name passed in, and an f-string's values are written out when they read only module names (else as
"{field}"; a trailing ", got {...}" is dropped). Nothing here imports another module of the package.
"""

from __future__ import annotations

import ast
import builtins
import dataclasses
import inspect
import re
import textwrap
from collections.abc import Callable, Iterator
from typing import Any

_UNIT = r"\((?:[^()]|\([^()]*\))*\)"
_NAME = r"(?:``)?(\w+)(?:``)?"
_LINK = re.compile(r"\s*(?:,\s*and\b|,|/|\band\b)\s*")
_ONE = re.compile(rf"{_NAME}(?:\s*({_UNIT}))?")
_ROLE = re.compile(r":\w+:`~?([^`]+)`")


def parse_doc(text: str, names: set[str] | list[str]) -> dict[str, str]:
    """{field: its doc piece} from a docstring (the grammar is in the module docstring); a name's unit
    comes first, in parentheses: "(m) the body rectangle is grown ..."."""
    text = inspect.cleandoc(text or "")
    wanted = set(names)
    starts: list[tuple[int, int, list[tuple[str, str]]]] = []  # (start, end of the colon, [(name, unit)])
    pos = 0
    for m in re.finditer(r"(?:``)?\b(\w+)\b", text):
        if m.start() < pos or m.group(1) not in wanted or not _at_boundary(text, m.start()):
            continue
        chain = _chain(text, m.start(), wanted)
        if chain is not None:
            starts.append((m.start(), chain[0], chain[1]))
            pos = chain[0]
    out: dict[str, str] = {}
    for i, (_, end, chain) in enumerate(starts):
        stop = starts[i + 1][0] if i + 1 < len(starts) else len(text)
        blank = re.search(r"\n\s*\n", text[end:stop])
        piece = _clean(text[end : end + blank.start()] if blank else text[end:stop])
        for name, unit in chain:
            out.setdefault(name, f"{unit} {piece}".strip() if unit else piece)
    return out


def _at_boundary(text: str, i: int) -> bool:
    """The start of the text, of a line, or of a clause (after ". ", "; ", ": ", ") ")."""
    before = text[:i]
    stripped = before.rstrip(" \t")
    return not stripped or stripped.endswith("\n") or (len(stripped) < len(before) and stripped[-1] in ".;:)")


def _chain(text: str, i: int, wanted: set[str]) -> tuple[int, list[tuple[str, str]]] | None:
    """The names (with units) of a definition starting at ``i`` and the end of its colon, or None."""
    chain: list[tuple[str, str]] = []
    while True:
        m = _ONE.match(text, i)
        if m is None or m.group(1) not in wanted:
            return None
        chain.append((m.group(1), " ".join(m.group(2).split()) if m.group(2) else ""))
        colon = re.compile(r"\s*:(?!:)").match(text, m.end())
        if colon is not None:
            return colon.end(), chain
        link = _LINK.match(text, m.end())
        if link is None or link.end() == m.end():
            return None
        i = link.end()


def _clean(piece: str) -> str:
    text = _ROLE.sub(lambda m: f"``{m.group(1).rsplit('.', 1)[-1]}``", " ".join(piece.split()))
    return text.rstrip(" ,;")


def field_docs(cls: type) -> dict[str, str]:
    """{field: doc} of a dataclass, from its docstring and its dataclass bases' (its own win)."""
    names = [f.name for f in dataclasses.fields(cls)]
    out: dict[str, str] = {}
    for klass in cls.__mro__:
        if dataclasses.is_dataclass(klass) and "__doc__" in klass.__dict__:
            for name, doc in parse_doc(klass.__doc__ or "", names).items():
                out.setdefault(name, doc)
    return out


# ----------------------------------------------------------------------------------------------------------
# Bounds: the require(...) calls of __post_init__
# ----------------------------------------------------------------------------------------------------------


def field_bounds(cls: type) -> dict[str, str]:
    """{field: its bounds} of a dataclass: the messages of the requires in its (and its bases')
    ``__post_init__``, joined by "; " (conditional ones after "when <condition>:")."""
    found: dict[str, dict[str, list[str]]] = {}
    for klass in reversed(cls.__mro__):
        post = klass.__dict__.get("__post_init__")
        if post is None:
            continue
        tree = ast.parse(textwrap.dedent(inspect.getsource(post)))
        env = _module_names(post, tree)
        for name, cond, message in _requires(tree.body[0].body, env, {}, ""):
            found.setdefault(name, {}).setdefault(cond, [])
            if message not in found[name][cond]:
                found[name][cond].append(message)
    out = {}
    for name, by_cond in found.items():
        parts = [
            "; ".join(msgs) if not cond else f"when {cond}: {'; '.join(msgs)}"
            for cond, msgs in sorted(by_cond.items(), key=lambda kv: kv[0] != "")
        ]
        out[name] = "; ".join(parts)
    return out


def _requires(
    body: list[ast.stmt], env: dict[str, Any], loops: dict[str, list[str]], cond: str, depth: int = 0
) -> Iterator[tuple[str, str, str]]:
    """(field, condition, message) of every require in ``body``; ``loops`` binds loop variables to the
    field names they take."""
    for stmt in body:
        if isinstance(stmt, ast.For) and isinstance(stmt.target, ast.Name):
            names = _str_items(stmt.iter)
            inner = {**loops, stmt.target.id: names} if names else loops
            yield from _requires(stmt.body, env, inner, cond, depth)
        elif isinstance(stmt, ast.For):
            yield from _requires(stmt.body, env, loops, cond, depth)
        elif isinstance(stmt, ast.If):
            test = _condition(stmt.test, env)
            yield from _requires(stmt.body, env, loops, f"{cond} and {test}" if cond else test, depth)
        elif isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Call):
            yield from _call(stmt.value, env, loops, cond, depth)


def _call(
    call: ast.Call, env: dict[str, Any], loops: dict[str, list[str]], cond: str, depth: int
) -> Iterator[tuple[str, str, str]]:
    name = callee(call)
    if name == "require" and len(call.args) == 3:
        message = _message(call.args[2], env)
        for field_name in _field_names(call.args[1], loops):
            yield field_name, cond, message
        return
    helper = env.get(name or "")
    if depth > 0 or not inspect.isfunction(helper):
        return
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(helper)))
    except (OSError, TypeError):
        return
    fn = tree.body[0]
    if not isinstance(fn, ast.FunctionDef):
        return
    inner_env = _module_names(helper, tree)
    # a helper that requires on one of its parameters: that parameter's argument names the field
    bound = {p.arg: _field_names(a, loops) for p, a in zip(fn.args.args, call.args, strict=False)}
    for field_name, inner_cond, message in _requires(fn.body, inner_env, {}, "", depth + 1):
        for real in bound.get(field_name, []):
            yield real, " and ".join(c for c in (cond, inner_cond) if c), message


def _module_names(fn: Callable[..., Any], tree: ast.Module) -> dict[str, Any]:
    """The module-level names ``fn`` sees, without those its source binds (arguments, assignments, loop
    variables: ``self``, ``value``, ``i``)."""
    local = {n.arg for n in ast.walk(tree) if isinstance(n, ast.arg)}
    local |= {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
    return {k: v for k, v in fn.__globals__.items() if k not in local}


def callee(call: ast.Call) -> str | None:
    """The called name of ``f(...)`` or ``obj.f(...)`` ("f"), else None."""
    if isinstance(call.func, ast.Name):
        return call.func.id
    if isinstance(call.func, ast.Attribute):
        return call.func.attr
    return None


def _str_items(node: ast.expr) -> list[str]:
    """The strings of a literal tuple or list of strings ("for name in ("a", "b")"), else []."""
    if isinstance(node, (ast.Tuple, ast.List)) and all(
        isinstance(e, ast.Constant) and isinstance(e.value, str) for e in node.elts
    ):
        return [e.value for e in node.elts]  # type: ignore[attr-defined]
    return []


def _field_names(node: ast.expr, loops: dict[str, list[str]]) -> list[str]:
    """The field(s) a require's second argument names: a string ("margin"), an f-string ("walls[{i}]" ->
    walls), a loop variable (each name of the loop), or a helper's parameter (its own name)."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        text = node.value
    elif isinstance(node, ast.JoinedStr) and node.values and isinstance(node.values[0], ast.Constant):
        text = str(node.values[0].value)
    elif isinstance(node, ast.Name):
        return loops.get(node.id, [node.id])
    else:
        return []
    m = re.match(r"\w+", text)
    return [m.group(0)] if m else []


def _message(node: ast.expr, env: dict[str, Any]) -> str:
    """A require's message: an f-string's constants with each value evaluated when it depends only on
    module names, else written "{field}"; a trailing ", got {...}" (the value given) is dropped."""
    if isinstance(node, ast.Constant):
        return str(node.value)
    if not isinstance(node, ast.JoinedStr):
        return _condition(node, env)
    parts = []
    for value in node.values:
        if isinstance(value, ast.Constant):
            parts.append(str(value.value))
        elif isinstance(value, ast.FormattedValue):
            parts.append(
                _evaluated(value.value, env) or "\0{" + _strip_self(ast.unparse(value.value)) + "}\0"
            )
    text = re.sub(r",? got \0.*$", "", "".join(parts), flags=re.S)
    return text.replace("\0", "")


def _evaluated(expr: ast.expr, env: dict[str, Any]) -> str | None:
    """str(expr) when it reads only module-level names and builtins (a constant, ``', '.join(STACKS)``);
    ``env`` holds the module's names without the function's locals."""
    names = {n.id for n in ast.walk(expr) if isinstance(n, ast.Name)}
    if any(n not in env and not hasattr(builtins, n) for n in names):
        return None
    try:
        return str(eval(compile(ast.Expression(expr), "<bound>", "eval"), dict(env)))  # noqa: S307
    except Exception:
        return None


def _condition(node: ast.expr, env: dict[str, Any]) -> str:
    """A condition as text in a scene's words: no ``self.``, "is set" / "is null" for None tests,
    module-level tuples of constants written out."""

    class _Inline(ast.NodeTransformer):
        def visit_Name(self, n: ast.Name) -> ast.AST:
            value = env.get(n.id)
            if isinstance(value, tuple) and all(isinstance(v, (str, int, float)) for v in value):
                return ast.Constant(value)
            return n

    text = _strip_self(ast.unparse(_Inline().visit(ast.parse(ast.unparse(node), mode="eval")).body))
    return text.replace(" is not None", " is set").replace(" is None", " is null")


def _strip_self(text: str) -> str:
    return re.sub(r"\bself\.", "", text)
