"""Components chosen by name: kind ("localizer", "planner", "controller", "refiner") + type name -> factory.

A factory is ``factory(params: Mapping, ctx: ComponentContext) -> component``. Built-in components are
listed below as "module:attribute" strings and imported on first use, so importing the registry is cheap.
Third-party packages add components with :func:`register` or through the entry-point group
``gridnav_bullet.<kind>`` (an entry point named after the type, pointing at the factory). A third-party
factory declares its parameters with a frozen dataclass (a ``params`` attribute on the factory, or
``register(..., params=Cls)``): :func:`create` checks a scene's keys against it like a built-in's; without
one, any key is an error unless it declares :data:`ANY_PARAMS`. docs/plugins.md is the authors' guide.

Parameters are parsed into a frozen dataclass with :func:`~gridnav_bullet.params.parse_params` (in
params.py, below everything that uses it; re-exported here for callers of the registry).
"""

from __future__ import annotations

import dataclasses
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
#: the parameter classes given to :func:`register`, by kind and name
_REGISTERED_PARAMS: dict[str, dict[str, Any]] = {k: {} for k in KINDS}


class _AnyParams:
    def __repr__(self) -> str:
        return "ANY_PARAMS"


#: a factory's ``params`` (or ``register(..., params=ANY_PARAMS)``): it takes any keys and checks them itself
ANY_PARAMS: Any = _AnyParams()


def register(
    kind: str, name: str, factory: Callable[..., Any], *, params: Any = None, replace: bool = False
) -> None:
    """Register a component factory under ``kind``/``name``. params: its parameter dataclass (or
    :data:`ANY_PARAMS`; default: the factory's ``params`` attribute, if any). A built-in's name is refused
    unless ``replace=True``."""
    if kind not in KINDS:
        raise ValueError(f"unknown component kind {kind!r}; kinds: {', '.join(KINDS)}")
    if name in _BUILTIN[kind] and not replace:
        raise ValueError(f"{kind} {name!r} is a built-in; pass replace=True to replace it")
    if params is not None:
        _params_class(params, f"register({kind!r}, {name!r}, params=...)")
    _REGISTERED[kind][name] = factory
    _REGISTERED_PARAMS[kind][name] = params


def is_builtin(kind: str, name: str) -> bool:
    """True when ``kind``/``name`` is one of the package's own components (and not replaced)."""
    return name in _BUILTIN.get(kind, {}) and name not in _REGISTERED.get(kind, {})


def _params_class(declared: Any, where: str) -> Any:
    if declared is ANY_PARAMS or (isinstance(declared, type) and dataclasses.is_dataclass(declared)):
        return declared
    raise TypeError(f"{where}: params must be a dataclass or ANY_PARAMS, got {declared!r}")


def check_params(kind: str, name: str, make: Callable[..., Any], params: Mapping[str, Any]) -> None:
    """A third-party component's parameters checked like a built-in's: against its declared dataclass
    (the keys, the types, its ``__post_init__`` bounds); without one, any key is an error. The package's
    own factories parse their parameters themselves."""
    if is_builtin(kind, name):
        return
    declared = _REGISTERED_PARAMS[kind].get(name) or getattr(make, "params", None)
    if declared is None:
        if params:
            raise BadInput(
                None,
                str(next(iter(params))),
                f"unknown parameter: the {kind} {name!r} declares none (its factory's `params` "
                "names a parameter dataclass, or ANY_PARAMS to take any)",
            )
        return
    if _params_class(declared, f"the {kind} {name!r}") is not ANY_PARAMS:
        parse_params(declared, params)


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
    spec = _BUILTIN[kind].get(name)
    if spec is None:  # an entry point never replaces a built-in (only register(..., replace=True) does)
        eps = _entry_points(kind)
        if name in eps:
            return eps[name].load()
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
        check_params(kind, spec["type"], make, params)
        return make(params, ctx)
    except BadInput as exc:
        raise exc.located(source, prefix=kind) from None
