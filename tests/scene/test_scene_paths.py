"""A scene's relative paths: the scene file's folder first, then the working directory, never the repository
root; an image given where a ROS map YAML belongs is one line that shows a YAML."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from gridnav_bullet import paths
from gridnav_bullet.cli import main
from gridnav_bullet.errors import BadInput
from gridnav_bullet.grid import load_ros_map
from gridnav_bullet.scene import load_scene, resolve_path


def write_map(folder: Path, width: int, height: int, name: str = "map") -> Path:
    """A walled free room of width x height cells at 0.1 m: ``name``.png and ``name``.yaml in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    px = np.full((height, width), 254, np.uint8)
    px[:2, :] = px[-2:, :] = px[:, :2] = px[:, -2:] = 0
    Image.fromarray(px, mode="L").save(folder / f"{name}.png")
    doc = {
        "image": f"{name}.png",
        "resolution": 0.1,
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    (folder / f"{name}.yaml").write_text(yaml.safe_dump(doc))
    return folder / f"{name}.yaml"


def write_scene(folder: Path, map_entry: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    doc = {"name": "paths", "world": {"map": map_entry}, "start": [1.0, 1.0, 0.0], "goal": [3.0, 2.0]}
    path = folder / "scene.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture
def decoy_root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A stand-in for the repository root holding a different map.yaml and urdf/, and a working directory
    of its own, so that a lookup in the root shows."""
    root = tmp_path / "root"
    write_map(root, 80, 60)
    (root / "urdf").mkdir()
    (root / "urdf" / "diffbot.urdf").write_text((paths.URDF_DIR / "diffbot.urdf").read_text())
    monkeypatch.setattr(paths, "DATA_DIR", root)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    return root


def test_a_map_beside_the_scene_wins_over_one_in_the_repository_root(
    decoy_root: Path, tmp_path: Path
) -> None:
    write_map(tmp_path / "mine", 50, 40)
    scene = load_scene(write_scene(tmp_path / "mine", "map.yaml"))
    assert scene.map_path() == tmp_path / "mine" / "map.yaml"
    assert scene.truth_source_grid().shape == (40, 50)


def test_a_path_missing_beside_the_scene_is_looked_up_in_the_working_directory(
    decoy_root: Path, tmp_path: Path
) -> None:
    write_map(tmp_path / "work" / "maps", 45, 35)
    scene = load_scene(write_scene(tmp_path / "mine", "maps/map.yaml"))
    assert scene.map_path() == Path.cwd() / "maps" / "map.yaml"
    assert scene.truth_source_grid().shape == (35, 45)


def test_a_path_only_in_the_repository_root_is_not_found(
    decoy_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    scene_file = write_scene(tmp_path / "mine", "map.yaml")  # only the decoy root has a map.yaml
    with pytest.raises(BadInput) as exc:
        load_scene(scene_file)
    assert exc.value.field == "world.map" and str(tmp_path / "mine" / "map.yaml") in exc.value.message
    assert resolve_path("map.yaml", tmp_path / "mine") == tmp_path / "mine" / "map.yaml"


def test_the_default_urdf_is_the_packages_own_from_any_folder(decoy_root: Path, tmp_path: Path) -> None:
    """No urdf/ beside the scene or in the working directory: the shipped robot, not the root's copy."""
    write_map(tmp_path / "mine", 50, 40)
    scene = load_scene(write_scene(tmp_path / "mine", "map.yaml"))
    assert resolve_path(scene.body.robot.urdf, scene.base_dir) == paths.URDF_DIR / "diffbot.urdf"
    own = tmp_path / "mine" / "urdf" / "diffbot.urdf"
    own.parent.mkdir()
    own.write_text((paths.URDF_DIR / "diffbot.urdf").read_text())
    assert resolve_path(scene.body.robot.urdf, scene.base_dir) == own  # a robot beside the scene wins


@pytest.mark.parametrize("suffix", [".png", ".pgm"])
def test_an_image_given_as_the_map_says_a_ros_map_yaml_is_expected(
    tmp_path: Path, capsys: pytest.CaptureFixture, suffix: str
) -> None:
    write_map(tmp_path, 50, 40)
    image = tmp_path / f"room{suffix}"
    Image.open(tmp_path / "map.png").save(image)
    scene_file = write_scene(tmp_path, image.name)
    assert main(["run", str(scene_file), "--no-log"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    line = err[0]
    assert line.startswith(f"gridnav: error: {scene_file}: world.map: {image.name} is an image")
    assert "a ROS map YAML is expected" in line
    example = yaml.safe_load(line[line.index("{") :])  # the example is valid YAML, ready to save
    assert set(example) == {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"}
    assert example["image"] == image.name


def test_load_ros_map_on_an_image_says_so_whatever_its_name(tmp_path: Path) -> None:
    write_map(tmp_path, 20, 10)
    disguised = tmp_path / "map.yml"
    disguised.write_bytes((tmp_path / "map.png").read_bytes())
    with pytest.raises(BadInput, match=r"map\.yml is an image; a ROS map YAML is expected"):
        load_ros_map(disguised)
