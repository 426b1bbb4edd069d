"""The controllers' kinematic test bed: the exact unicycle (control.common.integrate_unicycle) driven by a
controller at 20 Hz with the estimate a test chooses (the truth, noisy, shifted, or scripted), no physics.
One loop for every controller test (pure pursuit, tunnel, robust tunnel, the goal tolerance)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from gridnav_bullet.control.common import integrate_unicycle
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid
from gridnav_bullet.interfaces import ComponentContext, ControlOutput, Estimate, Odometry, Path, PathNode

DT = 0.05  # s, the 20 Hz control period
ORIGIN = Pose2(0.0, 0.0, 0.0)
#: all free, 1 x 1 m at the origin (the controllers read the grid only for obstacle checks)
SMALL_GRID = OccupancyGrid(np.zeros((10, 10)), 0.1)
#: all free, 10 x 10 m around the origin (borders far away)
OPEN_GRID = OccupancyGrid(np.zeros((100, 100)), 0.1, (-5.0, -5.0))

#: the estimate a controller is given at time t (s) when the robot truly is at the pose
EstimateAt = Callable[[float, Pose2], Estimate]


def context(**kw: object) -> ComponentContext:
    """A component context with the rng seeded 0 (``kw``: its other fields, e.g. goal_tolerance)."""
    return ComponentContext(rng=np.random.default_rng(0), **kw)  # type: ignore[arg-type]


def node_path(points: list[tuple[float, float]], precision: float = 1.0, speed: float = 0.5) -> Path:
    """A path through ``points`` (m), every node with ``precision`` and ``speed`` (m/s), heading 0."""
    nodes = tuple(PathNode(x, y, 0.0, precision, speed) for x, y in points)
    xy = np.array(points)
    return Path(nodes, float(np.sum(np.hypot(*np.diff(xy, axis=0).T))))


def truth(t: float, pose: Pose2) -> Estimate:
    """The true pose, no covariance."""
    return Estimate(t, pose)


def xy_noise(rng: np.random.Generator, std: float) -> EstimateAt:
    """The true pose with Gaussian noise of ``std`` (m) on x, then y (two draws per step); heading exact."""

    def estimate_at(t: float, pose: Pose2) -> Estimate:
        return Estimate(t, Pose2(pose.x + rng.normal(0, std), pose.y + rng.normal(0, std), pose.theta))

    return estimate_at


def pose_noise(rng: np.random.Generator, position: float, heading: float) -> EstimateAt:
    """The true pose with Gaussian noise of ``position`` (m) on x and y and ``heading`` (rad) on the
    heading (one draw of three per step)."""

    def estimate_at(t: float, pose: Pose2) -> Estimate:
        n = rng.normal(0.0, 1.0, 3) * (position, position, heading)
        return Estimate(t, Pose2(pose.x + n[0], pose.y + n[1], pose.theta + n[2]))

    return estimate_at


def shifted(offset_at: Callable[[float], tuple[float, float]]) -> EstimateAt:
    """The true pose shifted by ``offset_at(t)`` (x, y in m), heading exact."""

    def estimate_at(t: float, pose: Pose2) -> Estimate:
        dx, dy = offset_at(t)
        return Estimate(t, Pose2(pose.x + dx, pose.y + dy, pose.theta))

    return estimate_at


def drive(
    ctrl,
    steps: int,
    start: Pose2 = ORIGIN,
    estimate_at: EstimateAt = truth,
    *,
    odometry: bool = False,
) -> tuple[list[Pose2], list[ControlOutput]]:
    """Run ``ctrl`` on the exact unicycle from ``start`` for up to ``steps`` control steps, until its status
    is no longer "active". Each step it gets ``estimate_at(t, true pose)`` and no scan; with ``odometry``
    first the true pose as odometry (the odom frame is the map frame here). Returns the true poses (the
    start, then one per active step: the last is where the final step was taken) and the outputs."""
    pose = start
    poses, outs = [pose], []
    for k in range(steps):
        t = k * DT
        if odometry:
            ctrl.observe_odometry(Odometry(t, pose, 0.0, 0.0))
        out = ctrl.step(estimate_at(t, pose), None, t)
        outs.append(out)
        if out.status != "active":
            break
        pose = integrate_unicycle(pose, out.command.v, out.command.omega, DT)
        poses.append(pose)
    return poses, outs
