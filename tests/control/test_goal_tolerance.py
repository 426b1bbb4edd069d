"""The scene's goal tolerance reaches the controllers: a coarser tolerance ends the run earlier, reached."""

from __future__ import annotations

import math

import pytest
from helpers.unicycle import OPEN_GRID, context, drive

from gridnav_bullet.control.pure_pursuit import make_pure_pursuit
from gridnav_bullet.control.tunnel import make_tunnel
from gridnav_bullet.interfaces import GOAL_TOLERANCE, Path, PathNode, goal_radius
from gridnav_bullet.recording import read
from gridnav_bullet.run.runner import run
from gridnav_bullet.scene import scene_from_dict

#: an 8 x 4 m room, start and goal 5.5 m apart
ROOM = {
    "name": "room",
    "world": {
        "bounds": [0, 0, 8, 4],
        "walls": [[0, 0, 8, 0.1], [0, 3.9, 8, 4], [0, 0, 0.1, 4], [7.9, 0, 8, 4]],
    },
    "start": [1.0, 2.0, 0.0],
    "goal": [6.5, 2.0],
}
STRAIGHT = Path(tuple(PathNode(x, 0.0, 0.0, 1.0, 0.5) for x in (0.0, 1.0, 2.0, 3.0)), 3.0)


def test_goal_radius_keeps_the_default_and_follows_the_scene() -> None:
    assert goal_radius(0.1, GOAL_TOLERANCE) == pytest.approx(0.1)
    assert goal_radius(0.1, 1.0) == pytest.approx(0.8)  # the 0.2 m left for the estimate's error stays
    assert goal_radius(0.15, 0.15) == pytest.approx(0.075)  # finer: in proportion
    assert goal_radius(0.15, 0.15) < 0.15


def _stop_distance(make, params: dict, tolerance: float) -> float:
    """Drive the exact unicycle along STRAIGHT until the controller says done; its distance to the goal."""
    ctrl = make(params, context(goal_tolerance=tolerance))
    ctrl.follow(STRAIGHT, OPEN_GRID)
    poses, outs = drive(ctrl, 2000)
    assert outs[-1].status != "active", "never done"
    assert outs[-1].status == "done", outs[-1].reason
    return math.hypot(3.0 - poses[-1].x, poses[-1].y)


@pytest.mark.parametrize(
    ("make", "params"), [(make_pure_pursuit, {}), (make_tunnel, {"goal_reach": 0.1})], ids=["pp", "tunnel"]
)
def test_the_controllers_stop_inside_the_scenes_tolerance(make, params) -> None:
    default = _stop_distance(make, params, GOAL_TOLERANCE)
    coarse = _stop_distance(make, params, 1.0)
    assert default <= 0.15 + 1e-9
    assert 0.5 < coarse <= 1.0  # stopped for the scene's 1.0 m, not for the controller's own reach


@pytest.mark.parametrize("stack", ["paper", "baseline"])
def test_a_coarse_goal_tolerance_ends_the_run_earlier_and_reached(stack, tmp_path) -> None:
    runs = {}
    for tol in (GOAL_TOLERANCE, 1.0):
        scene = scene_from_dict({**ROOM, "stack": stack, "goal_tolerance": tol})
        result = run(scene, log_path=tmp_path / f"{tol}.mcap")
        assert result.outcome == "reached", result.line()
        x, y, _ = read(result.log_path).pose_true.xyt[-1]
        runs[tol] = (result.metrics.sim_time, math.hypot(x - scene.goal.x, y - scene.goal.y))
    (t_fine, d_fine), (t_coarse, d_coarse) = runs[GOAL_TOLERANCE], runs[1.0]
    assert d_fine <= GOAL_TOLERANCE and GOAL_TOLERANCE < d_coarse <= 1.0
    assert t_coarse < t_fine - 0.5  # at least half a second earlier (about 0.5 m at the goal's speeds)
