"""The paper's controller (section 4, Table 2): twist in place toward the next node, then drive straight,
inside a safe tunnel of circles, with commands HELD between decisions.

A new command is issued only when a segment begins, when the estimate leaves the tunnel (stop, twist
toward the node, go on), when a twist ends (or its rate level or direction changes, see below), when the
node is reached, on an obstacle stop, and while the localizer is lost. Noisy estimates inside the tunnel
are compared against the tunnel and the node, never turned into a command.

States and transitions (docs/control.md has the full table):

=========  =============================================  ======================================
state      leaves when                                     to
=========  =============================================  ======================================
start      first step after follow()                       twist (segment_start) or forward
twist      abs(heading error) < E                          forward
twist      twist longer than twist_timeout                 twist (counted retry) or stuck
forward    D(estimate, node) <= reach_fraction * P R       next segment (node_reached) or done
forward    estimate outside every circle                   twist, tunnel re-anchored (left_tunnel)
forward    more than N_s scan points closer than P R       halted, status "replan" (obstacle_stop)
any        estimate.lost                                   lost (stop), back to start when found
=========  =============================================  ======================================

Subclass hooks. The controller reads the pose (its std, ``lost``) only through ``_control_pose``: the
step's estimate here; a subclass that tracks the robot otherwise (control/robust_tunnel.py: a held map ->
odom correction (+) odometry) overrides that one method, and its ``anchor`` argument says where a tunnel is
about to be built (the place to take a new correction). Two more hooks do nothing here: ``_node_passed`` (a
node reached outside the reach circle), ``_recount_obstacles`` (a second look before an obstacle stop).

Frames: estimates and circles in ``map``; scan points in ``base_link``. Units: m, s, rad, m/s, rad/s.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from ..clearance import PASS_TURN
from ..geometry import Pose2
from ..grid import OccupancyGrid
from ..interfaces import (
    Command,
    ComponentContext,
    ControlOutput,
    ControlStatus,
    Estimate,
    Path,
    PathNode,
    Scan,
    goal_radius,
)
from ..params import parse_params, require
from .common import (
    EventBuffer,
    ObstacleCheck,
    RetryCounter,
    heading_error,
    inside_tunnel,
    tunnel_circles,
)

State = Literal["idle", "start", "twist", "forward", "lost", "halted"]
#: Why a tunnel is being built (TunnelController._control_pose's ``anchor``): "segment" = toward a new node
#: (the first one after follow(), or the next one after a node is reached), "exit" = re-anchored on the
#: same node after the pose left the tunnel, "recovered" = re-anchored after the localizer was found again.
Anchor = Literal["segment", "exit", "recovered"]
#: One kept scan: end points (K, 2) in base_link (m), the pose they were seen from, its position std (m).
KeptScan = tuple[np.ndarray, Pose2, float]


@dataclass(frozen=True)
class TunnelParams:
    """Parameters of the tunnel controller (Table 3 defaults where the paper gives one).

    radius: R, the tunnel radius at P = 1 (m); a node's circles have radius P_n * R. None (the default) =
      the robot's size (interfaces.RobotGeometry.size), the same R as the lattice planner's.
    reach_fraction: the node is reached at D <= reach_fraction * P_n * R (the paper: 0.5).
    goal_reach (m, 0 = off, the paper's): the LAST node is reached only within min(reach_fraction P_n R,
      goal_reach), so that the true pose ends within the scene's goal tolerance despite the estimate's error;
      that reach is for the default tolerance, and follows the scene's (interfaces.goal_radius).
    corridor_fraction: the circles guarantee a corridor of half-width corridor_fraction * P_n * R along the
      whole segment; long segments get more checkpoints than the paper's three (see common.checkpoint_count).
    heading_tolerance: E_theta (rad); the twist stops below E = clip(max(E_theta, heading_std_factor *
      heading_std), E_theta, heading_tolerance_max), narrowed to the aim bound asin(aim_fraction *
      reach_fraction * P R / D) (D: distance to the node) so the straight run ends inside the node's reach
      circle, but never below heading_tolerance_min (rad).
    heading_std_factor: how many heading std of the estimate widen the twist's stop band.
    heading_tolerance_max (rad): the widest that band gets.
    heading_tolerance_min (rad): the narrowest the aim bound makes it.
    aim_fraction: the straight run after the twist passes within this share of the node's reach radius.
    twist_rate, twist_rate_slow (rad/s): the two held twist rates; the slow one is used once the error is
      below slow_twist_angle (rad) and after a reversal. Both are capped by the robot's max_omega.
    slow_twist_angle (rad): the heading error below which a twist uses twist_rate_slow.
    obstacle_points: N_s; more scan points than this closer than P_n * R -> stop and replan.
    obstacle_checks: N_c; the check looks at the N_c newest scans (one check per scan; the paper's loop
      re-reads the sensor N_c times per iteration).
    forward_stop_distance (m), forward_stop_margin (m): an additional check (0 = off) of the box ahead,
      reaching forward_stop_distance beyond the robot's front face and the robot's half width + margin to
      each side, with the same N_s.
    ignore_mapped_within (m, 0 = off, the paper's): scan points (placed with the estimate) closer than this
      to an occupied cell of the follow() grid are known walls, not counted: only new obstacles stop.
      ignore_std_factor: widens that tolerance by this many times the estimate's position std (m): a wall
      seen through a poor estimate lands off the wall by about that much. ignore_max (m): caps the widened
      tolerance: a localizer reporting a huge spread must not make the robot blind to new obstacles.
    min_stop_radius (m, 0 = off, the paper's): the all-round check uses max(P_n * R, min_stop_radius), so a
      small P never lets an obstacle come closer than the body can turn away from (the paper's 0.5 R = 0.25 m
      is the robot's half width: the obstacle would touch the body before it counts).
    exit_debounce: the estimate must be outside the tunnel on this many consecutive forward steps before
      the robot reacts (1 = the paper's: at once); white jitter of the estimate then does not stop the robot,
      a real drift (which persists) still does.
    max_tunnel_exits: per segment; one more -> "stuck". twist_timeout (s): a twist that lasts longer is
      retried or ends the run. max_twist_retries: twists longer than twist_timeout (s) per segment; one
      more -> "stuck". max_replans: obstacle stops over the controller's
      life (across follow() calls); one more -> "stuck". max_lost_time: how long (s) to wait for a lost
      localizer. forward_timeout_factor: a forward motion lasting more than this times its nominal duration
      (segment length / speed) plus twist_timeout -> "stuck".
    """

    radius: float | None = None
    reach_fraction: float = 0.5
    goal_reach: float = 0.0
    corridor_fraction: float = 0.5
    heading_tolerance: float = PASS_TURN
    heading_std_factor: float = 2.0
    heading_tolerance_max: float = 0.35
    heading_tolerance_min: float = 0.02
    aim_fraction: float = 0.5
    twist_rate: float = 1.0
    twist_rate_slow: float = 0.3
    slow_twist_angle: float = 0.4
    obstacle_points: int = 4
    obstacle_checks: int = 1
    forward_stop_distance: float = 0.0
    forward_stop_margin: float = 0.05
    ignore_mapped_within: float = 0.0
    ignore_std_factor: float = 0.0
    ignore_max: float = 0.3
    min_stop_radius: float = 0.0
    max_tunnel_exits: int = 10
    exit_debounce: int = 1
    twist_timeout: float = 10.0
    max_twist_retries: int = 2
    max_replans: int = 20
    max_lost_time: float = 5.0
    forward_timeout_factor: float = 3.0

    def __post_init__(self) -> None:
        require(self.radius is None or self.radius > 0.0, "radius", "must be positive (m)")
        require(0.0 < self.reach_fraction < 1.0, "reach_fraction", "must be in (0, 1)")
        require(self.goal_reach >= 0.0, "goal_reach", "must be >= 0 (m)")
        require(0.0 <= self.corridor_fraction < 1.0, "corridor_fraction", "must be in [0, 1)")
        require(0.0 < self.heading_tolerance < math.pi / 2, "heading_tolerance", "must be in (0, pi/2) (rad)")
        require(self.heading_std_factor >= 0.0, "heading_std_factor", "must be >= 0")
        require(
            self.heading_tolerance <= self.heading_tolerance_max < math.pi / 2,
            "heading_tolerance_max",
            "must be in [heading_tolerance, pi/2) (rad)",
        )
        require(
            0.0 < self.heading_tolerance_min <= self.heading_tolerance,
            "heading_tolerance_min",
            "must be in (0, heading_tolerance] (rad)",
        )
        require(0.0 < self.aim_fraction <= 1.0, "aim_fraction", "must be in (0, 1]")
        require(self.twist_rate > 0.0, "twist_rate", "must be positive (rad/s)")
        require(
            0.0 < self.twist_rate_slow <= self.twist_rate, "twist_rate_slow", "must be in (0, twist_rate]"
        )
        require(self.slow_twist_angle >= 0.0, "slow_twist_angle", "must be >= 0 (rad)")
        require(self.obstacle_points >= 0, "obstacle_points", "must be >= 0")
        require(self.obstacle_checks >= 1, "obstacle_checks", "must be >= 1")
        require(self.forward_stop_distance >= 0.0, "forward_stop_distance", "must be >= 0 (m)")
        require(self.forward_stop_margin >= 0.0, "forward_stop_margin", "must be >= 0 (m)")
        require(self.ignore_mapped_within >= 0.0, "ignore_mapped_within", "must be >= 0 (m)")
        require(self.ignore_std_factor >= 0.0, "ignore_std_factor", "must be >= 0")
        require(self.ignore_max >= 0.0, "ignore_max", "must be >= 0 (m)")
        require(self.min_stop_radius >= 0.0, "min_stop_radius", "must be >= 0 (m)")
        require(self.max_tunnel_exits >= 0, "max_tunnel_exits", "must be >= 0")
        require(self.exit_debounce >= 1, "exit_debounce", "must be >= 1")
        require(self.twist_timeout > 0.0, "twist_timeout", "must be positive (s)")
        require(self.max_twist_retries >= 0, "max_twist_retries", "must be >= 0")
        require(self.max_replans >= 0, "max_replans", "must be >= 0")
        require(self.max_lost_time >= 0.0, "max_lost_time", "must be >= 0 (s)")
        require(self.forward_timeout_factor >= 1.0, "forward_timeout_factor", "must be >= 1")


@dataclass
class _Segment:
    """The active step: from ``start`` (where the step began, or was re-anchored) to path node ``index``."""

    index: int
    node: PathNode
    radius: float  # P_n * R (m)
    start: tuple[float, float]
    circles: np.ndarray  # (K, 3) [x, y, r]


class TunnelController:
    """The paper's :class:`~gridnav_bullet.interfaces.Controller` (registry name ``tunnel``); subclasses
    override the hooks :meth:`_control_pose`, :meth:`_node_passed`, :meth:`_recount_obstacles` only."""

    def __init__(self, params: TunnelParams, ctx: ComponentContext) -> None:
        if params.radius is None:
            params = replace(params, radius=ctx.robot.size)
        self.params = params
        self.max_speed = ctx.robot.max_speed
        self.max_omega = ctx.robot.max_omega
        self.half_length, self.half_width = ctx.robot.half_extent
        ahead = (
            self.half_length + params.forward_stop_distance,
            self.half_width + params.forward_stop_margin,
        )
        self._check = ObstacleCheck(
            params.min_stop_radius,
            params.ignore_mapped_within,
            params.ignore_std_factor,
            params.ignore_max,
            ahead if params.forward_stop_distance > 0.0 else None,
        )
        self.goal_tolerance = ctx.goal_tolerance  # m, the scene's: the last node's reach follows it
        self.replans = RetryCounter("replans", params.max_replans)
        self.exits = RetryCounter("tunnel_exits", params.max_tunnel_exits)
        self._outside = 0  # consecutive forward steps with the estimate outside the tunnel
        self.twist_retries = RetryCounter("twist_retries", params.max_twist_retries)
        self._path: Path | None = None
        self._state: State = "idle"
        self._command = Command.stop()
        self._segment: _Segment | None = None
        self._grid: OccupancyGrid | None = None
        # the N_c newest scans, each with the control pose it was seen from
        self._scans: deque[KeptScan] = deque(maxlen=params.obstacle_checks)
        self._since = 0.0  # s: when the current twist / forward motion / loss began
        self._twist_dir = 0.0  # +1 CCW, -1 CW
        self._twist_slow = False
        self._halted: tuple[ControlStatus, str] = ("active", "")
        self._resume_state: Literal["start", "resume"] = "start"
        self._forward_deadline = math.inf  # s: a forward motion still going on then is stuck

    # --- public API -----------------------------------------------------------------------------------
    @property
    def state(self) -> State:
        return self._state

    @property
    def segment_index(self) -> int:
        """Index of the path node being approached (-1 before the first step)."""
        return -1 if self._segment is None else self._segment.index

    def follow(self, path: Path, grid: OccupancyGrid) -> None:
        """Start ``path``: nodes[0] is where the robot is, the first segment goes to nodes[1] (to nodes[0]
        for a one-node path). The replan count carries over; the per-segment counters start over."""
        if not path.nodes:
            raise ValueError("TunnelController.follow() needs a path with at least one node")
        self._path = path
        self._grid = grid
        self._state = "start"
        self._segment = None
        self._scans.clear()
        self._halted = ("active", "")

    def step(self, estimate: Estimate, scan: Scan | None, t: float) -> ControlOutput:
        """One control step (20 Hz): compare the estimate with the tunnel and the node; decide only on a
        transition. Returns the held command otherwise."""
        if self._path is None:
            raise RuntimeError("TunnelController.step() called before follow()")
        ev = EventBuffer(t)
        if self._state == "halted":
            return self._output(Command.stop(), ev, *self._halted)
        here = self._control_pose(estimate)
        if scan is not None:
            self._scans.append((scan.points_in_base(), here.pose, here.position_std))
        if here.lost or self._state == "lost":
            out = self._handle_lost(estimate, t, ev)
            if out is not None:
                return out
        if self._state == "start":
            tunnel = self._begin_segment(self._first_index(), estimate, ev)
            return self._decide_after_start(estimate, t, ev, tunnel)
        if self._reached(estimate):
            return self._node_reached(estimate, t, ev)
        if self._state == "forward":
            return self._forward(estimate, scan is not None, t, ev)
        return self._twist(estimate, t, ev)

    # --- the hooks --------------------------------------------------------------------------------------
    def _control_pose(
        self, estimate: Estimate, anchor: Anchor | None = None, ev: EventBuffer | None = None
    ) -> Estimate:
        """The pose hook: the estimate (pose, its covariance, ``lost``; map frame) that every check and
        decision of this step compares with the tunnel and the node; ``estimate`` is the step's estimate
        from the localizer. Here: ``estimate`` itself.

        ``anchor`` is set (with ``ev``, the step's events) only when a tunnel is about to be built from the
        returned pose (see :data:`Anchor`): an override may take a new correction there and record it in
        ``ev``. Called again at every use, so a correction taken mid-step holds for the rest of the step."""
        return estimate

    def _node_passed(self, pose: Pose2) -> bool:
        """Hook: whether the segment's node counts as reached at ``pose`` (map, m) although the pose is
        outside the reach circle (the paper's: never)."""
        return False

    def _recount_obstacles(self, count: int) -> int:
        """Hook: the obstacle count to act on when ``count`` (from :meth:`_count_obstacles` on the kept
        scans) exceeds N_s and would stop the robot (the paper's: ``count`` itself)."""
        return count

    # --- segments ---------------------------------------------------------------------------------------
    def _first_index(self) -> int:
        assert self._path is not None
        return 1 if len(self._path.nodes) > 1 else 0

    def _begin_segment(
        self, index: int, estimate: Estimate, ev: EventBuffer, *, anchor: Anchor = "segment"
    ) -> np.ndarray:
        """Build the tunnel from the control pose to node ``index``; ``anchor`` "segment" = a new node
        (counters start over), else a re-anchoring of the same node. Returns the circles for
        ControlOutput.tunnel."""
        assert self._path is not None
        here = self._control_pose(estimate, anchor, ev)
        self._outside = 0
        node = self._path.nodes[index]
        radius = node.precision * self.params.radius
        start = (here.pose.x, here.pose.y)
        circles = tunnel_circles(start, (node.x, node.y), radius, self.params.corridor_fraction)
        self._segment = _Segment(index, node, radius, start, circles)
        if anchor == "segment":
            self.exits.reset()
            self.twist_retries.reset()
            ev.add(
                "segment_start",
                f"toward node {index} at ({node.x:.2f}, {node.y:.2f}), P = {node.precision:.2f}",
                node=index,
                start=list(start),
                goal=[node.x, node.y],
                radius=radius,
                circles=len(circles),
            )
        return circles.copy()

    def _decide_after_start(
        self, estimate: Estimate, t: float, ev: EventBuffer, tunnel: np.ndarray | None
    ) -> ControlOutput:
        """Right after a segment (re)starts: the node may already be reached, else twist or go."""
        if self._reached(estimate):
            return self._node_reached(estimate, t, ev, tunnel)
        return self._start_twist(estimate, t, ev, tunnel)

    def _reached(self, estimate: Estimate) -> bool:
        """The control pose is within the reach radius of the node (or has passed it, _node_passed)."""
        seg = self._segment
        assert seg is not None
        pose = self._control_pose(estimate).pose
        d = math.hypot(seg.node.x - pose.x, seg.node.y - pose.y)
        return d <= self._reach_radius() or self._node_passed(pose)

    def _reach_radius(self) -> float:
        """reach_fraction * P_n R; for the last node at most goal_reach (when set)."""
        seg = self._segment
        assert seg is not None and self._path is not None
        r = self.params.reach_fraction * seg.radius
        if self.params.goal_reach > 0.0 and seg.index == len(self._path.nodes) - 1:
            r = goal_radius(min(r, self.params.goal_reach), self.goal_tolerance)
        return r

    def _node_reached(
        self, estimate: Estimate, t: float, ev: EventBuffer, tunnel: np.ndarray | None = None
    ) -> ControlOutput:
        """Stop at the node; go on with the next one, or finish. Consecutive nodes already within reach of
        the control pose are passed in the same step (at most once each)."""
        assert self._path is not None and self._segment is not None
        last = len(self._path.nodes) - 1
        while True:
            idx = self._segment.index
            ev.add("node_reached", f"node {idx} reached", node=idx)
            if idx >= last:
                ev.add("done", "the last node is reached by the estimate")
                return self._halt("done", "last node reached", ev, tunnel)
            tunnel = self._begin_segment(idx + 1, estimate, ev)
            if not self._reached(estimate):
                return self._start_twist(estimate, t, ev, tunnel)

    # --- twisting --------------------------------------------------------------------------------------
    def _tolerance(self, estimate: Estimate) -> float:
        """E (rad): E_theta widened by the localizer's heading std and capped (the noise band), then
        narrowed so that a straight run from here passes within aim_fraction of the reach radius of the
        node: D sin(E) <= aim_fraction * reach_fraction * P R (the aim bound), never below
        heading_tolerance_min."""
        p = self.params
        seg = self._segment
        assert seg is not None
        here = self._control_pose(estimate)
        band = min(max(p.heading_tolerance, p.heading_std_factor * here.heading_std), p.heading_tolerance_max)
        d = math.hypot(seg.node.x - here.pose.x, seg.node.y - here.pose.y)
        aim_offset = p.aim_fraction * self._reach_radius()
        aim = math.asin(min(1.0, aim_offset / d)) if d > 0.0 else math.pi / 2
        return max(min(band, aim), p.heading_tolerance_min)

    def _error(self, estimate: Estimate) -> float:
        seg = self._segment
        assert seg is not None
        pose = self._control_pose(estimate).pose
        return float(heading_error(pose.x, pose.y, pose.theta, seg.node.x, seg.node.y))

    def _twist_command(self) -> Command:
        rate = self.params.twist_rate_slow if self._twist_slow else self.params.twist_rate
        return Command(0.0, self._twist_dir * min(rate, self.max_omega))

    def _start_twist(
        self, estimate: Estimate, t: float, ev: EventBuffer, tunnel: np.ndarray | None
    ) -> ControlOutput:
        """Stop and twist toward the node, or go straight on when already facing it."""
        err, tol = self._error(estimate), self._tolerance(estimate)
        if abs(err) < tol:
            return self._start_forward(estimate, t, ev, tunnel)
        self._state = "twist"
        self._since = t
        self._twist_dir = 1.0 if err > 0.0 else -1.0
        self._twist_slow = abs(err) < self.params.slow_twist_angle
        ev.add("twist", f"twist {math.degrees(err):+.1f} deg", error=err, tolerance=tol)
        return self._output(self._twist_command(), ev, tunnel=tunnel)

    def _twist(self, estimate: Estimate, t: float, ev: EventBuffer) -> ControlOutput:
        """Compare the estimate's heading error with E; change the held twist only on a decision."""
        err, tol = self._error(estimate), self._tolerance(estimate)
        if abs(err) < tol:
            return self._start_forward(estimate, t, ev, None)
        if t - self._since > self.params.twist_timeout:
            if self.twist_retries.hit():
                return self._stuck("twist bound hit", self.twist_retries, ev)
            ev.add(
                "twist", "twist took too long: restarted", "warning", error=err, **self.twist_retries.data()
            )
            self._twist_dir = 0.0
            return self._start_twist(estimate, t, ev, None)
        if err * self._twist_dir < 0.0:  # overshoot: reverse, slowly
            self._twist_dir = -self._twist_dir
            self._twist_slow = True
        elif not self._twist_slow and abs(err) < self.params.slow_twist_angle:
            self._twist_slow = True
        return self._output(self._twist_command(), ev)

    # --- driving forward -------------------------------------------------------------------------------
    def _start_forward(
        self, estimate: Estimate, t: float, ev: EventBuffer, tunnel: np.ndarray | None
    ) -> ControlOutput:
        seg = self._segment
        assert seg is not None
        speed = min(seg.node.speed, self.max_speed)
        if speed <= 0.0:  # a path without speeds: fall back on P_n * the robot's top speed
            speed = seg.node.precision * self.max_speed
        self._state = "forward"
        self._since = t
        pose = self._control_pose(estimate).pose
        remaining = math.hypot(seg.node.x - pose.x, seg.node.y - pose.y)
        self._forward_deadline = (
            t + self.params.forward_timeout_factor * remaining / speed + self.params.twist_timeout
        )
        ev.add("forward", f"forward at {speed:.2f} m/s", speed=speed, distance=remaining)
        return self._output(Command(speed, 0.0), ev, tunnel=tunnel)

    def _forward(self, estimate: Estimate, new_scan: bool, t: float, ev: EventBuffer) -> ControlOutput:
        seg = self._segment
        assert seg is not None
        if new_scan:
            count = self._obstacle_count()
            if count > self.params.obstacle_points:
                return self._obstacle_stop(count, ev)
        pose = self._control_pose(estimate).pose
        if inside_tunnel(seg.circles, pose.x, pose.y):
            self._outside = 0
        else:
            self._outside += 1
            if self._outside >= self.params.exit_debounce:
                self._outside = 0
                return self._left_tunnel(estimate, t, ev)
        if t > self._forward_deadline:
            return self._stuck("forward motion took too long", None, ev)
        return self._output(self._command, ev)

    def _left_tunnel(self, estimate: Estimate, t: float, ev: EventBuffer) -> ControlOutput:
        """Stop, re-anchor the tunnel at the control pose, twist toward the node, go on (bounded per
        segment)."""
        seg = self._segment
        assert seg is not None
        if self.exits.hit():
            return self._stuck("tunnel exit bound hit", self.exits, ev)
        pose = self._control_pose(estimate).pose
        ev.add(
            "left_tunnel",
            f"estimate left the tunnel of node {seg.index}",
            "warning",
            node=seg.index,
            position=[pose.x, pose.y],
            **self.exits.data(),
        )
        tunnel = self._begin_segment(seg.index, estimate, ev, anchor="exit")
        return self._start_twist(estimate, t, ev, tunnel)

    def hold(self, duration: float) -> None:
        """interfaces.Holdable: the safety layer kept the robot still for ``duration`` s; the twist and
        forward deadlines move by as much."""
        self._since += duration
        self._forward_deadline += duration

    def _obstacle_count(self) -> int:
        """The count of the kept scans (:meth:`_count_obstacles`), looked at again (_recount_obstacles) when
        it exceeds N_s."""
        count = self._count_obstacles(self._scans)
        if count > self.params.obstacle_points:
            count = self._recount_obstacles(count)
        return count

    def _count_obstacles(self, scans: Iterable[KeptScan]) -> int:
        """The most points any of ``scans`` (each placed in the map from its pose) has closer than P_n R
        (or in the forward box), known walls of the follow() grid excepted (ignore_mapped_within)."""
        seg = self._segment
        assert seg is not None
        # at most N_c scans (1 by default); each count is vectorized
        return max((self._check.count(*kept, self._grid, seg.radius) for kept in scans), default=0)

    def _obstacle_stop(self, count: int, ev: EventBuffer) -> ControlOutput:
        seg = self._segment
        assert seg is not None
        ev.add(
            "obstacle_stop",
            f"{count} scan points closer than {seg.radius:.2f} m (N_s = {self.params.obstacle_points})",
            "warning",
            points=count,
            radius=seg.radius,
            **self.replans.data(),
        )
        if self.replans.hit():
            return self._stuck("replan bound hit", self.replans, ev)
        return self._halt("replan", f"obstacle: {count} scan points within {seg.radius:.2f} m", ev)

    # --- localization loss -----------------------------------------------------------------------------
    def _handle_lost(self, estimate: Estimate, t: float, ev: EventBuffer) -> ControlOutput | None:
        """Stop and hold while lost (one event), bounded; when found again, restart the segment from the new
        control pose. Returns None when stepping should go on normally."""
        if self._control_pose(estimate).lost:
            if self._state != "lost":
                self._resume_state = "start" if self._segment is None else "resume"
                self._state = "lost"
                self._since = t
                ev.add("localizer_lost", "localizer lost: stopped", "warning")
            elif t - self._since > self.params.max_lost_time:
                return self._stuck(f"localizer lost for more than {self.params.max_lost_time:g} s", None, ev)
            return self._output(Command.stop(), ev)
        ev.add("localizer_recovered", "localizer found the robot again: segment restarted")
        if self._resume_state == "start":
            self._state = "start"
            return None
        assert self._segment is not None
        tunnel = self._begin_segment(self._segment.index, estimate, ev, anchor="recovered")
        return self._decide_after_start(estimate, t, ev, tunnel)

    # --- outputs ---------------------------------------------------------------------------------------
    def _stuck(self, what: str, counter: RetryCounter | None, ev: EventBuffer) -> ControlOutput:
        data = counter.data() if counter is not None else {}
        reason = f"{what} ({counter.name} {counter.count} > {counter.bound})" if counter is not None else what
        ev.add("stuck", reason, "error", **data)
        return self._halt("stuck", reason, ev)

    def _halt(
        self, status: ControlStatus, reason: str, ev: EventBuffer, tunnel: np.ndarray | None = None
    ) -> ControlOutput:
        """Stop and hold ``status`` until the next follow()."""
        self._state = "halted"
        self._halted = (status, reason)
        return self._output(Command.stop(), ev, status, reason, tunnel=tunnel)

    def _output(
        self,
        command: Command,
        ev: EventBuffer,
        status: ControlStatus = "active",
        reason: str = "",
        *,
        tunnel: np.ndarray | None = None,
    ) -> ControlOutput:
        issued = command != self._command
        self._command = command
        return ControlOutput(command, status, reason, issued, ev.as_tuple(), tunnel)


def make_tunnel(params: Mapping[str, Any], ctx: ComponentContext) -> TunnelController:
    """Registry factory: controller ``tunnel``."""
    return TunnelController(parse_params(TunnelParams, params), ctx)
