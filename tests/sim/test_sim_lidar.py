"""Lidar: beam layout, analytic ranges, self-filtering, noise, dropouts, faults (real pybullet rays)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.registry import parse_params
from gridnav_bullet.sim.lidar import Lidar, LidarParams, beam_angles
from gridnav_bullet.sim.robot import DEFAULT_URDF, DriveParams, Robot
from gridnav_bullet.sim.world import World

WALL_X = 2.0  # m, the near face of the test wall
WALL = (WALL_X, -20.0, WALL_X + 0.5, 20.0)


ORIGIN = Pose2(0.0, 0.0, 0.0)


def rig(rects=(), start=ORIGIN, seed=0, **lidar) -> tuple[World, Robot, Lidar]:
    world = World(rects)
    robot = Robot(world, DEFAULT_URDF, start, DriveParams(), np.random.default_rng(seed))
    return world, robot, Lidar(world, robot, LidarParams(**lidar), np.random.default_rng(seed + 1))


def wall_ranges(laser: Pose2, angles: np.ndarray, range_max: float) -> np.ndarray:
    """Oracle: distance from the laser along each beam to the plane x = WALL_X; inf when not hit."""
    c = np.cos(laser.theta + angles)
    with np.errstate(divide="ignore"):
        d = np.where(c > 0, (WALL_X - laser.x) / c, np.inf)
    return np.where(d <= range_max, d, np.inf)


def test_beam_angles_are_evenly_spaced_over_the_circle() -> None:
    a = beam_angles(128)
    assert a[0] == -math.pi and a[-1] < math.pi
    np.testing.assert_allclose(np.diff(a), 2 * math.pi / 128)


def test_beam_count_stays_within_bounds_and_varies() -> None:
    world, _, lidar = rig()
    with world:
        counts = {len(lidar.scan(0.0).ranges) for _ in range(200)}
    assert min(counts) >= 120 and max(counts) <= 140 and len(counts) > 10


def test_rays_never_hit_the_robot() -> None:
    world, _, lidar = rig(noise_std=0.05, range_min=0.0)
    with world:
        world.step(30)
        for _ in range(5):
            scan = lidar.scan(world.time)
            assert np.all(np.isinf(scan.ranges))
            assert not scan.valid.any()


@pytest.mark.parametrize("pose", [Pose2(0.0, 0.0, 0.0), Pose2(-0.5, 0.7, 0.6), Pose2(1.0, -2.0, -2.5)])
def test_ranges_match_analytic_distance_to_a_wall(pose: Pose2) -> None:
    world, robot, lidar = rig(rects=[WALL], start=pose, noise_std=0.0)
    with world:
        laser = robot.true_pose()
        scan = lidar.scan(0.0)
    want = wall_ranges(laser, scan.angles, 8.0)
    np.testing.assert_array_equal(np.isfinite(scan.ranges), np.isfinite(want))
    hit = np.isfinite(want)
    assert hit.sum() > 20
    np.testing.assert_allclose(scan.ranges[hit], want[hit], atol=1e-4)
    assert scan.stamp == 0.0 and scan.range_max == 8.0


def test_frame_offset_moves_the_laser_and_is_reported() -> None:
    offset = (0.15, -0.05, math.pi / 2)
    world, robot, lidar = rig(rects=[WALL], start=Pose2(0.0, 0.0, -0.3), noise_std=0.0, frame_offset=offset)
    with world:
        truth = robot.true_pose()
        scan = lidar.scan(0.0)
    assert scan.sensor_pose == Pose2(*offset)
    np.testing.assert_allclose(scan.points_in_map(truth)[:, 0], WALL_X, atol=1e-4)
    laser = truth.compose(Pose2(*offset))
    np.testing.assert_allclose(scan.ranges, wall_ranges(laser, scan.angles, 8.0), atol=1e-4)


def test_range_limits() -> None:
    world, _, lidar = rig(rects=[WALL], noise_std=0.0, range_max=1.5)
    with world:
        assert np.all(np.isinf(lidar.scan(0.0).ranges))  # the wall is 2 m away
    world, robot, lidar = rig(rects=[WALL], noise_std=0.0, range_min=2.5)
    with world:
        scan = lidar.scan(0.0)
        want = wall_ranges(robot.true_pose(), scan.angles, 8.0)
    blind = want < 2.5  # the beams within +-36.9 degrees of the wall's normal
    assert blind.sum() > 10
    assert np.all(np.isnan(scan.ranges[blind]))  # a return inside range_min is no reading, not free space
    np.testing.assert_allclose(scan.ranges[~blind], want[~blind], atol=1e-4)


def test_noise_has_the_configured_spread() -> None:
    world, robot, lidar = rig(rects=[WALL], noise_std=0.02)
    with world:
        laser = robot.true_pose()
        errors = []
        for _ in range(40):
            scan = lidar.scan(0.0)
            want = wall_ranges(laser, scan.angles, 8.0)
            hit = np.isfinite(want) & (want < 7.9)
            errors.append(scan.ranges[hit] - want[hit])
    e = np.concatenate(errors)
    assert abs(e.mean()) < 0.002
    assert e.std() == pytest.approx(0.02, rel=0.1)


def test_dropout_loses_the_configured_fraction_of_returns() -> None:
    world, robot, lidar = rig(rects=[WALL], noise_std=0.0, dropout=0.3)
    with world:
        laser = robot.true_pose()
        lost = total = 0
        for _ in range(50):
            scan = lidar.scan(0.0)
            hit = np.isfinite(wall_ranges(laser, scan.angles, 8.0))
            total += hit.sum()
            lost += np.isnan(scan.ranges[hit]).sum()  # a dropout is no reading, not "no return"
    assert lost / total == pytest.approx(0.3, abs=0.04)


def test_faults_blackout_extra_dropout_and_spurious_returns() -> None:
    world, robot, lidar = rig(rects=[WALL], noise_std=0.0, dropout=0.5)
    with world:
        laser = robot.true_pose()
        lidar.set_fault(blackout=True)
        assert np.all(np.isnan(lidar.scan(0.0).ranges))  # no reading at all, not open space
        lidar.set_fault(blackout=False, dropout=1.0)
        assert np.all(np.isnan(lidar.scan(0.0).ranges))
        lidar.set_fault(dropout=0.0)
        assert lidar.faults.dropout == 0.0 and not lidar.faults.blackout
        lidar.set_fault(spurious=1.0)
        scan = lidar.scan(0.0)
        true = wall_ranges(laser, scan.angles, 8.0)
        returned = np.isfinite(scan.ranges)
        assert returned.sum() > 30  # the base dropout (0.5) still applies, the rest are spurious
        assert np.all(scan.ranges[returned] <= np.minimum(true, 8.0)[returned])
        assert np.all(scan.ranges[returned] >= 0.05)
        with pytest.raises(BadInput):
            lidar.set_fault(spurious=1.5)


def test_same_seed_same_scans() -> None:
    scans = []
    for _ in range(2):
        world, _, lidar = rig(rects=[WALL], noise_std=0.01, dropout=0.1, seed=5)
        with world:
            scans.append([lidar.scan(0.1 * k).ranges for k in range(5)])
    for a, b in zip(*scans, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    ("values", "field"),
    [
        ({"beams_min": 0}, "beams_min"),
        ({"beams_min": 150}, "beams_max"),
        ({"beams_max": 20000}, "beams_max"),
        ({"range_max": 0.01}, "range_max"),
        ({"noise_std": -1.0}, "noise_std"),
        ({"dropout": 1.5}, "dropout"),
        ({"rate": 0.0}, "rate"),
        ({"mount_height": 0.0}, "mount_height"),
    ],
)
def test_bad_lidar_params_name_the_field(values: dict, field: str) -> None:
    with pytest.raises(BadInput) as exc:
        parse_params(LidarParams, values)
    assert exc.value.field == field
