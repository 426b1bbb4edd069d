"""End-to-end runs in pybullet: every scene reaches its goal, runs are reproducible, logs are complete."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gridnav_bullet.run.runner import run
from gridnav_bullet.scene import load_scene, scene_from_dict

REPO = Path(__file__).resolve().parents[2]
PAPER_SCENES = ["scene1", "scene2", "scene3"]


@pytest.mark.parametrize("stack", ["baseline", "paper"])
@pytest.mark.parametrize("name", PAPER_SCENES)
def test_scene_reaches_goal_with_truth(name, stack, tmp_path):
    scene = load_scene(name, [f"stack={stack}", "localizer.type=truth"])
    result = run(scene, out_dir=tmp_path)
    assert result.outcome == "reached", result.line()
    assert result.metrics.contacts == 0
    assert result.metrics.min_clearance > 0.0
    assert result.log_path is not None and result.log_path.exists()


def test_same_seed_same_run_bit_for_bit(tmp_path):
    scene = load_scene("scene1", ["localizer.type=noisy", "localizer.level=0.1"])
    a = run(scene, seed=4, log_path=tmp_path / "a.mcap")
    b = run(scene, seed=4, log_path=tmp_path / "b.mcap")
    c = run(scene, seed=5, record=False)
    from gridnav_bullet.recording import read

    la, lb = read(a.log_path), read(b.log_path)
    assert np.array_equal(la.pose_true.xyt, lb.pose_true.xyt)
    assert np.array_equal(la.pose_estimate.xyt, lb.pose_estimate.xyt)
    assert a.metrics.path_length == b.metrics.path_length
    assert a.metrics.min_clearance == b.metrics.min_clearance
    assert c.metrics.path_length != a.metrics.path_length


def test_new_obstacle_is_never_spawned_on_the_robot(tmp_path):
    # the obstacle is due at t = 0 right where the robot stands: it must wait until the robot has left
    doc = {
        "name": "spawn_on_robot",
        "world": {
            "bounds": [0, 0, 8, 4],
            "walls": [[0, 0, 8, 0.1], [0, 3.9, 8, 4], [0, 0, 0.1, 4], [7.9, 0, 8, 4]],
        },
        "start": [1.0, 2.0, 0.0],
        "goal": [6.5, 2.0],
        "stack": "baseline",
        "events": [{"type": "spawn_obstacle", "rect": [0.7, 1.7, 1.3, 2.3], "at_time": 0.0}],
    }
    result = run(scene_from_dict(doc), out_dir=tmp_path)
    from gridnav_bullet.recording import read

    kinds = [e.kind for e in read(result.log_path).events]
    assert "spawn_deferred" in kinds
    assert "obstacle_spawned" in kinds
    assert kinds.index("spawn_deferred") < kinds.index("obstacle_spawned")
    assert result.metrics.contacts == 0


@pytest.mark.parametrize("stack", ["baseline", "paper"])
def test_open_space_beyond_the_lidars_range_is_driven_through(stack, tmp_path):
    # the hall's walls are more than range_max away along the whole route: every beam has no return, which
    # is free space (not a sensor fault): no sensor_timeout, and the run ends at the goal
    scene = load_scene("hall", [f"stack={stack}"])
    result = run(scene, out_dir=tmp_path)
    assert result.outcome == "reached", result.line()
    assert result.metrics.contacts == 0
    from gridnav_bullet.recording import read

    log = read(result.log_path)
    assert "sensor_timeout" not in [e.kind for e in log.events]
    assert np.mean([np.isposinf(s.ranges).mean() for s in log.scans]) > 0.99  # the hall really is open
