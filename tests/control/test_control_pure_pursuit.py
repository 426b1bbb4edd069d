"""The pure pursuit baseline on a kinematic unicycle (no physics)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.unicycle import DT, OPEN_GRID, context, drive, node_path, xy_noise

from gridnav_bullet.control.pure_pursuit import make_pure_pursuit
from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2, point_segment_distance
from gridnav_bullet.interfaces import Estimate, Scan


def _scan_with_points(points: np.ndarray, stamp: float = 0.0) -> Scan:
    return Scan(
        stamp, np.arctan2(points[:, 1], points[:, 0]), np.hypot(points[:, 0], points[:, 1]), 0.05, 8.0
    )


L_PATH = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (2.0, 2.0), (1.0, 2.0)]


def test_follows_an_l_shaped_path_to_the_goal() -> None:
    ctrl = make_pure_pursuit({}, context())
    path = node_path(L_PATH)
    ctrl.follow(path, OPEN_GRID)
    poses, outs = drive(ctrl, 600)
    end = poses[-1]
    assert outs[-1].status == "done"
    assert math.hypot(end.x - 1.0, end.y - 2.0) <= 0.15 + 0.5 * DT
    xy = np.array([(p.x, p.y) for p in poses])
    pts = path.xy()
    dev = np.min([point_segment_distance(xy, pts[i], pts[i + 1]) for i in range(len(pts) - 1)], axis=0)
    assert dev.max() < 0.35  # corner cutting stays below the lookahead
    assert all(abs(o.command.v) <= 0.5 + 1e-12 for o in outs)


def test_rotates_in_place_when_the_lookahead_point_is_behind() -> None:
    ctrl = make_pure_pursuit({}, context())
    ctrl.follow(node_path([(0.0, 0.0), (2.0, 0.0)]), OPEN_GRID)
    out = ctrl.step(Estimate(0.0, Pose2(0.0, 0.0, math.pi)), None, 0.0)
    assert out.command.v == 0.0 and abs(out.command.omega) > 0.0
    _, outs = drive(ctrl, 400, Pose2(0.0, 0.0, math.pi))
    assert outs[-1].status == "done"


def test_speed_is_the_node_speed_capped_by_the_robot() -> None:
    ctrl = make_pure_pursuit({"slowdown_distance": 0.0}, context())
    ctrl.follow(node_path([(0.0, 0.0), (5.0, 0.0)], speed=2.0), OPEN_GRID)
    out = ctrl.step(Estimate(0.0, Pose2(0.0, 0.0, 0.0)), None, 0.0)
    assert out.command.v == pytest.approx(0.5) and out.command.omega == pytest.approx(0.0)
    slow = make_pure_pursuit({"slowdown_distance": 0.0}, context())
    slow.follow(node_path([(0.0, 0.0), (5.0, 0.0)], speed=0.25), OPEN_GRID)
    assert slow.step(Estimate(0.0, Pose2(0.0, 0.0, 0.0)), None, 0.0).command.v == pytest.approx(0.25)


def test_slows_near_the_goal() -> None:
    ctrl = make_pure_pursuit({}, context())
    ctrl.follow(node_path([(0.0, 0.0), (3.0, 0.0)]), OPEN_GRID)
    far = ctrl.step(Estimate(0.0, Pose2(0.5, 0.0, 0.0)), None, 0.0).command.v
    near = ctrl.step(Estimate(0.05, Pose2(2.6, 0.0, 0.0)), None, 0.05).command.v
    assert near < far


def test_noisy_estimate_changes_the_command_almost_every_step() -> None:
    """The property the paper criticises, measured so the tunnel controller has something to beat."""
    ctrl = make_pure_pursuit({}, context())
    ctrl.follow(node_path([(0.0, 0.0), (4.0, 0.0)]), OPEN_GRID)
    _, outs = drive(ctrl, 200, estimate_at=xy_noise(np.random.default_rng(3), 0.05))
    assert outs[-1].status == "done"
    assert sum(o.issued for o in outs) > 0.8 * len(outs)


def test_safety_stop_asks_for_a_replan_on_more_than_n_points_ahead() -> None:
    ctrl = make_pure_pursuit({"stop_points": 4}, context())
    ctrl.follow(node_path([(0.0, 0.0), (3.0, 0.0)]), OPEN_GRID)
    est = Estimate(0.0, Pose2(0.0, 0.0, 0.0))
    wall = np.stack([np.full(5, 0.35), np.linspace(-0.2, 0.2, 5)], axis=-1)
    assert ctrl.step(est, _scan_with_points(wall[:4]), 0.0).status == "active"
    behind = _scan_with_points(np.vstack([wall[:4], -wall]))  # points behind do not count
    assert ctrl.step(est, behind, 0.05).status == "active"
    out = ctrl.step(est, _scan_with_points(wall), 0.1)
    assert out.status == "replan" and out.command.v == 0.0 and out.command.omega == 0.0
    assert [e.kind for e in out.events] == ["obstacle_stop"]


def test_replans_are_bounded() -> None:
    ctrl = make_pure_pursuit({"max_replans": 2}, context())
    wall = _scan_with_points(np.stack([np.full(6, 0.3), np.linspace(-0.2, 0.2, 6)], axis=-1))
    statuses = []
    for k in range(3):
        ctrl.follow(node_path([(0.0, 0.0), (3.0, 0.0)]), OPEN_GRID)
        statuses.append(ctrl.step(Estimate(k, Pose2(0.0, 0.0, 0.0)), wall, float(k)).status)
    assert statuses == ["replan", "replan", "stuck"]


def test_step_before_follow_is_an_error() -> None:
    with pytest.raises(RuntimeError):
        make_pure_pursuit({}, context()).step(Estimate(0.0, Pose2(0.0, 0.0)), None, 0.0)


@pytest.mark.parametrize("params", [{"lookahead": 0.0}, {"rotate_angle": 4.0}, {"lookahed": 1.0}])
def test_bad_parameters_name_the_field(params: dict) -> None:
    with pytest.raises(BadInput) as info:
        make_pure_pursuit(params, context())
    assert next(iter(params)) in str(info.value)


def test_a_route_weaving_between_posts_is_followed_within_6_cm() -> None:
    # a sidestep of 0.4 m over 0.4 m (a row of posts passed through a gap offset from the last one): the
    # default lookahead keeps the body within 6 cm of the route (0.6 m cut it by 10 cm)
    points = [(0.0, 0.0), (1.0, 0.0), (1.4, 0.4), (2.4, 0.4), (2.8, 0.0), (4.0, 0.0)]
    ctrl = make_pure_pursuit({}, context())
    ctrl.follow(node_path(points), OPEN_GRID)
    poses, outs = drive(ctrl, 2000)
    assert outs[-1].status == "done"
    xy = np.array(points)
    deviation = max(
        min(point_segment_distance(np.array([p.x, p.y]), a, b) for a, b in zip(xy[:-1], xy[1:], strict=True))
        for p in poses
    )
    assert deviation < 0.06
