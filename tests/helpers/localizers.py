"""The localizers on the test room (helpers/localizer_room.py), no physics: the EKF and the particle
filter built as their tests build them, the route driven with drifting odometry, and the robot standing
still under a stream of scans. Used by tests/localization/test_localizers.py (the suite both localizers
pass), test_kalman.py and test_particle_filter.py (what only one of them does)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gridnav_bullet import registry
from gridnav_bullet.geometry import Pose2, wrap_angle
from gridnav_bullet.grid import OccupancyGrid
from gridnav_bullet.interfaces import ComponentContext, Estimate, Localizer, Odometry
from gridnav_bullet.localization.kalman import KalmanLocalizer
from gridnav_bullet.localization.particle_filter import ParticleFilter, make_particle_filter

from .localizer_room import ROUTE, drifting_odometry, errors, lidar, room, route_poses

#: the wheels never turn: odometry that cannot tell a pose from another
STILL = Odometry(0.0, Pose2(0.0, 0.0, 0.0), 0.0, 0.0)
#: where the standing robot of :func:`static_robot`'s tests stands
STATIC_TRUTH = Pose2(6.0, 2.2, 2.5)


def make_ekf(**params: object) -> KalmanLocalizer:
    """The registry's ``ekf`` with ``params``, its rng seeded 0 (it draws none)."""
    kf = registry.create(
        "localizer", {"type": "ekf", **params}, ComponentContext(rng=np.random.default_rng(0))
    )
    assert isinstance(kf, KalmanLocalizer)
    return kf


def make_pf(seed: int, **params: object) -> ParticleFilter:
    """The particle filter with ``params``, its rng seeded ``seed``."""
    pf = make_particle_filter(dict(params), ComponentContext(rng=np.random.default_rng(seed)))
    assert isinstance(pf, ParticleFilter)
    return pf


@dataclass(frozen=True)
class RouteRun:
    """One drive of ROUTE: ``trace`` (T, 3) holds each control step's [position error (m), heading error
    (rad), lost]; ``estimates`` and ``truth`` the estimate and the true pose of each step."""

    trace: np.ndarray
    estimates: list[Estimate]
    truth: list[Pose2]

    def nees(self) -> np.ndarray:
        """(T,) the normalized estimation error squared of each step's estimate (3 dof)."""
        out = []
        for e, pose in zip(self.estimates, self.truth, strict=True):
            d = np.array([e.pose.x - pose.x, e.pose.y - pose.y, float(wrap_angle(e.pose.theta - pose.theta))])
            out.append(float(d @ np.linalg.solve(e.covariance, d)))
        return np.array(out)


def run_route(loc: Localizer, seed: int, start_error: Pose2, world: OccupancyGrid | None = None) -> RouteRun:
    """Drive ROUTE with drifting odometry, the localizer told a start off by start_error (in the start's
    frame) and given room() as its map; a scan every second step sees ``world`` (default: the same
    room). ``seed`` seeds the odometry's and the scans' noise."""
    grid, truth = room(), route_poses(ROUTE)
    world = world if world is not None else grid
    rng = np.random.default_rng(seed)
    odom = drifting_odometry(truth, rng)
    loc.reset(truth[0].compose(start_error), grid)
    out, estimates = [], []
    for k, (pose, o) in enumerate(zip(truth, odom, strict=True)):
        loc.predict(o)
        if k % 2 == 0:
            loc.correct(lidar(world, pose, o.stamp, rng))
        e = loc.estimate()
        out.append([*errors(e.pose, pose), float(e.lost)])
        estimates.append(e)
    return RouteRun(np.array(out), estimates, truth)


def static_robot(loc: Localizer, told: Pose2, truth: Pose2, scans: int) -> tuple[float, list[Estimate]]:
    """The robot standing at ``truth``, the localizer told ``told``; a scan every 0.1 s with STILL
    odometry. Returns the position std (m) right after the reset and the estimate after each scan."""
    grid = room()
    rng = np.random.default_rng(5)
    loc.reset(told, grid)
    initial_std = loc.estimate().position_std
    out = []
    for k in range(scans):
        loc.predict(STILL)
        loc.correct(lidar(grid, truth, 0.1 * k, rng))
        out.append(loc.estimate())
    return initial_std, out
