"""Scenes: what the world is, what the robot is given and which components drive it.

- :mod:`.presets`: the stack presets and localizer regimes (the overlays a scene names);
- :mod:`.schema`: the validated top-level fields and sections (:class:`~.schema.SceneBody`);
- :mod:`.loader`: the resolved :class:`~.loader.Scene`, YAML loading and ``--set`` overrides;
- :mod:`.refs`: scene references (``office:7``, ``field:3``, ``real:tb4_maze:0``, a file, a name in scenes/)
  and seed lists;
- :mod:`.office`, :mod:`.field`: the generated offices and cluttered fields; :mod:`.real`: start/goal pairs
  on the shared real maps;
- :mod:`.prior`: the map the robot is given (noise, outdated furniture).

The names below are the entry points for scripts: ``from gridnav_bullet.scene import load_scene``.
"""

from .loader import (
    MAX_CELLS,
    MAX_SCENE_VALUES,
    Scene,
    build_scene,
    component_rng,
    load_scene,
    parse_override,
    resolve_path,
    scene_from_dict,
)
from .presets import DEFAULT_LOCALIZER, LOCALIZER_PRESETS, STACKS
from .refs import load_scene_ref
from .schema import (
    EVENT_TYPES,
    FAULT_TYPES,
    SPAWNS,
    EventSpec,
    Obstacle,
    PriorSpec,
    RatesSpec,
    RobotSpec,
    SceneBody,
    WorldSpec,
)

__all__ = [
    "DEFAULT_LOCALIZER",
    "EVENT_TYPES",
    "FAULT_TYPES",
    "LOCALIZER_PRESETS",
    "MAX_CELLS",
    "MAX_SCENE_VALUES",
    "SPAWNS",
    "STACKS",
    "EventSpec",
    "Obstacle",
    "PriorSpec",
    "RatesSpec",
    "RobotSpec",
    "Scene",
    "SceneBody",
    "WorldSpec",
    "build_scene",
    "component_rng",
    "load_scene",
    "load_scene_ref",
    "parse_override",
    "resolve_path",
    "scene_from_dict",
]
