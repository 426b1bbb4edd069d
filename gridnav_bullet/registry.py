"""Components chosen by name: kind ("localizer", "planner", "controller", "refiner") + type name -> factory.

A factory is ``factory(params: Mapping, ctx: ComponentContext) -> component``. Built-in components are
listed below as "module:attribute" strings and imported on first use, so importing the registry is cheap.
Third-party packages add components with :func:`register` or through the entry-point group
``gridnav_bullet.<kind>`` (an entry point named after the type, pointing at the factory).

Parameters are parsed into a frozen dataclass with :func:`~gridnav_bullet.params.parse_params` (in
params.py, below everything that uses it; re-exported here for callers of the registry).
"""

from __future__ import annotations

import difflib
import importlib
from collections.abc import Callable, Mapping
from importlib.metadata import entry_points
from typing import Any

from .errors import BadInput
from .params import parse_params, require  # noqa: F401 (re-exported: the parsing lives in params.py)

KINDS = ("localizer", "planner", "controller", "refiner")

_BUILTIN: dict[str, dict[str, str]] = {
    "localizer": {
        "truth": "gridnav_bullet.localization.baselines:make_truth",
        "odometry": "gridnav_bullet.localization.baselines:make_odometry",
        "noisy": "gridnav_bullet.localization.baselines:make_noisy",
        "noisy_white": "gridnav_bullet.localization.baselines:make_noisy_white",
        "particle_filter": "gridnav_bullet.localization.particle_filter:make_particle_filter",
        "ekf": "gridnav_bullet.localization.kalman:make_ekf",
    },
    "planner": {
        "grid_astar": "gridnav_bullet.planning.grid_astar:make_grid_astar",
        "lattice": "gridnav_bullet.planning.lattice:make_lattice",
    },
    "controller": {
        "pure_pursuit": "gridnav_bullet.control.pure_pursuit:make_pure_pursuit",
        "tunnel": "gridnav_bullet.control.tunnel:make_tunnel",
        "robust_tunnel": "gridnav_bullet.control.robust_tunnel:make_robust_tunnel",
        "dwa": "gridnav_bullet.control.dwa:make_dwa",
    },
    "refiner": {
        "threshold": "gridnav_bullet.refine.threshold:make_threshold",
        "hopfield": "gridnav_bullet.refine.hopfield:make_hopfield",
        "morphology": "gridnav_bullet.refine.morphology:make_morphology",
    },
}

_REGISTERED: dict[str, dict[str, Callable[..., Any]]] = {k: {} for k in KINDS}


def register(kind: str, name: str, factory: Callable[..., Any]) -> None:
    """Register a component factory under ``kind``/``name`` (overrides a built-in of the same name)."""
    if kind not in KINDS:
        raise ValueError(f"unknown component kind {kind!r}; kinds: {', '.join(KINDS)}")
    _REGISTERED[kind][name] = factory


def _entry_points(kind: str) -> dict[str, Any]:
    try:
        return {ep.name: ep for ep in entry_points(group=f"gridnav_bullet.{kind}")}
    except Exception:  # a broken third-party distribution must not break the built-ins
        return {}


def _importable(spec: str) -> bool:
    module = spec.split(":", 1)[0]
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def names(kind: str) -> list[str]:
    """The type names available for a kind, sorted."""
    builtin = {n for n, spec in _BUILTIN[kind].items() if _importable(spec)}
    return sorted(builtin | set(_REGISTERED[kind]) | set(_entry_points(kind)))


def builtin_names(kind: str) -> list[str]:
    """The type names the package itself provides for a kind, in its table's order (no plugins, nothing
    registered at run time): what the parameter reference documents."""
    return [n for n, spec in _BUILTIN[kind].items() if _importable(spec)]


def factory(
    kind: str, name: str, *, source: str | None = None, field: str | None = None
) -> Callable[..., Any]:
    """The factory for ``kind``/``name``; a BadInput naming the choices when there is none."""
    if kind not in KINDS:
        raise ValueError(f"unknown component kind {kind!r}")
    if name in _REGISTERED[kind]:
        return _REGISTERED[kind][name]
    eps = _entry_points(kind)
    if name in eps:
        return eps[name].load()
    spec = _BUILTIN[kind].get(name)
    if spec is None or not _importable(spec):
        available = names(kind)
        close = difflib.get_close_matches(str(name), available, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise BadInput(
            source,
            field or f"{kind}.type",
            f"unknown {kind} {name!r}{hint}; available: {', '.join(available)}",
        )
    module, attr = spec.split(":")
    return getattr(importlib.import_module(module), attr)


def create(kind: str, spec: Mapping[str, Any], ctx: Any, *, source: str | None = None) -> Any:
    """Build a component from a scene entry ``{type: name, ...params}``."""
    if not isinstance(spec, Mapping) or "type" not in spec:
        raise BadInput(source, kind, "must be a mapping with a 'type' key")
    params = {k: v for k, v in spec.items() if k != "type"}
    make = factory(kind, spec["type"], source=source)
    try:
        return make(params, ctx)
    except BadInput as exc:
        raise exc.located(source, prefix=kind) from None
