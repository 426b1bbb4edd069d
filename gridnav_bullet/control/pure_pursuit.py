"""Pure pursuit: the baseline controller that recomputes (v, omega) from every estimate.

Each step it projects the estimate onto the path polyline, takes the point ``lookahead`` metres further
along the path, and steers on the arc through it (omega = v * 2 sin(alpha) / d, with v before the
heading-error reduction, so the robot keeps turning while it slows). The speed is the next
node's speed (P_n * S_max) capped by the robot's, reduced for a large heading error and near the goal; a
lookahead point more than ``rotate_angle`` off the nose is turned to in place. A simple safety stop asks
for a replan when more than ``stop_points`` scan points lie in the box ahead of the robot.

This is the controller the paper argues against: every noisy estimate changes the command.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry import Pose2
from ..grid import OccupancyGrid
from ..interfaces import (
    Command,
    ComponentContext,
    ControlOutput,
    Estimate,
    Path,
    Scan,
    goal_radius,
)
from ..params import parse_params, require
from .common import (
    EventBuffer,
    PathFollowerEnds,
    RetryCounter,
    count_points_ahead,
    heading_error,
    unmapped_points,
)


@dataclass(frozen=True)
class PurePursuitParams:
    """lookahead: distance along the path to the pursued point (m). goal_tolerance: "done" when the estimate
    is this close to the last node (m) under the default scene tolerance; it follows the scene's
    (interfaces.goal_radius). slowdown_distance: the speed falls linearly to ``min_speed`` (m/s)
    over the last metres to the goal (m). min_speed (m/s): the speed at the goal. slow_angle: the speed falls linearly to zero as the heading error
    grows to this angle (rad). rotate_angle: beyond this heading error the robot turns in place (rad) at
    ``rotate_rate`` (rad/s). rotate_rate (rad/s): the turn rate in place. stop_distance (m), stop_margin (m): the safety box reaches stop_distance
    beyond the robot's front face and the robot's half width + stop_margin to each side. stop_points: more points than this in the box ->
    "replan"; checked only while the command drives forward. ignore_mapped_within (m, 0 = off): points (placed
    with the estimate) this close to an occupied cell of the followed map are known walls, not new obstacles.
    max_replans: more replans than this over the run -> "stuck"."""

    lookahead: float = 0.3  # 0.6 cut the corners of weaving routes to 1-2 cm of posts (docs/scenes.md)
    goal_tolerance: float = 0.15
    slowdown_distance: float = 0.8
    min_speed: float = 0.05
    slow_angle: float = 1.2
    rotate_angle: float = math.pi / 2
    rotate_rate: float = 1.0
    stop_distance: float = 0.45
    stop_margin: float = 0.05
    stop_points: int = 4
    ignore_mapped_within: float = 0.15
    max_replans: int = 20

    def __post_init__(self) -> None:
        require(self.lookahead > 0.0, "lookahead", "must be positive (m)")
        require(self.goal_tolerance > 0.0, "goal_tolerance", "must be positive (m)")
        require(self.slowdown_distance >= 0.0, "slowdown_distance", "must be >= 0 (m)")
        require(self.min_speed >= 0.0, "min_speed", "must be >= 0 (m/s)")
        require(0.0 < self.slow_angle <= math.pi, "slow_angle", "must be in (0, pi] (rad)")
        require(0.0 < self.rotate_angle <= math.pi, "rotate_angle", "must be in (0, pi] (rad)")
        require(self.rotate_rate > 0.0, "rotate_rate", "must be positive (rad/s)")
        require(self.stop_distance >= 0.0, "stop_distance", "must be >= 0 (m)")
        require(self.stop_margin >= 0.0, "stop_margin", "must be >= 0 (m)")
        require(self.stop_points >= 0, "stop_points", "must be >= 0")
        require(self.ignore_mapped_within >= 0.0, "ignore_mapped_within", "must be >= 0 (m)")
        require(self.max_replans >= 0, "max_replans", "must be >= 0")


class PurePursuit(PathFollowerEnds):
    """The baseline :class:`~gridnav_bullet.interfaces.Controller`."""

    def __init__(self, params: PurePursuitParams, ctx: ComponentContext) -> None:
        self.params = params
        self.max_speed = ctx.robot.max_speed
        self.max_omega = ctx.robot.max_omega
        self.half_length, self.half_width = ctx.robot.half_extent
        self.goal_radius = goal_radius(params.goal_tolerance, ctx.goal_tolerance)  # m, by the estimate
        self.replans = RetryCounter("replans", params.max_replans)
        self._path: Path | None = None
        self._command = Command.stop()
        self._progress = 0.0  # arc length (m) of the last projection; never decreases along a path
        self._finished = False

    # --- path geometry ---------------------------------------------------------------------------------
    def follow(self, path: Path, grid: OccupancyGrid) -> None:
        """Start following ``path`` (nodes[0] is where the robot is) on ``grid`` (the safety stop ignores
        what it already holds)."""
        self._grid = grid
        xy = path.xy()
        self._path = path
        self._xy = xy
        seg = np.diff(xy, axis=0)
        self._seg_len = np.hypot(seg[:, 0], seg[:, 1])
        self._cum = np.concatenate([[0.0], np.cumsum(self._seg_len)])
        self._speeds = np.array([n.speed for n in path.nodes], dtype=float)
        self._progress = 0.0
        self._finished = False

    def _project(self, x: float, y: float) -> float:
        """Arc length (m) of the point of the path nearest to (x, y), among the segments that start no
        further than two lookaheads beyond the previous projection (so a path that passes near itself does
        not make the robot skip ahead)."""
        if len(self._seg_len) == 0:
            return 0.0
        a, b = self._xy[:-1], self._xy[1:]
        ab = b - a
        denom = np.maximum(self._seg_len**2, 1e-18)
        t = np.clip(((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / denom, 0.0, 1.0)
        d = np.hypot(a[:, 0] + t * ab[:, 0] - x, a[:, 1] + t * ab[:, 1] - y)
        reachable = self._cum[:-1] <= self._progress + 2.0 * self.params.lookahead
        d = np.where(reachable, d, np.inf)
        k = int(np.argmin(d))
        return max(self._progress, float(self._cum[k] + t[k] * self._seg_len[k]))

    def _point_at(self, s: float) -> tuple[float, float]:
        s = min(s, float(self._cum[-1]))
        return float(np.interp(s, self._cum, self._xy[:, 0])), float(np.interp(s, self._cum, self._xy[:, 1]))

    def _speed_at(self, s: float) -> float:
        """The speed of the node that ends the segment containing arc length s, capped by the robot's."""
        k = int(np.searchsorted(self._cum, s, side="right"))
        k = min(max(k, 1), len(self._speeds) - 1)
        return min(float(self._speeds[k]), self.max_speed)

    # --- the control law -------------------------------------------------------------------------------
    def _pursue(self, pose: Pose2, s: float) -> Command:
        p = self.params
        tx, ty = self._point_at(s + p.lookahead)
        alpha = float(heading_error(pose.x, pose.y, pose.theta, tx, ty))
        if abs(alpha) > p.rotate_angle:
            return Command(0.0, math.copysign(min(p.rotate_rate, self.max_omega), alpha))
        goal = self._xy[-1]
        d_goal = math.hypot(goal[0] - pose.x, goal[1] - pose.y)
        v = self._speed_at(s)
        if p.slowdown_distance > 0.0:
            v = min(v, max(p.min_speed, v * d_goal / p.slowdown_distance))
        d_target = max(math.hypot(tx - pose.x, ty - pose.y), 1e-9)
        omega = v * 2.0 * math.sin(alpha) / d_target  # the arc through the target at the unreduced speed
        if abs(omega) > self.max_omega:  # keep the curvature, lower both
            v *= self.max_omega / abs(omega)
            omega = math.copysign(self.max_omega, omega)
        v *= max(0.0, 1.0 - abs(alpha) / p.slow_angle)  # then slow down (only) for the heading error
        return Command(v, omega)

    def step(self, estimate: Estimate, scan: Scan | None, t: float) -> ControlOutput:
        """One control step: pursue the lookahead point of the latest estimate."""
        if self._path is None:
            raise RuntimeError("PurePursuit.step() called before follow()")
        ev = EventBuffer(t)
        end = self._goal_or_lost(estimate, ev)
        if end is not None:
            return end
        pose = estimate.pose
        self._progress = self._project(pose.x, pose.y)
        command = self._pursue(pose, self._progress)
        if scan is not None and command.v > 0.0:
            p = self.params
            pts = unmapped_points(scan.points_in_base(), pose, self._grid, p.ignore_mapped_within)
            n = count_points_ahead(pts, self.half_length + p.stop_distance, self.half_width + p.stop_margin)
            if n > p.stop_points:
                return self._obstacle_stop(n, ev)
        return self._output(command, "active", "", ev)

    def _obstacle_stop(self, n: int, ev: EventBuffer) -> ControlOutput:
        ev.add("obstacle_stop", f"{n} scan points in the box ahead", "warning", points=n)
        if self.replans.hit():
            reason = f"replan bound hit ({self.replans.count - 1} replans)"
            ev.add("stuck", reason, "error", **self.replans.data())
            return self._output(Command.stop(), "stuck", reason, ev)
        return self._output(Command.stop(), "replan", f"obstacle: {n} scan points ahead", ev)


def make_pure_pursuit(params: Mapping[str, Any], ctx: ComponentContext) -> PurePursuit:
    """Registry factory: controller ``pure_pursuit``."""
    return PurePursuit(parse_params(PurePursuitParams, params), ctx)
