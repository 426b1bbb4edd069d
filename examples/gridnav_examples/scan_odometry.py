"""Localizer ``scan_odometry``: dead reckoning on the wheel odometry, corrected by matching each scan to
the map.

predict() composes the odometry's motion since the last step onto the estimate and grows its variance
(``drift`` m and ``drift_heading`` rad per square-root metre travelled). correct() matches the scan's end
points to the map near the estimate with the package's correlative scan matcher
(:func:`gridnav_bullet.localization.scan_match.register_scan`, a window of 2.5 std around it) and moves the
estimate ``gain`` of the way to the best fit; the variance falls the same share of the way to
``match_std``. A scan whose best fit leaves the end points more than ``lost_fit`` (mean, m) from the map,
``lost_scans`` times in a row, marks the estimate lost until a scan fits again; a scan with too few end
points (a blackout) is no evidence either way.

It takes the updated map after new obstacles were marked (interfaces.MapAware), so they are matched too.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from gridnav_bullet.geometry import Pose2, wrap_angle
from gridnav_bullet.grid import OccupancyGrid
from gridnav_bullet.interfaces import ComponentContext, Estimate, Odometry, Scan
from gridnav_bullet.localization.scan_match import MatchParams, register_scan
from gridnav_bullet.params import parse_params, require


@dataclass(frozen=True)
class ScanOdometryParams:
    """initial_std (m), initial_heading_std (rad): the belief's spread at a reset. drift (m per sqrt(m)),
    drift_heading (rad per sqrt(m)): the std odometry adds per square-root metre travelled (turning in
    place counts 0.25 m per rad). gain: the share of the way (0-1] to the best scan fit the estimate moves.
    match_std (m), match_heading_std (rad): the spread of a good match. max_points: end points matched per
    scan. lost_fit (m): a best fit worse than this is a miss; lost_scans: misses in a row before "lost"."""

    initial_std: float = 0.05
    initial_heading_std: float = 0.05
    drift: float = 0.05
    drift_heading: float = 0.05
    gain: float = 0.5
    match_std: float = 0.03
    match_heading_std: float = 0.02
    max_points: int = 90
    lost_fit: float = 0.15
    lost_scans: int = 10

    def __post_init__(self) -> None:
        for name in ("initial_std", "initial_heading_std", "drift", "drift_heading"):
            require(getattr(self, name) >= 0.0, name, "must be >= 0")
        require(0.0 < self.gain <= 1.0, "gain", "must be in (0, 1]")
        require(self.match_std > 0.0, "match_std", "must be positive (m)")
        require(self.match_heading_std > 0.0, "match_heading_std", "must be positive (rad)")
        require(self.max_points >= 1, "max_points", "must be >= 1")
        require(self.lost_fit > 0.0, "lost_fit", "must be positive (m)")
        require(self.lost_scans >= 1, "lost_scans", "must be >= 1")


class ScanOdometry:
    """An :class:`~gridnav_bullet.interfaces.Localizer` and :class:`~gridnav_bullet.interfaces.MapAware`.
    Draws no random numbers."""

    def __init__(self, params: ScanOdometryParams, ctx: ComponentContext) -> None:
        self.params = params
        self.match = MatchParams(min_gain=0.0, max_points=params.max_points)
        self.reset(Pose2(0.0, 0.0, 0.0), None, 0.0)  # type: ignore[arg-type]

    def reset(self, initial: Pose2, grid: OccupancyGrid, stamp: float = 0.0) -> None:
        p = self.params
        self.pose, self.grid, self.stamp = initial, grid, stamp
        self.var_xy, self.var_theta = p.initial_std**2, p.initial_heading_std**2
        self.misses = 0
        self._last_odom: Pose2 | None = None

    def update_map(self, grid: OccupancyGrid) -> None:
        """interfaces.MapAware: match later scans against ``grid``; the belief stays."""
        self.grid = grid

    def predict(self, odom: Odometry) -> None:
        if self._last_odom is not None:
            step = odom.pose.relative_to(self._last_odom)
            self.pose = self.pose.compose(step)
            travel = math.hypot(step.x, step.y) + 0.25 * abs(step.theta)  # m
            self.var_xy += self.params.drift**2 * travel
            self.var_theta += self.params.drift_heading**2 * travel
        self._last_odom = odom.pose
        self.stamp = odom.stamp

    def correct(self, scan: Scan) -> None:
        p = self.params
        found = register_scan(
            self.grid,
            scan.points_in_base(),
            self.pose,
            math.sqrt(self.var_xy),
            math.sqrt(self.var_theta),
            self.match,
        )
        if found.points < self.match.min_points:
            return  # no evidence: the estimate and the lost count stay
        if found.fit_after > p.lost_fit:
            self.misses += 1
            return
        self.misses = 0
        best, k = found.best, p.gain
        self.pose = Pose2(
            self.pose.x + k * (best.x - self.pose.x),
            self.pose.y + k * (best.y - self.pose.y),
            float(wrap_angle(self.pose.theta + k * float(wrap_angle(best.theta - self.pose.theta)))),
        )
        self.var_xy += k * (p.match_std**2 - self.var_xy)
        self.var_theta += k * (p.match_heading_std**2 - self.var_theta)
        self.stamp = scan.stamp

    def estimate(self) -> Estimate:
        cov = np.diag([self.var_xy, self.var_xy, self.var_theta])
        return Estimate(self.stamp, self.pose, cov, lost=self.misses >= self.params.lost_scans)


def make_scan_odometry(params: Mapping[str, Any], ctx: ComponentContext) -> ScanOdometry:
    """Factory of localizer ``scan_odometry`` (entry point in the group ``gridnav_bullet.localizer``)."""
    return ScanOdometry(parse_params(ScanOdometryParams, params), ctx)


make_scan_odometry.params = ScanOdometryParams  # type: ignore[attr-defined]  # the registry checks keys against it
