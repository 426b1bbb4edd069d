"""What only the EKF localizer (localization/kalman.py) does, end to end on synthesized scans (no physics):
a covariance consistent with the error (NEES), the kidnapped robot, a scan with no returns, the outlier
gate, flat (corridor) matches, map updates and a bad parameter on the command line; and its parts against
oracles (the motion Jacobians, the surface's spread). Convergence and tracking, unmapped obstacles, the
standing robot, the shared maps, the protocols, determinism and bad parameters are the suite both
localizers pass (test_localizers.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.localizer_room import RANGE_MAX, RANGE_MIN, RESOLUTION, ROOM_RECTS, lidar, room
from helpers.localizers import STILL, make_ekf, run_route

from gridnav_bullet.geometry import Pose2, wrap_angle
from gridnav_bullet.grid import rasterize_rects
from gridnav_bullet.interfaces import Odometry, Scan
from gridnav_bullet.localization.kalman import flat_directions, motion_jacobians, surface_spread
from gridnav_bullet.localization.motion import OdometryNoise, motion_variances, odometry_delta
from gridnav_bullet.localization.scan_match import SearchPass


def test_reported_covariance_is_consistent_with_the_error() -> None:
    """NEES (3 dof: mean 3, 5 % above 7.81 when consistent), pooled over 4 seeds after the first 3 s.
    Measured (the start told 0.25 m off): mean 3.6-3.9 per seed, 8 % of the steps above 7.81. With the
    map's bias left out of the model (map_bias_length 1 mm: each match's offset independent of the last)
    the same runs give a mean of 11-15 and 40 % of the steps above 7.81."""
    pooled = np.concatenate(
        [run_route(make_ekf(), seed, Pose2(0.0, 0.0, 0.0)).nees()[60:] for seed in range(4)]
    )
    assert 1.5 < pooled.mean() < 6.0
    assert (pooled > 7.81).mean() < 0.15
    white = np.concatenate(
        [
            run_route(make_ekf(map_bias_length=1e-3), seed, Pose2(0.0, 0.0, 0.0)).nees()[60:]
            for seed in range(2)
        ]
    )
    assert white.mean() > 2.0 * pooled.mean()


def test_small_kidnap_is_reported_lost_then_recovered_by_the_wide_search() -> None:
    grid = room()
    a = Pose2(1.0, 1.0, 0.0)
    b = a.compose(Pose2(0.35, -0.25, 0.15))  # inside the widest window (0.6 m, 0.3 rad)
    rng = np.random.default_rng(2)
    kf = make_ekf()
    kf.reset(a, grid)
    for k in range(10):
        kf.predict(STILL)
        kf.correct(lidar(grid, a, 0.1 * k, rng))
        assert not kf.estimate().lost
    held = kf.estimate()
    lost_at = recovered_at = None
    for k in range(10, 30):
        kf.predict(STILL)
        kf.correct(lidar(grid, b, 0.1 * k, rng))
        e = kf.estimate()
        if lost_at is None and e.lost:
            lost_at = k - 10
        if lost_at is not None and recovered_at is None and not e.lost:
            recovered_at = k - 10
        if k - 10 < kf.params.lost_after - 1:
            # rejected scans do not move the estimate: it stays where the robot was
            assert e.pose == held.pose and not e.lost
    assert lost_at == kf.params.lost_after - 1  # the scan that completes lost_after rejections
    assert recovered_at == lost_at + 1  # the next scan's wide search finds the robot
    e = kf.estimate()
    assert not e.lost and e.pose.distance_to(b) < 0.05 and abs(wrap_angle(e.pose.theta - b.theta)) < 0.03
    assert kf.health()["recovered"] == 1


def test_far_kidnap_is_reported_lost_and_stays_lost() -> None:
    """An EKF has one hypothesis: 3.8 m away and turned by 2 rad, the robot is beyond the wide search.
    It must say so instead of locking onto a wrong fit."""
    grid = room()
    a, b = Pose2(1.0, 1.0, 0.0), Pose2(4.0, 3.3, 2.0)
    rng = np.random.default_rng(2)
    kf = make_ekf()
    kf.reset(a, grid)
    for k in range(10):
        kf.predict(STILL)
        kf.correct(lidar(grid, a, 0.1 * k, rng))
    lost = []
    for k in range(10, 40):
        kf.predict(STILL)
        kf.correct(lidar(grid, b, 0.1 * k, rng))
        lost.append(kf.estimate().lost)
    assert lost.index(True) == kf.params.lost_after - 1
    assert all(lost[kf.params.lost_after - 1 :])
    assert kf.health()["recovered"] == 0


def test_a_single_outlier_scan_is_rejected_by_the_gate() -> None:
    grid = room()
    a = Pose2(1.0, 1.0, 0.0)
    rng = np.random.default_rng(4)
    kf = make_ekf(update_min_d=0.0)
    kf.reset(a, grid)
    for k in range(8):
        kf.predict(STILL)
        kf.correct(lidar(grid, a, 0.1 * k, rng))
    before = kf.estimate()
    # one scan seen from 0.12 m and 0.06 rad away: inside the search window, far outside the gate
    kf.correct(lidar(grid, a.compose(Pose2(0.08, 0.09, 0.06)), 0.8, rng))
    after, h = kf.estimate(), kf.health()
    assert h["rejected"] == 1 and h["rejected_in_row"] == 1 and not after.lost
    assert h["last_mahalanobis"] > 16.27  # chi-square 3 dof at 0.999
    assert after.pose == before.pose
    np.testing.assert_array_equal(after.covariance, before.covariance)
    kf.correct(lidar(grid, a, 0.9, rng))
    assert kf.health()["rejected_in_row"] == 0


def test_a_scan_with_no_returns_changes_nothing_and_the_covariance_grows_with_the_motion() -> None:
    grid = room()
    rng = np.random.default_rng(1)
    kf = make_ekf()
    kf.reset(Pose2(1.0, 1.0, 0.0), grid)
    kf.predict(STILL)
    kf.correct(lidar(grid, Pose2(1.0, 1.0, 0.0), 0.0, rng))
    before = kf.estimate()
    dark = Scan(
        0.1, np.linspace(-math.pi, math.pi, 130, endpoint=False), np.full(130, np.inf), RANGE_MIN, RANGE_MAX
    )
    kf.correct(dark)
    e = kf.estimate()
    assert e.pose == before.pose and not e.lost
    np.testing.assert_array_equal(e.covariance, before.covariance)
    assert kf.health()["blind"] == 1 and kf.health()["rejected"] == 0
    for k in range(1, 11):  # 1 m straight ahead in the dark: odometry only
        kf.predict(Odometry(0.1 * k, Pose2(0.1 * k, 0.0, 0.0), 0.5, 0.0))
        kf.correct(dark)
    e = kf.estimate()
    expected = before.pose.compose(Pose2(1.0, 0.0, 0.0))
    assert e.pose.distance_to(expected) < 1e-12 and e.pose.theta == before.pose.theta and not e.lost
    # along the heading the variance grew by alpha3 * trans^2 per 0.1 m step (no rotation: nothing else;
    # the heading's uncertainty spreads across the track, not along it)
    u = np.array([math.cos(e.pose.theta), math.sin(e.pose.theta)])
    grown = u @ (e.covariance[:2, :2] - before.covariance[:2, :2]) @ u
    assert grown == pytest.approx(10 * kf.params.motion.alpha3 * 0.1**2, rel=1e-9)
    assert e.position_std > before.position_std


def test_a_corridor_leaves_its_axis_out_of_the_measurement() -> None:
    """In a 1.2 m wide corridor, 20 m long, a scan pins the robot across the corridor and in heading but
    not along it: the match measures two directions; the along-corridor std keeps growing with the motion."""
    corridor = rasterize_rects(
        [(0.0, 0.0, 20.0, 0.2), (0.0, 1.4, 20.0, 1.6)], RESOLUTION, (0.0, 0.0, 20.0, 1.6)
    )
    rng = np.random.default_rng(3)
    kf = make_ekf()
    start = Pose2(5.0, 0.8, 0.0)
    kf.reset(start, corridor)
    for k in range(40):  # 4 m along the corridor
        pose = Pose2(5.0 + 0.1 * k, 0.8, 0.0)
        kf.predict(Odometry(0.1 * k, Pose2(0.1 * k, 0.0, 0.0), 1.0, 0.0))
        scan = lidar(corridor, pose, 0.1 * k, rng)
        scan = Scan(
            scan.stamp, scan.angles, np.where(scan.ranges > 4.0, np.inf, scan.ranges), RANGE_MIN, RANGE_MAX
        )
        kf.correct(scan)
    e, h = kf.estimate(), kf.health()
    assert h["flat"] >= h["updates"] - kf.params.settle_updates > 0 and h["rejected"] == 0
    assert math.sqrt(e.covariance[1, 1]) < 0.03  # across the corridor: measured
    assert math.sqrt(e.covariance[0, 0]) > 0.1  # along it: 4 m of odometry noise, never measured
    assert abs(e.pose.y - 0.8) < 0.03


def test_motion_jacobians_against_finite_differences() -> None:
    delta = odometry_delta(Pose2(0.0, 0.0, 0.0), Pose2(0.3, 0.1, 0.4))
    theta = 0.7
    g, v = motion_jacobians(theta, delta)

    def move(state: np.ndarray, u: np.ndarray) -> np.ndarray:
        h = state[2] + u[0]
        return np.array([state[0] + u[1] * math.cos(h), state[1] + u[1] * math.sin(h), h + u[2]])

    x0, u0, eps = np.array([1.0, 2.0, theta]), np.array([delta.rot1, delta.trans, delta.rot2]), 1e-6
    num_g = np.column_stack(
        [(move(x0 + eps * e, u0) - move(x0 - eps * e, u0)) / (2 * eps) for e in np.eye(3)]
    )
    num_v = np.column_stack(
        [(move(x0, u0 + eps * e) - move(x0, u0 - eps * e)) / (2 * eps) for e in np.eye(3)]
    )
    np.testing.assert_allclose(g, num_g, atol=1e-8)
    np.testing.assert_allclose(v, num_v, atol=1e-8)
    # the predicted covariance grows by V M V^T with the motion model's variances
    m = np.diag(motion_variances(delta, OdometryNoise()))
    assert np.all(np.linalg.eigvalsh(v @ m @ v.T) >= -1e-15)


def test_surface_spread_recovers_a_gaussian_and_flags_a_flat_direction() -> None:
    """A synthetic surface: K / scale * fit = dx^2 / (2 sx^2) + dtheta^2 / (2 st^2), flat in y. The
    weighted spread gives sx^2 and st^2 (+ the grid's step^2 / 12) and the flat y is left out."""
    step, turn, reach, span = 0.01, 0.005, 0.3, 0.1
    offsets = np.arange(-30, 31) * step
    ox, oy = np.meshgrid(offsets, offsets, indexing="ij")
    xy = np.column_stack([2.0 + ox.ravel(), 3.0 + oy.ravel()])
    thetas = 0.5 + np.arange(-20, 21) * turn
    sx, st, points, scale = 0.03, 0.012, 50, 0.05
    fits = (scale / points) * (
        ((xy[:, 0] - 2.0) ** 2)[None] / (2 * sx**2) + ((thetas - 0.5) ** 2)[:, None] / (2 * st**2)
    )
    sp = SearchPass(xy, thetas, fits, step, turn, reach, span)
    mean, cov = surface_spread(sp, points, scale)
    np.testing.assert_allclose(mean, [2.0, 3.0, 0.5], atol=1e-9)
    assert cov[0, 0] == pytest.approx(sx**2 + step**2 / 12, rel=0.01)
    assert cov[2, 2] == pytest.approx(st**2 + turn**2 / 12, rel=0.01)
    measured, flat = flat_directions(cov, sp, 0.45)
    assert measured.shape == (3, 2) and flat.shape == (3, 1)
    np.testing.assert_allclose(np.abs(flat[:, 0]), [0.0, 1.0, 0.0], atol=1e-9)


def test_update_map_matches_later_scans_against_the_new_map() -> None:
    # walls 0.5 m around the robot on three sides that the reset map does not hold: most beams hit them
    pose = Pose2(4.0, 2.5, 0.0)
    boxed = rasterize_rects(
        [*ROOM_RECTS, (3.3, 1.9, 4.7, 2.0), (3.3, 3.0, 4.7, 3.1), (4.5, 1.9, 4.6, 3.1)],
        RESOLUTION,
        (0, 0, 8, 6),
    )
    rng = np.random.default_rng(0)
    kf = make_ekf(update_min_d=0.0)
    with pytest.raises(RuntimeError, match="reset"):
        kf.update_map(boxed)
    kf.reset(pose, room())
    kf.predict(STILL)
    kf.correct(lidar(boxed, pose, 0.0, rng))
    h = kf.health()
    assert h["rejected"] == 1 and h["updates"] == 0  # the scan does not fit the old map
    kf.update_map(boxed)
    kf.correct(lidar(boxed, pose, 0.1, rng))
    h = kf.health()
    assert h["updates"] == 1 and h["rejected_in_row"] == 0 and h["last_median_distance"] < 0.05
    assert kf.estimate().pose.distance_to(pose) < 0.04


def test_bad_parameters_on_the_command_line_are_one_line_and_exit_2(capsys: pytest.CaptureFixture) -> None:
    from gridnav_bullet import cli

    assert cli.main(["run", "scene1", "--set", "localizer.type=ekf", "--set", "localizer.lost_after=0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "localizer.lost_after" in err[0] and "must be >= 1" in err[0]
