"""A sweep's spec: a grid of scenes x component overrides x parameter values x seeds (format and examples in
docs/sweeps.md), loaded from YAML with errors naming the field, and expanded into one :class:`RunTask` per run.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from ..errors import BadInput
from ..params import parse_params, require
from ..paths import shipped_sweep
from ..scene.refs import load_scene_ref, parse_seeds, scene_label

Executor = Literal["process", "ray"]


# ----------------------------------------------------------------------------------------------------------
# The spec
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Variant:
    """A named bundle of overrides (e.g. a component with its parameters): one value of the variants axis."""

    label: str
    set: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        require(bool(self.label) and "/" not in self.label, "label", "must be a non-empty name without '/'")


@dataclass(frozen=True)
class SweepSpec:
    """name: the sweep's name. scenes: scene references (names, files, office:<seed>). seeds: a list or a
    string like "0-4". set: overrides for every run ({dotted.key: value}). grid: {dotted.key: [values]}, the
    product of which is swept. regimes: {name: {dotted.key: value}}, named bundles of overrides (e.g. a
    localization error regime), one more axis and the column ``regime``. variants: named override bundles
    as a list, one more axis. group_by: the summary's grouping columns (default: every grid key, plus
    "regime" and "variant" when there are any). record: write logs."""

    name: str
    scenes: tuple[str, ...]
    seeds: Any = (0,)
    set: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, Any] = field(default_factory=dict)
    regimes: dict[str, Any] = field(default_factory=dict)
    variants: tuple[Variant, ...] = ()
    group_by: tuple[str, ...] | None = None
    record: bool = True

    def __post_init__(self) -> None:
        require(bool(self.name), "name", "must not be empty")
        require(len(self.scenes) > 0, "scenes", "give at least one scene")
        for key, values in self.grid.items():
            require(isinstance(key, str) and bool(key), "grid", "keys are dotted scene keys")
            require(
                isinstance(values, list) and len(values) > 0,
                "grid",
                f"{key}: give a non-empty list of values",
            )
        for name, bundle in self.regimes.items():
            require(
                isinstance(name, str) and bool(name) and "/" not in name,
                "regimes",
                f"{name!r}: a regime's name is a non-empty string without '/'",
            )
            if not (isinstance(bundle, dict) and all(isinstance(k, str) and k for k in bundle)):
                raise BadInput(None, f"regimes.{name}", "is a mapping of dotted scene keys to values")
        labels = [v.label for v in self.variants]
        require(len(labels) == len(set(labels)), "variants", "labels must be unique")
        require(len(set(self.scenes)) == len(self.scenes), "scenes", "are listed twice")
        if self.group_by is not None:
            known = {"scene", "variant", "regime", *self.grid}
            bad = [g for g in self.group_by if g not in known]
            require(not bad, "group_by", f"unknown column(s) {bad}; choose from {sorted(known)}")

    def seed_list(self) -> list[int]:
        if isinstance(self.seeds, str):
            return parse_seeds(self.seeds, source=None, field="seeds")
        ok = isinstance(self.seeds, list | tuple) and self.seeds
        if not ok or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in self.seeds):
            raise BadInput(None, "seeds", "a list of integers >= 0 or a range like 0-4")
        return sorted(set(self.seeds))

    def grouping(self) -> tuple[str, ...]:
        if self.group_by is not None:
            return self.group_by
        return (*self.grid, *(("regime",) if self.regimes else ()), *(("variant",) if self.variants else ()))


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec file (a relative ``sweeps/NAME.yaml`` not found in the working directory
    is the shipped spec of that name, :func:`gridnav_bullet.paths.shipped_sweep`); BadInput naming the file and
    the field."""
    path = shipped_sweep(Path(path))
    src = str(path)
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise BadInput(src, None, "sweep spec does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise BadInput(src, None, f"cannot read the sweep spec ({exc})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise BadInput(src, f"line {mark.line + 1}" if mark else None, "invalid YAML") from None
    return spec_from_dict(raw, source=src)


def spec_from_dict(raw: Any, *, source: str = "<code>") -> SweepSpec:
    if not isinstance(raw, dict):
        raise BadInput(source, None, "a sweep spec is a mapping (name, scenes, seeds, set, grid, ...)")
    try:
        spec = parse_params(SweepSpec, raw)
        spec.seed_list()
    except BadInput as exc:
        raise exc.located(source) from None
    return spec


# ----------------------------------------------------------------------------------------------------------
# Runs
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep: picklable, for the workers. values: the grid values (and variant) of this run."""

    run_id: str
    scene: str
    seed: int
    overrides: dict[str, Any]
    values: dict[str, Any]
    out_dir: str
    record: bool


def _value_text(v: Any) -> str:
    return json.dumps(v) if not isinstance(v, str) else v


def expand(spec: SweepSpec, out_dir: Path) -> list[RunTask]:
    """Every run of the spec, in a stable order (scene, grid values, regime, variant, seed). A regime's
    overrides come after the grid's, a variant's after the regime's."""
    keys = list(spec.grid)
    regimes: list[str | None] = [*spec.regimes] or [None]
    variants = spec.variants or (None,)
    combos = itertools.product(
        spec.scenes, itertools.product(*(spec.grid[k] for k in keys)), regimes, variants
    )
    tasks = []
    for scene, combo, regime, variant in combos:
        values: dict[str, Any] = dict(zip(keys, combo, strict=True))
        overrides = {**spec.set, **values}
        parts = [scene_label(scene), *(f"{k}={_value_text(v)}" for k, v in values.items())]
        if regime is not None:
            overrides.update(spec.regimes[regime])
            values["regime"] = regime
            parts.append(regime)
        if variant is not None:
            overrides.update(variant.set)
            values["variant"] = variant.label
            parts.append(variant.label)
        overrides = _types_first(overrides)
        for seed in spec.seed_list():
            run_id = "-".join([*parts, f"seed{seed}"]).replace("/", "_").replace(" ", "")
            tasks.append(RunTask(run_id, scene, seed, overrides, dict(values), str(out_dir), spec.record))
    return tasks


def _types_first(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """The overrides with "stack" and every "<kind>.type" first: a scene override of a component's type
    drops that component's earlier parameters, and a YAML mapping has no order to rely on."""
    first = {k: v for k, v in overrides.items() if k == "stack" or k.endswith(".type") or "." not in k}
    return {**first, **{k: v for k, v in overrides.items() if k not in first}}


def validate_tasks(spec: SweepSpec, tasks: Sequence[RunTask], source: str) -> None:
    """Load every distinct (scene, overrides) once, so a typo fails before any run starts, naming the field
    of the spec it came from."""
    seen: set[str] = set()
    for task in tasks:
        key = json.dumps([task.scene, task.overrides], sort_keys=True, default=str)
        if key in seen:
            continue
        seen.add(key)
        try:
            load_scene_ref(task.scene, task.overrides)
        except BadInput as exc:
            raise BadInput(source, _spec_field(spec, task, exc), f"{task.scene}: {exc.line()}") from None


def _spec_field(spec: SweepSpec, task: RunTask, exc: BadInput) -> str:
    f = exc.field or ""
    for key in spec.grid:
        if f == key or f.startswith(key + ".") or key.startswith(f + ".") and f:
            return f"grid.{key}"
    regime = task.values.get("regime")
    for key in spec.regimes.get(regime, {}) if regime is not None else ():
        if f == key or f.startswith(key + ".") or (f and key.startswith(f + ".")):
            return f"regimes.{regime}.{key}"
    for v in spec.variants:
        if any(f == k or f.startswith(k + ".") or (f and k.startswith(f + ".")) for k in v.set):
            return f"variants.{v.label}"
    for key in spec.set:
        if f == key or f.startswith(key + ".") or (f and key.startswith(f + ".")):
            return f"set.{key}"
    return "scenes"
