"""Scene references and seed lists as the scenario matrix, sweeps and the command line write them.

``scene_label("office:7") == "office7"``, ``scene_label("barn:12") == "barn12"``,
``scene_label("real:tb4_maze:2") == "real_tb4_maze_2"``, ``parse_seeds("0-2,7") == [0, 1, 2, 7]``. Shared by
:mod:`gridnav_bullet.experiments.sweep` and :mod:`gridnav_bullet.testing.matrix`, so that neither imports the other.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import BadInput
from .barn import barn_scene, parse_barn_ref
from .field import field_scene, parse_field_ref
from .loader import Scene, load_scene, scene_from_dict
from .office import office, parse_office_ref
from .real import parse_real_ref, real_label, real_scene


def scene_label(ref: str) -> str:
    """The id part of a scene reference: "office:7" -> "office7", "field:3" -> "field3",
    "real:freiburg_aces:0" -> "real_freiburg_aces_0", "scenes/scene2.yaml" -> "scene2"."""
    seed = parse_office_ref(ref)
    if seed is not None:
        return f"office{seed}"
    seed = parse_field_ref(ref)
    if seed is not None:
        return f"field{seed}"
    real = parse_real_ref(ref)
    if real is not None:
        return real_label(*real)
    n = parse_barn_ref(ref)
    if n is not None:
        return f"barn{n}"
    return Path(ref).stem if ref.endswith((".yaml", ".yml")) else ref


def parse_seeds(text: str, *, source: str | None = "--gridnav-seeds", field: str | None = None) -> list[int]:
    """ "0,1,2" or "0-4" or "0-2,7" -> a sorted list of seeds. BadInput(source, field) on anything else."""
    seeds: set[int] = set()
    for part in (p.strip() for p in text.split(",")):
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not m:
            raise BadInput(source, field, f"{text!r}: use a list like 0,1,2 or a range like 0-4")
        lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
        if hi < lo:
            raise BadInput(source, field, f"range {part} runs backwards")
        seeds.update(range(lo, hi + 1))
    return sorted(seeds)


def load_scene_ref(ref: str, overrides: Sequence[str] | Mapping[str, Any] = ()) -> Scene:
    """A scene by reference: ``office:<seed>`` or ``field:<seed>`` (generated), ``barn:<N>`` (BARN
    Challenge world N, :mod:`.barn`), ``real:<map>:<k>`` (pair k on a shared real map, :mod:`.real`), else a
    scene file or a name from scenes/."""
    seed = parse_office_ref(ref)
    if seed is not None:
        return scene_from_dict(office(seed), overrides)
    seed = parse_field_ref(ref)
    if seed is not None:
        return scene_from_dict(field_scene(seed), overrides)
    real = parse_real_ref(ref)
    if real is not None:
        return scene_from_dict(real_scene(*real), overrides)
    n = parse_barn_ref(ref)
    if n is not None:
        return scene_from_dict(barn_scene(n, ref), overrides)
    return load_scene(ref, overrides)
