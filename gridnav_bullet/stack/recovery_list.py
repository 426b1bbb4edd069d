"""A stack's recovery list (:mod:`gridnav_bullet.stack.recovery`) as data: its entries, the scene's ``recovery:``
key in its two forms (a list, a mapping of edits) layered over the stack's list, the load-time checks of
what each recovery needs, the scene keys the list replaces, and the count of recovery runs in a log.
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import BadInput
from ..interfaces import Event
from ..params import parse_params
from .recovery import RECOVERIES, Backup, Recovery


@dataclass(frozen=True)
class RecoveryEntry:
    """One entry of a stack's recovery list: a recovery's name (a key of :data:`RECOVERIES`) and its
    parameters (an instance of its ``Params``; None: the defaults)."""

    name: str
    params: Any = None

    def __post_init__(self) -> None:
        if self.name not in RECOVERIES:
            raise _unknown(self.name, "recovery")
        if self.params is None:
            object.__setattr__(self, "params", RECOVERIES[self.name].Params())

    @property
    def recovery(self) -> type[Recovery]:
        return RECOVERIES[self.name]

    def make(self, t: float = 0.0) -> Recovery:
        """A fresh instance for a run starting at ``t`` (s)."""
        return self.recovery(self.params, t)

    def as_yaml(self) -> Any:
        """The entry as a scene writes it: the bare name, or {name: {param: value}} for the parameters that
        differ from the defaults."""
        default = self.recovery.Params()
        given = {k: _plain(v) for k, v in vars(self.params).items() if v != getattr(default, k)}
        return {self.name: given} if given else self.name


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _unknown(name: Any, where: str) -> BadInput:
    close = difflib.get_close_matches(str(name), list(RECOVERIES), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return BadInput(None, where, f"unknown recovery {name!r}{hint}; available: {', '.join(RECOVERIES)}")


def entry(name: Any, params: Any, where: str) -> RecoveryEntry:
    """The entry of ``name`` with the parameters mapping ``params`` (None: defaults); BadInput naming
    ``where`` (an unknown name, with the closest) or ``where.<param>``."""
    if not isinstance(name, str) or name not in RECOVERIES:
        raise _unknown(name, where)
    if params is not None and not isinstance(params, Mapping):
        raise BadInput(None, where, f"the parameters of {name!r} are a mapping, got {params!r}")
    if params and not dataclasses.fields(RECOVERIES[name].Params):
        raise BadInput(None, where, f"{name!r} has no parameters of its own, got {dict(params)!r}")
    return RecoveryEntry(name, parse_params(RECOVERIES[name].Params, params or {}, prefix=where))


def parse_list(value: Any, where: str = "recovery") -> tuple[RecoveryEntry, ...]:
    """A scene's list form: each item a name or a one-key mapping {name: {param: value}}."""
    if not isinstance(value, (list, tuple)):
        raise BadInput(
            None, where, f"a list of recoveries (names or {{name: {{param: value}}}}), got {value!r}"
        )
    out: list[RecoveryEntry] = []
    for i, item in enumerate(value):
        at = f"{where}[{i}]"
        if isinstance(item, Mapping):
            if len(item) != 1:
                raise BadInput(
                    None, at, f"one recovery per item: {{name: {{param: value}}}}, got {dict(item)!r}"
                )
            ((name, params),) = item.items()
            out.append(entry(name, params, at))
        else:
            out.append(entry(item, None, at))
        first = next(j for j, e in enumerate(out) if e.name == out[-1].name)
        if first != i:
            raise BadInput(None, at, f"{out[-1].name!r} is listed twice (first at {where}[{first}])")
    return tuple(out)


def edit(base: Sequence[RecoveryEntry], edits: Any, where: str = "recovery") -> tuple[RecoveryEntry, ...]:
    """``base`` with a scene's mapping form applied: {name: false} takes it out, {name: true} puts it in,
    {name: {param: value}} puts it in with those parameters over the ones it has. A new entry goes where
    :data:`RECOVERIES` orders it among the others."""
    if not isinstance(edits, Mapping):
        raise BadInput(None, where, f"a list of recoveries or a mapping of edits, got {edits!r}")
    out = list(base)
    for name, value in edits.items():
        at = f"{where}.{name}"
        if not isinstance(name, str) or name not in RECOVERIES:
            raise _unknown(name, at)
        old = next((i for i, e in enumerate(out) if e.name == name), None)
        if value is False:
            if old is not None:
                del out[old]
            continue
        if value is not True and not isinstance(value, Mapping):
            raise BadInput(None, at, f"true, false or a mapping of parameters, got {value!r}")
        given = dict(value) if isinstance(value, Mapping) else {}
        if old is not None:
            out[old] = entry(name, {**vars(out[old].params), **given}, at)
            continue
        rank = list(RECOVERIES).index
        new = entry(name, given, at)
        at_ = next((i for i, e in enumerate(out) if rank(e.name) > rank(name)), len(out))
        out.insert(at_, new)
    return tuple(out)


def resolve(layers: Iterable[tuple[Any, str]]) -> tuple[RecoveryEntry, ...]:
    """The list after each layer (value, field) in order: a list replaces, a mapping edits, None is skipped."""
    out: tuple[RecoveryEntry, ...] = ()
    for value, where in layers:
        if value is None:
            continue
        out = parse_list(value, where) if isinstance(value, (list, tuple)) else edit(out, value, where)
    return out


