"""Resource limits (gridnav_bullet/limits.py) checked when the parameters are validated: one line naming the
field and the limit, exit 2, before anything large is allocated."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from gridnav_bullet import limits
from gridnav_bullet.errors import BadInput
from gridnav_bullet.grid import load_ros_map
from gridnav_bullet.scene import load_scene

REPO = Path(__file__).resolve().parents[2]


def _cap_memory() -> (
    None
):  # in the child: 3 GB of address space, so a large allocation fails, not the machine
    resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))


@pytest.mark.skipif(sys.platform != "linux", reason="RLIMIT_AS is enforced on Linux")
def test_a_hundred_million_particles_is_one_line_and_exit_2_at_once(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "gridnav_bullet", "run", "--no-log", "--set", "localizer.particles=100000000"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=_cap_memory,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.strip() == (
        "gridnav: error: --set: localizer.particles: must be at most 200,000, got 100,000,000 (each particle "
        "is scored against every used beam of every scan: see gridnav_bullet/limits.py)"
    )


@pytest.mark.parametrize("particles", [200_001, 1_000_000])
def test_more_particles_than_the_limit_are_refused_when_the_scene_loads(particles: int) -> None:
    with pytest.raises(BadInput) as exc:
        load_scene("scene1", [f"localizer.particles={particles}"])
    assert exc.value.source == "--set" and exc.value.field == "localizer.particles"
    assert f"{limits.MAX_PARTICLES:,}" in exc.value.message


def test_the_limit_itself_loads_with_every_beam_of_the_default_lidar() -> None:
    scene = load_scene("scene1", [f"localizer.particles={limits.MAX_PARTICLES}", "localizer.max_beams=0"])
    assert scene.build("localizer").params.particles == limits.MAX_PARTICLES


def test_particles_times_the_beams_of_a_dense_lidar_is_refused_naming_both() -> None:
    """3,000 particles are few, but scoring all 16,000 beams of a scan with each is 48 million pairs."""
    dense = ["robot.lidar.beams_min=15000", "robot.lidar.beams_max=16000", "localizer.max_beams=0"]
    with pytest.raises(BadInput) as exc:
        load_scene("scene1", [*dense, "localizer.particles=3000"])
    assert exc.value.field == "localizer.particles"
    assert "3,000 particles x 16,000 beams" in exc.value.message and "30,000,000" in exc.value.message
    assert load_scene("scene1", [*dense, "localizer.particles=1000"])  # 16 million pairs: within the limit
    assert load_scene("scene1", [*dense[:2], "localizer.particles=3000"])  # only 60 beams scored: fine


def test_a_map_image_too_large_is_refused_from_its_header(tmp_path: Path) -> None:
    """The header says 7,000 x 6,000 px (42 million): refused before a pixel is decoded."""
    (tmp_path / "huge.pgm").write_bytes(b"P5\n7000 6000\n255\n" + bytes(1000))
    doc = {
        "image": "huge.pgm",
        "resolution": 0.05,
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    (tmp_path / "huge.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(BadInput) as exc:
        load_ros_map(tmp_path / "huge.yaml")
    assert exc.value.field == "image"
    assert (
        "7,000 x 6,000 px is too large" in exc.value.message
        and f"{limits.MAX_MAP_PIXELS:,}" in exc.value.message
    )
