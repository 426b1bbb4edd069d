"""BARN Challenge worlds as scenes: ``barn:<N>`` is world N of the Benchmark Autonomous Robot Navigation
challenge with the challenge's protocol (docs/barn.md).

Where the worlds are: the folder ``$GRIDNAV_BARN`` names, else ``barn/`` in the shared folder
(:func:`gridnav_bullet.paths.shared_dir`), laid out as the challenge's files are:
``worlds/world_N.world.gz`` (or a plain ``worlds/world_N.world``) and ``path_files/path_N.npy``.

The scene: the world file as ``world.sdf`` (its static cylinders, the field and the walls of its corridor,
built by :mod:`.sdf`; no other walls and no bounds: the scene's extent is the world's with the start and
the goal, grown by :data:`~gridnav_bullet.scene.loader.SDF_MARGIN`); the challenge's start
:data:`BARN_START`, its goal 10 m ahead, its success radius (the goal tolerance, 1 m) and time limit
(100 s). The challenge gives its robot no map; this stack needs one, so the prior is the full static
world (``prior.noise`` and ``world.sdf_known: false`` change that). The scene's ``scoring`` holds the
reference path (path_N.npy in world coordinates, the start and the goal added at its ends) and asks for
SPL; without a path file there is no BARN score.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .. import paths
from ..errors import BadInput
from ..scoring import path_length

#: the prefix of a BARN world reference: "barn:7" is world 7
BARN_PREFIX = "barn:"
#: the challenge's start (x, y, theta): m, m, rad (its run.py's INIT_POSITION)
BARN_START = (-2.25, 3.0, 1.57)
#: m: the goal, relative to the start (its GOAL_POSITION)
BARN_GOAL_OFFSET = (0.0, 10.0)
#: m: the challenge's success radius around the goal
BARN_SUCCESS_RADIUS = 1.0
#: s: the challenge's time limit
BARN_TIME_LIMIT = 100.0
#: the reference path's grid: cell (i, j) is at x = i * CELL + ORIGIN[0], y = j * CELL + ORIGIN[1] (m)
BARN_PATH_CELL = 0.15
BARN_PATH_ORIGIN = (-4.575, 5.075)
#: the stack a BARN world runs unless an override says otherwise (as for the generated scenes, the paper's)
BARN_STACK = "paper"


def parse_barn_ref(ref: str) -> int | None:
    """``"barn:7"`` -> 7; None when ``ref`` is not a BARN reference. BadInput for "barn:x"."""
    if not ref.startswith(BARN_PREFIX):
        return None
    text = ref[len(BARN_PREFIX) :]
    if not text.isdigit():
        raise BadInput(ref, None, "a BARN world is barn:<N> with an integer N >= 0")
    return int(text)


def barn_dir() -> tuple[Path | None, str]:
    """The BARN folder and how it was found ("$GRIDNAV_BARN" or the shared folder); (None, what was
    looked for) when there is none."""
    env = os.environ.get("GRIDNAV_BARN")
    if env:
        return Path(env), "$GRIDNAV_BARN"
    shared = paths.shared_dir()
    if shared is None:
        return None, "$GRIDNAV_BARN (unset) and the shared folder (../shared or $GRIDNAV_SHARED, absent)"
    return shared / "barn", "the shared folder"


def barn_files(n: int, ref: str | None = None) -> tuple[Path, Path | None, bool]:
    """(world file, path file or None, whether the folder is the shared one) of world ``n``; BadInput
    naming every place looked in when the world is missing."""
    ref = ref or f"{BARN_PREFIX}{n}"
    folder, how = barn_dir()
    if folder is None:
        raise BadInput(ref, None, f"no BARN folder: looked for {how}")
    worlds = [folder / "worlds" / f"world_{n}.world.gz", folder / "worlds" / f"world_{n}.world"]
    world = next((w for w in worlds if w.is_file()), None)
    if world is None:
        looked = " and ".join(str(w) for w in worlds)
        raise BadInput(ref, None, f"BARN world {n} not found: looked for {looked} (the folder from {how})")
    path_file = folder / "path_files" / f"path_{n}.npy"
    return world, (path_file if path_file.is_file() else None), how == "the shared folder"


def reference_path(cells: np.ndarray, start: tuple[float, float], goal: tuple[float, float]) -> np.ndarray:
    """(N + 2, 2) m: the challenge's reference path in world coordinates, the start first and the goal
    last (its run.py computes the path length L over exactly these points)."""
    c = np.asarray(cells, dtype=float).reshape(-1, 2)
    xy = c * BARN_PATH_CELL + np.asarray(BARN_PATH_ORIGIN)
    return np.vstack([np.asarray(start, dtype=float), xy, np.asarray(goal, dtype=float)])


def load_path_cells(path: Path, ref: str) -> np.ndarray:
    """(N, 2) grid cells of a path file; BadInput when it is not an (N, 2) array of numbers."""
    try:
        cells = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise BadInput(str(path), None, f"cannot read the reference path ({exc})") from None
    if (
        cells.ndim != 2
        or cells.shape[1] != 2
        or cells.shape[0] < 1
        or not np.issubdtype(cells.dtype, np.number)
    ):
        raise BadInput(str(path), None, f"a reference path is an (N, 2) array of cells, got {cells.shape}")
    return cells


def barn_scene(n: int, ref: str | None = None) -> dict[str, Any]:
    """The scene dict of BARN world ``n`` (see the module's docstring)."""
    ref = ref or f"{BARN_PREFIX}{n}"
    world, path_file, shared = barn_files(n, ref)
    start = BARN_START
    goal = (start[0] + BARN_GOAL_OFFSET[0], start[1] + BARN_GOAL_OFFSET[1])
    sdf = f"shared:barn/worlds/{world.name}" if shared else str(world.resolve())
    scoring: dict[str, Any] = {"spl": True}
    if path_file is not None:
        route = reference_path(load_path_cells(path_file, ref), start[:2], goal)
        scoring["reference_path"] = [[round(float(x), 6), round(float(y), 6)] for x, y in route]
        about = f"reference path {path_length(route):.2f} m"
    else:
        about = "no reference path (no BARN score)"
    return {
        "name": f"barn{n}",
        "description": f"BARN Challenge world {n} with the challenge's start, goal and limits; {about}",
        "seed": 0,
        "stack": BARN_STACK,
        "world": {"sdf": sdf},
        "start": list(start),
        "goal": list(goal),
        "goal_tolerance": BARN_SUCCESS_RADIUS,
        "time_limit": BARN_TIME_LIMIT,
        "scoring": scoring,
    }