def check_requirements(
    entries: Sequence[RecoveryEntry], components: Mapping[str, Any], names: Mapping[str, str] | None = None
) -> None:
    """BadInput (field ``recovery``) for the first recovery whose capability a component lacks, naming both,
    and for one that needs another the list lacks. ``names``: the type names of the components a scene
    built (with the parameters the recoveries set, :func:`settings`); a component not named there was
    built in code and must carry those parameters itself (BadInput naming ``kind.parameter``)."""
    names = names or {}
    listed = {e.name for e in entries}
    for e in entries:
        rec = e.make()
        for need in rec.needs:
            if need not in listed:
                raise BadInput(
                    None, "recovery", f"recovery {e.name!r} needs the recovery {need!r} in the list"
                )
        for req in rec.requires:
            comp = components[req.kind]
            if not isinstance(comp, req.protocol):
                name = names.get(req.kind) or getattr(comp, "name", None) or type(comp).__name__
                raise BadInput(
                    None, "recovery", f"recovery {e.name!r} needs {req.what}; {req.kind} {name!r} does not"
                )
        for kind, fields in rec.settings().items():
            if kind in names:
                continue
            params = getattr(components[kind], "params", None)
            for key, value in fields.items():
                if getattr(params, key, None) != value:
                    raise BadInput(
                        None,
                        f"{kind}.{key}",
                        f"recovery {e.name!r} sets it to {value!r}; the {kind} given has "
                        f"{getattr(params, key, None)!r} (build it with {key}={value!r})",
                    )


def first_of(recs: Iterable[Recovery], cls: type) -> Any:
    """The first of a run's recoveries ``recs`` that is a ``cls``, or None."""
    return next((r for r in recs if isinstance(r, cls)), None)


def settings(entries: Sequence[RecoveryEntry], kind: str) -> dict[str, Any]:
    """The parameters the listed recoveries set on the component ``kind``."""
    out: dict[str, Any] = {}
    for e in entries:
        out.update(e.make().settings().get(kind, {}))
    return out


def backup_moves(entries: Sequence[RecoveryEntry]) -> tuple[float, ...]:
    """The safety monitor's move directions out of a held obstacle stop, in list order."""
    return tuple(e.recovery.direction for e in entries if issubclass(e.recovery, Backup))  # type: ignore[attr-defined]


# ----------------------------------------------------------------------------------------------------------
# Scene keys of the stack's recoveries before the list, and counting runs in a log
# ----------------------------------------------------------------------------------------------------------

#: the scene keys the recovery list replaces: (section or "", key) -> (recovery, its parameter or None)
LEGACY_KEYS: dict[tuple[str, str], tuple[str, str | None]] = {
    ("", "clear_map_on_no_path"): ("clear_map", None),
    ("", "relocalize"): ("relocalize", None),
    ("", "planner_patience"): ("wait_for_start", "patience"),
    ("planner", "start_snap"): ("start_snap", "sigmas"),
    ("controller", "lost_drive"): ("lost_drive", "distance"),
    ("safety", "stop_when_lost"): ("lost_drive", None),
    ("safety", "escape_forward"): ("escape_forward", None),
    ("safety", "replan_after"): ("safety_replan", "after"),
}


def refuse_legacy(doc: Mapping[str, Any]) -> None:
    """BadInput for a scene that sets one of :data:`LEGACY_KEYS`, with the recovery list's form of it."""
    for (section, key), (name, param) in LEGACY_KEYS.items():
        node = doc.get(section) if section else doc
        if isinstance(node, Mapping) and key in node:
            form = f"{{{name}: {{{param}: VALUE}}}}" if param else f"{{{name}: true}}"
            also = " (listing it also lets the controller drive while lost)" if name == "lost_drive" else ""
            raise BadInput(
                None,
                f"{section}.{key}" if section else key,
                f"is the recovery {name!r} of the list now: write recovery: {form}, or {{{name}: false}}{also}",
            )


def migrate_legacy(doc: dict[str, Any]) -> dict[str, Any]:
    """A resolved scene written before the recovery list (a log's scene attachment) in the list's form, in
    place: each of
    :data:`LEGACY_KEYS` becomes an edit of the stack's list (true or a positive value: listed, with it as
    the parameter; false or 0: left out; ``safety.stop_when_lost`` follows from ``lost_drive``)."""
    edits: dict[str, Any] = {}
    for (section, key), (name, param) in LEGACY_KEYS.items():
        node = doc.get(section) if section else doc
        if not isinstance(node, dict) or key not in node:
            continue
        value = node.pop(key)
        if key == "stop_when_lost":
            continue
        edits[name] = ({param: value} if param else True) if value else False
    if edits and "recovery" not in doc:
        doc["recovery"] = edits
    return doc


def count_runs(events: Iterable[Event], names: Iterable[str]) -> dict[str, int | None]:
    """How many times each recovery of ``names`` ran, by the events that mark its runs; None for a
    recovery that runs without an event."""
    kinds = [RECOVERIES[n] for n in names if n in RECOVERIES]
    counts: dict[str, int | None] = {c.name: (0 if c.events else None) for c in kinds}
    for ev in events:
        for c in kinds:
            if c.events and c.marks(ev):
                counts[c.name] = (counts[c.name] or 0) + 1
    return counts


def listed(scene: Any) -> list[str]:
    """The recovery names of a resolved scene's ``recovery`` list (a log's scene attachment, parsed); every
    known recovery when it has none (a log written before the list)."""
    items = scene.get("recovery") if isinstance(scene, Mapping) else None
    if not isinstance(items, list):
        return list(RECOVERIES)
    names = [next(iter(i), None) if isinstance(i, Mapping) else i for i in items]
    return [n for n in names if isinstance(n, str) and n in RECOVERIES]
