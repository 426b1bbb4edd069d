"""Scan-to-map registration (localization/scan_match.py): it undoes an estimate's error, ignores what is not
on the map, and leaves a good estimate alone."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import rasterize_rects
from gridnav_bullet.localization.raycast import synthesize_scan
from gridnav_bullet.localization.scan_match import MatchParams, register_scan

#: scene1's layout: a 12 x 8 m room, a wall with a door, four pieces of furniture
WALLS = [
    (0.0, 0.0, 12.0, 0.15),
    (0.0, 7.85, 12.0, 8.0),
    (0.0, 0.0, 0.15, 8.0),
    (11.85, 0.0, 12.0, 8.0),
    (5.925, 0.0, 6.075, 3.4),
    (5.925, 4.6, 6.075, 8.0),
    (2.2, 4.6, 3.6, 5.6),
    (0.15, 6.9, 2.0, 7.85),
    (8.0, 1.6, 9.6, 2.4),
    (10.6, 4.0, 11.85, 5.0),
]
BOUNDS = (0.0, 0.0, 12.0, 8.0)
GRID = rasterize_rects(WALLS, 0.05, BOUNDS)
ANGLES = np.linspace(-math.pi, math.pi, 130, endpoint=False)
TRUE = Pose2(3.0, 2.5, 0.4)


def scan_points(grid, pose: Pose2) -> np.ndarray:
    return synthesize_scan(grid, pose, ANGLES, range_max=8.0).points_in_base()


def test_an_offset_estimate_is_moved_back_onto_the_walls() -> None:
    points = scan_points(GRID, TRUE)
    wrong = Pose2(TRUE.x + 0.25, TRUE.y - 0.2, TRUE.theta + 0.08)
    m = register_scan(GRID, points, wrong, position_std=0.2, heading_std=0.05)
    assert m.accepted
    assert m.pose.distance_to(TRUE) < 0.04
    assert abs(m.pose.theta - TRUE.theta) < 0.015
    assert m.fit_after < 0.3 * m.fit_before
    dx, dy, dth = m.shift
    assert (dx, dy, dth) == pytest.approx((-0.25, 0.2, -0.08), abs=0.04)


def test_a_good_estimate_is_kept() -> None:
    points = scan_points(GRID, TRUE)
    m = register_scan(GRID, points, TRUE, position_std=0.2, heading_std=0.05)
    assert not m.accepted
    assert m.pose == TRUE and m.shift == (0.0, 0.0, 0.0)


def test_points_of_a_new_obstacle_do_not_pull_the_match() -> None:
    # the world has a box the map does not; the robot sees it, 1 m ahead
    world = rasterize_rects([*WALLS, (3.8, 2.6, 4.4, 3.4)], 0.05, BOUNDS)
    points = scan_points(world, TRUE)
    wrong = Pose2(TRUE.x - 0.2, TRUE.y + 0.15, TRUE.theta - 0.05)
    m = register_scan(GRID, points, wrong, position_std=0.2, heading_std=0.05)
    assert m.accepted
    assert m.pose.distance_to(TRUE) < 0.05


def test_the_window_bounds_the_shift() -> None:
    points = scan_points(GRID, TRUE)
    far = Pose2(TRUE.x + 0.5, TRUE.y, TRUE.theta)  # outside a 2.5 x 0.02 m = 0.1 m window (reach_min)
    m = register_scan(GRID, points, far, position_std=0.02, heading_std=0.01)
    # the coarse pass reaches 0.1 m per axis, the fine pass one coarse step (0.05 m) beyond
    assert max(abs(m.best.x - far.x), abs(m.best.y - far.y)) <= 0.1 + 0.05 + 1e-9


def test_too_few_points_keep_the_estimate() -> None:
    points = scan_points(GRID, TRUE)[:5]
    wrong = Pose2(TRUE.x + 0.2, TRUE.y, TRUE.theta)
    m = register_scan(GRID, points, wrong, position_std=0.2, heading_std=0.05)
    assert not m.accepted and m.pose == wrong and m.points == 5


@pytest.mark.filterwarnings("error")
def test_a_scan_without_returns_keeps_the_estimate() -> None:
    m = register_scan(GRID, np.zeros((0, 2)), TRUE, position_std=0.2, heading_std=0.05)
    assert not m.accepted and m.pose == TRUE and m.points == 0


@settings(max_examples=25, deadline=None)
@given(
    x=st.floats(1.0, 5.0),
    y=st.floats(1.0, 4.0),
    theta=st.floats(-math.pi, math.pi),
    ex=st.floats(-0.3, 0.3),
    ey=st.floats(-0.3, 0.3),
    eth=st.floats(-0.1, 0.1),
)
def test_the_match_never_fits_worse_than_the_estimate(x, y, theta, ex, ey, eth) -> None:
    truth = Pose2(x, y, theta)
    if GRID.clearance_at(np.array([x, y])) < 0.3:
        return  # inside or against furniture: no robot stands there
    points = scan_points(GRID, truth)
    est = Pose2(x + ex, y + ey, theta + eth)
    m = register_scan(GRID, points, est, position_std=0.15, heading_std=0.05)
    assert m.fit_after <= m.fit_before + 1e-12
    if m.accepted:
        assert m.pose.distance_to(truth) <= est.distance_to(truth) + 0.05


@pytest.mark.parametrize(
    ("field", "value"), [("cap", -1.0), ("coarse_step", 0.0), ("reach_max", 0.01), ("max_points", 0)]
)
def test_parameters_are_validated(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        MatchParams(**{field: value})
