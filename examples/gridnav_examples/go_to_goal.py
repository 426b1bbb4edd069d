"""Controller ``go_to_goal``: a proportional go-to-point law, node after node of the path.

Each step it steers the estimate towards the current node: omega = k_omega * heading error (capped by the
robot's max_omega), v = k_v * distance to the node (capped by the node's speed and the robot's, at least
``min_speed``) scaled by the cosine of the heading error, and zero beyond ``turn_in_place`` (the robot turns
on the spot). So it slows into every node and turns there: suited to paths of few, straight segments (the
``visibility`` planner's). A node counts as reached within ``node_reach`` or once the robot has passed the
line through it square to its segment. "done" when the estimate is within the goal reach of the last node
(``goal_reach``, adapted to the scene's tolerance by interfaces.goal_radius).

While it drives forward it counts the scan's end points that lie in a box ahead of the body and are not
already in the followed map; more than ``stop_points`` stop the robot and ask for a replan (status
"replan": the navigator adds them to the map and plans again); after ``max_replans`` replans "stuck". A lost
localizer stops the robot until it is found again.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from gridnav_bullet.geometry import wrap_angle
from gridnav_bullet.grid import OccupancyGrid
from gridnav_bullet.interfaces import (
    Command,
    ComponentContext,
    ControlOutput,
    ControlStatus,
    Estimate,
    Event,
    Path,
    Scan,
    goal_radius,
)
from gridnav_bullet.params import parse_params, require


@dataclass(frozen=True)
class GoToGoalParams:
    """k_v (1/s): speed per metre to the current node. k_omega (1/s): turn rate per radian of heading
    error. min_speed (m/s): the least forward speed while the heading error allows driving. turn_in_place
    (rad): beyond this heading error the robot only turns. node_reach (m): a node is reached this close.
    goal_reach (m): "done" this close to the last node at the default scene tolerance. stop_distance (m):
    the box checked for obstacles reaches this far beyond the front face, and ``stop_margin`` (m) beyond
    each side. stop_points: more end points in the box stop the robot. ignore_mapped_within (m): end points
    this close to an occupied cell of the followed map are known walls. max_replans: replans before
    "stuck"."""

    k_v: float = 1.0
    k_omega: float = 2.0
    min_speed: float = 0.05
    turn_in_place: float = 0.6
    node_reach: float = 0.05
    goal_reach: float = 0.1
    stop_distance: float = 0.45
    stop_margin: float = 0.05
    stop_points: int = 4
    ignore_mapped_within: float = 0.15
    max_replans: int = 20

    def __post_init__(self) -> None:
        require(self.k_v > 0.0, "k_v", "must be positive (1/s)")
        require(self.k_omega > 0.0, "k_omega", "must be positive (1/s)")
        require(self.min_speed >= 0.0, "min_speed", "must be >= 0 (m/s)")
        require(0.0 < self.turn_in_place < math.pi / 2, "turn_in_place", "must be in (0, pi/2) (rad)")
        require(self.node_reach > 0.0, "node_reach", "must be positive (m)")
        require(self.goal_reach > 0.0, "goal_reach", "must be positive (m)")
        require(self.stop_distance >= 0.0, "stop_distance", "must be >= 0 (m)")
        require(self.stop_margin >= 0.0, "stop_margin", "must be >= 0 (m)")
        require(self.stop_points >= 0, "stop_points", "must be >= 0")
        require(self.ignore_mapped_within >= 0.0, "ignore_mapped_within", "must be >= 0 (m)")
        require(self.max_replans >= 0, "max_replans", "must be >= 0")


class GoToGoal:
    """An :class:`~gridnav_bullet.interfaces.Controller`."""

    def __init__(self, params: GoToGoalParams, ctx: ComponentContext) -> None:
        self.params = params
        self.max_speed, self.max_omega = ctx.robot.max_speed, ctx.robot.max_omega
        self.half_length, self.half_width = ctx.robot.half_extent
        self.goal_radius = goal_radius(params.goal_reach, ctx.goal_tolerance)  # m, by the estimate
        self.replans = 0
        self._xy = np.zeros((0, 2))
        self._speeds = np.zeros(0)
        self._grid: OccupancyGrid | None = None
        self._next = 1
        self._command = Command.stop()

    def follow(self, path: Path, grid: OccupancyGrid) -> None:
        """Drive along ``path`` from its node 1 (node 0 is where the robot stands); ``grid``: the map it was
        planned on (its obstacles are not new)."""
        self._xy = path.xy()
        self._speeds = np.array([n.speed for n in path.nodes], dtype=float)
        self._grid = grid
        self._next = 1

    def step(self, estimate: Estimate, scan: Scan | None, t: float) -> ControlOutput:
        if self._grid is None:
            raise RuntimeError("GoToGoal.step() called before follow()")
        pose = estimate.pose
        goal = self._xy[-1]
        if math.hypot(goal[0] - pose.x, goal[1] - pose.y) <= self.goal_radius:
            return self._output(Command.stop(), "done", "goal reached", (Event(t, "done", "at the goal"),))
        if estimate.lost:
            return self._output(Command.stop(), "active", "localizer lost")
        self._advance(pose.x, pose.y)
        command = self._toward(pose.x, pose.y, pose.theta)
        if scan is not None and command.v > 0.0:
            n = self._points_ahead(scan, estimate)
            if n > self.params.stop_points:
                return self._obstacle(n, t)
        return self._output(command, "active")

    # --- the law ---------------------------------------------------------------------------------------
    def _advance(self, x: float, y: float) -> None:
        """Move on past every node reached (within node_reach, or passed along its segment)."""
        while self._next < len(self._xy) - 1:
            a, b = self._xy[self._next - 1], self._xy[self._next]
            seg = b - a
            passed = float(np.dot([x - b[0], y - b[1]], seg)) >= 0.0
            if not passed and math.hypot(b[0] - x, b[1] - y) > self.params.node_reach:
                break
            self._next += 1

    def _toward(self, x: float, y: float, theta: float) -> Command:
        p = self.params
        tx, ty = self._xy[self._next]
        error = float(wrap_angle(math.atan2(ty - y, tx - x) - theta))
        omega = max(-self.max_omega, min(self.max_omega, p.k_omega * error))
        if abs(error) > p.turn_in_place:
            return Command(0.0, omega)
        cap = min(float(self._speeds[self._next]), self.max_speed)
        v = min(cap, max(p.min_speed, p.k_v * math.hypot(tx - x, ty - y))) * math.cos(error)
        return Command(v, omega)

    # --- obstacles -------------------------------------------------------------------------------------
    def _points_ahead(self, scan: Scan, estimate: Estimate) -> int:
        """End points in the box ahead (base frame) that are not within ignore_mapped_within of a mapped
        obstacle (placed with the estimate)."""
        p = self.params
        pts = scan.points_in_base()
        box = (
            (pts[:, 0] > self.half_length)
            & (pts[:, 0] < self.half_length + p.stop_distance)
            & (np.abs(pts[:, 1]) < self.half_width + p.stop_margin)
        )
        ahead = pts[box]
        if len(ahead) == 0 or p.ignore_mapped_within <= 0.0 or self._grid is None:
            return len(ahead)
        pose = estimate.pose
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        world = np.stack(
            [pose.x + c * ahead[:, 0] - s * ahead[:, 1], pose.y + s * ahead[:, 0] + c * ahead[:, 1]], -1
        )
        known = self._grid.clearance_at(world, 0.5) <= p.ignore_mapped_within
        return int(np.count_nonzero(~known))

    def _obstacle(self, n: int, t: float) -> ControlOutput:
        self.replans += 1
        stop = Event(t, "obstacle_stop", f"{n} scan points in the box ahead", "warning", {"points": n})
        if self.replans > self.params.max_replans:
            reason = f"replan bound hit ({self.params.max_replans} replans)"
            return self._output(Command.stop(), "stuck", reason, (stop, Event(t, "stuck", reason, "error")))
        return self._output(Command.stop(), "replan", f"obstacle: {n} scan points ahead", (stop,))

    def _output(
        self, command: Command, status: ControlStatus, reason: str = "", events: tuple[Event, ...] = ()
    ) -> ControlOutput:
        issued = command != self._command
        self._command = command
        return ControlOutput(command, status, reason, issued, events)


def make_go_to_goal(params: Mapping[str, Any], ctx: ComponentContext) -> GoToGoal:
    """Factory of controller ``go_to_goal`` (entry point in the group ``gridnav_bullet.controller``)."""
    return GoToGoal(parse_params(GoToGoalParams, params), ctx)


make_go_to_goal.params = GoToGoalParams  # type: ignore[attr-defined]  # the registry checks keys against it
