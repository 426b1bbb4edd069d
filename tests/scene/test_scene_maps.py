"""The real-map scenes (house, warehouse, maze) work without ../shared: their ROS maps ship in scenes/maps/,
copied unmodified (each folder's SOURCE.md gives the source repository, the commit, the licence and the
sha256 of every file), and `gridnav run house` works from another folder with GRIDNAV_SHARED pointing at
an empty folder. tests/test_wheel.py checks that the wheel carries them."""

from __future__ import annotations

import hashlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from gridnav_bullet import paths
from gridnav_bullet.scene import load_scene
from gridnav_bullet.testing.matrix import Case

REPO = Path(__file__).resolve().parents[2]
MAPS = paths.SCENES_DIR / "maps"
#: scene -> the folder of scenes/maps/ it reads
REAL_MAP_SCENES = {"house": "aws_small_house", "warehouse": "aws_small_warehouse", "maze": "tb4_maze"}


@pytest.mark.parametrize("name", sorted(REAL_MAP_SCENES))
def test_a_real_map_scene_loads_its_map_from_the_project_without_shared(name: str, monkeypatch) -> None:
    monkeypatch.setattr(paths, "shared_dir", lambda: None)  # no ../shared, no $GRIDNAV_SHARED
    scene = load_scene(name)
    path = scene.map_path()
    assert path is not None and path.resolve().is_relative_to((MAPS / REAL_MAP_SCENES[name]).resolve()), path
    assert scene.truth_map().prob.max() == 1.0  # walls from the map
    assert not Case(name, "paper", "truth").needs_shared()  # the matrix runs it without ../shared


@pytest.mark.parametrize("folder", sorted(REAL_MAP_SCENES.values()))
def test_each_copied_map_names_its_source_licence_and_checksums(folder: str) -> None:
    where = MAPS / folder
    source = (where / "SOURCE.md").read_text(encoding="utf-8")
    assert re.search(r"^- source: https://github\.com/\S+", source, re.M), source
    assert re.search(r"^- commit: [0-9a-f]{40}$", source, re.M), source
    licence = re.search(r"^- licence: (MIT-0|Apache-2\.0)\b", source, re.M)
    assert licence, source
    if licence.group(1) == "Apache-2.0":  # the licence asks for its text to travel with the work
        assert "Apache License" in (where / "LICENSE-Apache-2.0.txt").read_text(encoding="utf-8")
    sums = dict((n, h) for h, n in re.findall(r"^([0-9a-f]{64})  (\S+)$", source, re.M))
    data = {p.name for p in where.iterdir() if p.name != "SOURCE.md" and not p.name.startswith("LICENSE")}
    assert set(sums) == data, "SOURCE.md must list the sha256 of every map file"
    for name, digest in sums.items():
        assert hashlib.sha256((where / name).read_bytes()).hexdigest() == digest, f"{folder}/{name} changed"


def test_gridnav_run_house_from_another_folder_without_shared(tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    elsewhere = tmp_path / "elsewhere"
    empty.mkdir()
    elsewhere.mkdir()
    env = {**os.environ, "GRIDNAV_SHARED": str(empty), "MPLBACKEND": "Agg"}
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)
    proc = subprocess.run(
        [sys.executable, "-m", "gridnav_bullet", "run", "house", "--no-log"],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.startswith("reached | scene house | stack paper |"), proc.stdout
    assert not any(elsewhere.iterdir())  # --no-log: nothing written where it ran
