"""Where the package's data lives: the repository's urdf/ and scenes/, and the optional ../shared folder."""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
REPO_DIR = PACKAGE_DIR.parent
URDF_DIR = REPO_DIR / "urdf"
SCENES_DIR = REPO_DIR / "scenes"
DEFAULT_SCENE = SCENES_DIR / "scene1.yaml"
DEFAULT_URDF = URDF_DIR / "diffbot.urdf"


def shared_dir() -> Path | None:
    """The folder with the shared real maps: $GRIDNAV_SHARED, else <repo>/../shared; None when absent."""
    env = os.environ.get("GRIDNAV_SHARED")
    for cand in ([Path(env)] if env else []) + [REPO_DIR.parent / "shared"]:
        if (cand / "maps").is_dir():
            return cand
    return None


def resolve_scene_name(name: str) -> Path:
    """A scene argument: a path, or a bare name found in scenes/ ("scene2" -> scenes/scene2.yaml)."""
    p = Path(name)
    if p.exists() or p.suffix in (".yaml", ".yml") or os.sep in name:
        return p
    cand = SCENES_DIR / f"{name}.yaml"
    return cand if cand.exists() else p
