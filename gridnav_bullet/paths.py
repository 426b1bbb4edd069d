"""Where the package's data lives: the repository's urdf/ and scenes/, and the optional ../shared folder."""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
REPO_DIR = PACKAGE_DIR.parent
#: where scenes/ and urdf/ are: inside the package when installed from a wheel (package data), else the
#: repository's top level (a checkout or an editable install)
DATA_DIR = PACKAGE_DIR if (PACKAGE_DIR / "scenes").is_dir() else REPO_DIR
URDF_DIR = DATA_DIR / "urdf"
SCENES_DIR = DATA_DIR / "scenes"
#: the folder of the fault scenes inside scenes/, whose names also work without it ("kidnap")
FAULTS_SUBDIR = "faults"
DEFAULT_SCENE = SCENES_DIR / "scene1.yaml"
DEFAULT_URDF = URDF_DIR / "diffbot.urdf"
#: the shipped sweep specs and the Foxglove layout (in the wheel too)
SWEEPS_DIR = DATA_DIR / "sweeps"
FOXGLOVE_LAYOUT = DATA_DIR / "foxglove" / "gridnav_layout.json"


def shipped_sweep(path: Path) -> Path:
    """``path``, or for a relative ``sweeps/NAME.yaml`` not found here the shipped spec of that name."""
    if path.exists() or path.is_absolute() or path.parts[:1] != ("sweeps",):
        return path
    shipped = SWEEPS_DIR.joinpath(*path.parts[1:])
    return shipped if shipped.is_file() else path


def shared_dir() -> Path | None:
    """The folder with the shared real maps: $GRIDNAV_SHARED, else <repo>/../shared; None when absent."""
    env = os.environ.get("GRIDNAV_SHARED")
    for cand in ([Path(env)] if env else []) + [REPO_DIR.parent / "shared"]:
        if (cand / "maps").is_dir():
            return cand
    return None


def resolve_scene_name(name: str) -> Path:
    """A scene argument: a path, or a name found in scenes/ ("scene2" -> scenes/scene2.yaml,
    "faults/kidnap" and "kidnap" -> scenes/faults/kidnap.yaml). A name found nowhere comes back as given."""
    p = Path(name)
    if p.exists() or p.suffix in (".yaml", ".yml"):
        return p
    for cand in (SCENES_DIR / f"{name}.yaml", SCENES_DIR / FAULTS_SUBDIR / f"{name}.yaml"):
        if cand.is_file():
            return cand
    return p


def scene_names() -> list[str]:
    """The names of the shipped scenes: "scene1", ..., then "faults/kidnap", ..., sorted within each."""
    top = sorted(f.stem for f in SCENES_DIR.glob("*.yaml"))
    faults = sorted(f"{FAULTS_SUBDIR}/{f.stem}" for f in (SCENES_DIR / FAULTS_SUBDIR).glob("*.yaml"))
    return top + faults
