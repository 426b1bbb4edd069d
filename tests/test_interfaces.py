"""Message helpers: covariance summaries and scan geometry against direct computations."""

from __future__ import annotations

import math

import numpy as np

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
