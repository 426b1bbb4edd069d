"""Message helpers: covariance summaries and scan geometry against direct computations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.interfaces import Estimate, Scan


def test_position_std_is_the_larger_axis_of_the_position_covariance():
    rng = np.random.default_rng(0)
    for _ in range(200):
        a = rng.normal(size=(3, 3))
        cov = a @ a.T
        est = Estimate(0.0, Pose2(0.0, 0.0), cov)
        assert math.isclose(est.position_std, math.sqrt(np.linalg.eigvalsh(cov[:2, :2]).max()), rel_tol=1e-9)
        assert math.isclose(est.heading_std, math.sqrt(cov[2, 2]))
    assert Estimate(0.0, Pose2(0.0, 0.0)).position_std == 0.0


def test_scan_points_in_map_through_a_mounted_sensor():
    scan = Scan(
        0.0,
        angles=np.array([0.0, math.pi / 2, 1.0]),
        ranges=np.array([2.0, 1.0, np.inf]),
        range_min=0.05,
        range_max=8.0,
        sensor_pose=Pose2(0.1, 0.0, 0.0),
    )
    pts = scan.points_in_map(Pose2(1.0, 1.0, math.pi / 2))  # robot faces +y
    np.testing.assert_allclose(pts, [[1.0, 3.1], [0.0, 1.1]], atol=1e-12)  # the no-return beam is left out


def test_scan_points_in_base_are_computed_once_and_read_only() -> None:
    angles = np.linspace(-np.pi, np.pi, 8, endpoint=False)
    ranges = np.array([1.0, np.inf, 2.0, 0.01, 3.0, 1.5, np.inf, 0.5])
    scan = Scan(0.0, angles, ranges, 0.05, 8.0, Pose2(0.1, 0.0, 0.2))
    first = scan.points_in_base()
    assert scan.points_in_base() is first
    v = np.isfinite(ranges) & (ranges >= 0.05)
    a = angles[v] + 0.2
    np.testing.assert_allclose(first, np.stack([0.1 + ranges[v] * np.cos(a), ranges[v] * np.sin(a)], -1))
    with pytest.raises(ValueError):
        first[0, 0] = 5.0
