"""The localizers' test room (no physics): an 8 x 6 m room with asymmetric furniture rasterized at 0.05 m,
the true poses of a drive along waypoints, drifting wheel odometry and 360 degree scans synthesized with
the numpy ray caster. Used by tests/localization/ and benchmarks/bench_localization.py;
tests/localization/test_localizer_room.py checks the room itself."""

from __future__ import annotations

import math

import numpy as np

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid, rasterize_rects
from gridnav_bullet.interfaces import Odometry, Scan
from gridnav_bullet.localization.raycast import synthesize_scan

RESOLUTION = 0.05  # m per cell
RANGE_MAX = 8.0
RANGE_MIN = 0.05
RANGE_STD = 0.01  # m, Gaussian range noise of the synthesized lidar
CONTROL_DT = 0.05  # s (20 Hz); a scan every second control step (10 Hz)

#: an 8 x 6 m room with asymmetric furniture (so no pose is ambiguous)
ROOM_RECTS = [
    (0.0, 0.0, 8.0, 0.2),
    (0.0, 5.8, 8.0, 6.0),
    (0.0, 0.0, 0.2, 6.0),
    (7.8, 0.0, 8.0, 6.0),
    (2.0, 1.5, 3.0, 2.5),
    (5.0, 3.0, 5.5, 5.8),
    (3.5, 4.0, 4.0, 4.5),
    (6.0, 1.0, 7.0, 1.3),
]
#: a route with at least 0.5 m of clearance everywhere
ROUTE = [(1.0, 1.0), (4.0, 1.0), (4.0, 3.3), (1.2, 3.3), (1.2, 5.0)]


def room() -> OccupancyGrid:
    """The room rasterized at RESOLUTION."""
    return rasterize_rects(ROOM_RECTS, RESOLUTION, (0.0, 0.0, 8.0, 6.0))


def route_poses(route: list[tuple[float, float]], speed: float = 0.5, turn_rate: float = 1.0) -> list[Pose2]:
    """True poses every CONTROL_DT: turn in place towards the next waypoint, then drive straight to it."""
    heading = math.atan2(route[1][1] - route[0][1], route[1][0] - route[0][0])
    poses = [Pose2(route[0][0], route[0][1], heading)]
    for (x0, y0), (x1, y1) in zip(route[:-1], route[1:], strict=True):
        target = math.atan2(y1 - y0, x1 - x0)
        turn = (target - poses[-1].theta + math.pi) % (2 * math.pi) - math.pi
        steps = int(math.ceil(abs(turn) / (turn_rate * CONTROL_DT)))
        for _ in range(steps):
            poses.append(Pose2(x0, y0, poses[-1].theta + turn / steps))
        n = int(math.ceil(math.hypot(x1 - x0, y1 - y0) / (speed * CONTROL_DT)))
        for k in range(1, n + 1):
            poses.append(Pose2(x0 + (x1 - x0) * k / n, y0 + (y1 - y0) * k / n, target))
    return poses


def drifting_odometry(truth: list[Pose2], rng: np.random.Generator) -> list[Odometry]:
    """Wheel odometry in the odom frame (starting at the origin): each true increment with 3 % scale
    error, a heading bias of 0.02 rad per metre and per-step noise."""
    odom = [Pose2(0.0, 0.0, 0.0)]
    for prev, curr in zip(truth[:-1], truth[1:], strict=True):
        d = curr.relative_to(prev)
        noisy = Pose2(
            d.x * 1.03 + 0.002 * rng.standard_normal(),
            d.y,
            d.theta * 1.02 + 0.02 * d.x + 0.003 * rng.standard_normal(),
        )
        odom.append(odom[-1].compose(noisy))
    return [Odometry(k * CONTROL_DT, p, 0.0, 0.0) for k, p in enumerate(odom)]


def lidar(grid: OccupancyGrid, pose: Pose2, stamp: float, rng: np.random.Generator) -> Scan:
    """A 360 degree scan of 120 to 140 beams (the count varies per scan) with Gaussian range noise."""
    beams = int(rng.integers(120, 141))
    angles = np.linspace(-math.pi, math.pi, beams, endpoint=False)
    clean = synthesize_scan(grid, pose, angles, range_max=RANGE_MAX, range_min=RANGE_MIN, stamp=stamp)
    ranges = clean.ranges + rng.normal(0.0, RANGE_STD, beams)
    return Scan(stamp, angles, ranges, RANGE_MIN, RANGE_MAX)


def roomiest_free_pose(grid: OccupancyGrid, theta: float) -> Pose2:
    """The centre of the known-free cell farthest from any obstacle, heading theta (rad)."""
    field = np.where(grid.prob == 0.0, grid.distance_field(), 0.0)
    row, col = np.unravel_index(int(np.argmax(field)), field.shape)
    x, y = grid.cell_to_world(np.array([row, col]))
    return Pose2(float(x), float(y), theta)


def errors(estimate: Pose2, truth: Pose2) -> tuple[float, float]:
    """The position error (m) and the absolute heading error (rad, wrapped) of ``estimate``."""
    dth = (estimate.theta - truth.theta + math.pi) % (2 * math.pi) - math.pi
    return estimate.distance_to(truth), abs(dth)
