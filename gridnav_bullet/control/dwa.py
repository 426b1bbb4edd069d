"""The dynamic window approach (Fox, Burgard and Thrun 1997) as ROS move_base's dwa_local_planner runs it.

Each control step: the window of velocities (v, omega) the drive reaches within one control period from the
current one (the odometry's, else the last command) under its acceleration limits; a grid of
``vx_samples`` x ``vth_samples`` samples over it; each held for ``sim_time`` seconds on the exact unicycle;
each scored, all at once (:mod:`.dwa_rollout`, :mod:`.dwa_field`), by

- path distance: the trajectory's end point (and, away from the goal, its forward point
  ``forward_point_distance`` ahead) from the path between the robot and the lookahead point;
- goal distance: the end point's distance from the lookahead point ``lookahead`` metres along the path
  around the obstacles (a wavefront over the local window, as move_base's), the forward point's straight
  distance from the point ``forward_point_distance`` beyond it (so the robot arrives facing along the path);
- obstacle cost: the least clearance of the body rectangle along the trajectory from the map's occupied
  cells and the latest scan's points (one local distance field), as the costmap's inflation law; a
  trajectory on which the body comes closer than ``margin`` is refused;
- speed: how far v is below the top speed.

The cheapest admissible sample is commanded. With none admissible the robot brakes and turns toward the
lookahead point (move_base's "stop and rotate"). The controller asks for a replan (the runner maps the scan
and plans again), ``max_replans`` times per run, when a new scan shows obstacles the map lacks on the path
ahead (move_base replans its global path on the costmap), when nothing has been admissible for
``blocked_replan_after`` seconds, or when the robot has moved less than ``progress_distance`` in
``patience`` seconds (move_base's controller patience). docs/control.md has the details and the defaults'
reasons.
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
    Odometry,
    Path,
    Scan,
    goal_radius,
)
from ..params import parse_params, require
from .common import EventBuffer, PathFollowerEnds, RetryCounter, heading_error, unmapped_points
from .dwa_field import GoalField, LocalField, Poses, footprint_clearance, least_clearance
from .dwa_rollout import (
    Trajectories,
    Window,
    dynamic_window,
    polyline_distance,
    rollout,
    sample_window,
    step_count,
)

#: the costmap's largest cost short of "inscribed" (costmap_2d's INSCRIBED_INFLATED_OBSTACLE - 1): the
#: scale occdist_scale multiplies
MAX_COST = 252.0
#: m: how far the robot may move from where the local field was built before it is built again (a new scan
#: rebuilds it anyway)
FIELD_SLACK = 0.3
#: m: the cell of the goal distance's wavefront (GoalField)
GOAL_CELL = 0.1
#: m, s: the wavefront is built again when its goal has moved this far along the path, or is this old
#: (within it the robot stays well inside the window it was built on)
GOAL_REBUILD_DISTANCE = 0.3
GOAL_REBUILD_AGE = 1.0


@dataclass(frozen=True)
class DWAParams:
    """The ``dwa`` controller's parameters (move_base's names where it has the parameter).

    sim_time (s): how long each sampled velocity is held in the simulation (move_base's 1.7).
    sim_granularity (m): no sample moves farther than this between two simulated poses; keep it at most
    twice ``margin``, so that an obstacle touching the body between two poses is inside the margin at one.
    angular_sim_granularity (rad): no sample turns more than this between two simulated poses.
    vx_samples: samples of v across the window. vth_samples: samples of omega across the window (v x
    omega trajectories in all).
    max_vel_x (m/s): the top forward speed; null = the robot's max_speed.
    min_vel_x (m/s): the least forward speed (0: it may stop; no reverse).
    max_vel_theta (rad/s): the turn rate limit; null = the robot's max_omega.
    acc_lim_x (m/s^2): the speed's acceleration limit; null = the drive's max_accel. The window reaches
    this times one control period from the current speed.
    acc_lim_theta (rad/s^2): the turn rate's; null = the drive's max_alpha.
    path_distance_bias (1/m): the cost of the trajectory's end point's (and, away from the goal, its
    forward point's) distance from the path is half of this per metre (move_base scales its cell counts
    by half a cell; 32).
    goal_distance_bias (1/m): the same for the end point's distance from the local goal around the
    obstacles and the forward point's from the point forward_point_distance beyond it (24).
    occdist_scale: weight of the obstacle cost, 252 exp(-cost_scaling_factor (c - margin)) for a
    trajectory whose least body clearance c is below inflation_radius, else 0 (the costmap's inflation
    law on the clearance of the body; 252 is the costmap's highest cost short of a collision).
    cost_scaling_factor (1/m): how fast the obstacle cost falls with the clearance (the costmap's 10).
    inflation_radius (m): the body clearance from which an obstacle costs nothing.
    speed_bias (s/m): weight of how far the sample's v is below the top speed.
    forward_point_distance (m): the forward point's distance ahead of the end pose (move_base's 0.325;
    0 = off).
    lookahead (m): the local goal's distance along the path from the robot's projection on it.
    margin (m): the body rectangle grown by this must not touch an obstacle anywhere on a trajectory; a
    robot already closer (by the estimate) may move on trajectories that come no closer than it is.
    local_resolution (m): the cell of the local obstacle field.
    goal_tolerance (m): "done" when the estimate is this close to the last node under the default scene
    tolerance; it follows the scene's (interfaces.goal_radius).
    blocked_path_distance (m): how far along the path ahead a new scan's points are looked for (0 = off):
    more than blocked_points of them within the body's half width + margin of it -> "replan" (the plan
    runs through an obstacle the map lacks; move_base replans its global path on the costmap).
    blocked_points: how many such points are a blocked path (more than this).
    ignore_mapped_within (m): points this close to an occupied cell of the map are known walls seen
    through the estimate's error, not a blocked path.
    blocked_replan_after (s): no admissible trajectory for this long -> "replan".
    patience (s): a robot that has moved less than progress_distance in this long -> "replan" (a turn in
    place does not count; longer than the safety layer's own recoveries, which come first).
    progress_distance (m): how far the robot must move within patience.
    max_replans: more replans than this over the run -> "stuck"."""

    sim_time: float = 1.7
    sim_granularity: float = 0.1
    angular_sim_granularity: float = 0.2
    vx_samples: int = 20
    vth_samples: int = 40
    max_vel_x: float | None = None
    min_vel_x: float = 0.0
    max_vel_theta: float | None = None
    acc_lim_x: float | None = None
    acc_lim_theta: float | None = None
    path_distance_bias: float = 32.0
    goal_distance_bias: float = 24.0
    occdist_scale: float = 0.05
    cost_scaling_factor: float = 10.0
    inflation_radius: float = 0.5
    speed_bias: float = 1.0
    forward_point_distance: float = 0.325
    lookahead: float = 1.0
    margin: float = 0.05
    local_resolution: float = 0.05
    goal_tolerance: float = 0.15
    blocked_path_distance: float = 1.0
    blocked_points: int = 2
    ignore_mapped_within: float = 0.15
    blocked_replan_after: float = 2.0
    patience: float = 10.0
    progress_distance: float = 0.1
    max_replans: int = 20

    def __post_init__(self) -> None:
        require(self.sim_time > 0.0, "sim_time", "must be positive (s)")
        require(self.sim_granularity > 0.0, "sim_granularity", "must be positive (m)")
        require(self.angular_sim_granularity > 0.0, "angular_sim_granularity", "must be positive (rad)")
        require(self.vx_samples >= 1, "vx_samples", "must be >= 1")
        require(self.vth_samples >= 1, "vth_samples", "must be >= 1")
        require(self.max_vel_x is None or self.max_vel_x > 0.0, "max_vel_x", "must be positive (m/s)")
        require(self.min_vel_x >= 0.0, "min_vel_x", "must be >= 0 (m/s; no reverse)")
        if self.max_vel_x is not None:
            require(self.min_vel_x <= self.max_vel_x, "min_vel_x", "must not exceed max_vel_x")
        require(
            self.max_vel_theta is None or self.max_vel_theta > 0.0,
            "max_vel_theta",
            "must be positive (rad/s)",
        )
        require(self.acc_lim_x is None or self.acc_lim_x > 0.0, "acc_lim_x", "must be positive (m/s^2)")
        require(
            self.acc_lim_theta is None or self.acc_lim_theta > 0.0,
            "acc_lim_theta",
            "must be positive (rad/s^2)",
        )
        for name in ("path_distance_bias", "goal_distance_bias", "occdist_scale", "speed_bias"):
            require(getattr(self, name) >= 0.0, name, "must be >= 0")
        require(self.cost_scaling_factor >= 0.0, "cost_scaling_factor", "must be >= 0 (1/m)")
        require(self.margin >= 0.0, "margin", "must be >= 0 (m)")
        require(self.inflation_radius >= self.margin, "inflation_radius", "must be >= margin (m)")
        require(self.forward_point_distance >= 0.0, "forward_point_distance", "must be >= 0 (m)")
        require(self.lookahead > 0.0, "lookahead", "must be positive (m)")
        require(0.0 < self.local_resolution <= 0.2, "local_resolution", "must be in (0, 0.2] (m)")
        require(self.goal_tolerance > 0.0, "goal_tolerance", "must be positive (m)")
        require(self.blocked_path_distance >= 0.0, "blocked_path_distance", "must be >= 0 (m; 0 = off)")
        require(self.blocked_points >= 0, "blocked_points", "must be >= 0")
        require(self.ignore_mapped_within >= 0.0, "ignore_mapped_within", "must be >= 0 (m)")
        require(self.blocked_replan_after >= 0.0, "blocked_replan_after", "must be >= 0 (s)")
        require(self.patience > 0.0, "patience", "must be positive (s)")
        require(self.progress_distance >= 0.0, "progress_distance", "must be >= 0 (m)")
        require(self.max_replans >= 0, "max_replans", "must be >= 0")


@dataclass(frozen=True, eq=False)
class Evaluation:
    """One step's scoring of the window: the window, the (S,) samples v (m/s) and omega (rad/s), their
    simulated poses (S x N), (S,) least body clearance (m), admissibility and total cost (inf when
    refused), and the chosen sample's index (None when none is admissible)."""

    window: Window
    v: np.ndarray
    omega: np.ndarray
    paths: Trajectories
    clearance: np.ndarray
    admissible: np.ndarray
    cost: np.ndarray
    best: int | None


class DWA(PathFollowerEnds):
    """The dynamic window :class:`~gridnav_bullet.interfaces.Controller` (also
    :class:`~gridnav_bullet.interfaces.OdometryAware`: the window starts from the measured velocity)."""

    def __init__(self, params: DWAParams, ctx: ComponentContext) -> None:
        p = self.params = params
        robot = ctx.robot
        self.v_max = robot.max_speed if p.max_vel_x is None else min(p.max_vel_x, robot.max_speed)
        self.v_min = min(p.min_vel_x, self.v_max)
        self.w_max = robot.max_omega if p.max_vel_theta is None else min(p.max_vel_theta, robot.max_omega)
        self.acc_v = robot.max_accel if p.acc_lim_x is None else p.acc_lim_x
        self.acc_w = robot.max_alpha if p.acc_lim_theta is None else p.acc_lim_theta
        self.period = 1.0 / ctx.control_rate
        self.half_extent = (float(robot.half_extent[0]), float(robot.half_extent[1]))
        self.goal_radius = goal_radius(p.goal_tolerance, ctx.goal_tolerance)  # m, by the estimate
        self.replans = RetryCounter("replans", p.max_replans)
        # m: how far around the robot the field must be exact: the trajectories' reach, then the body's
        # circumradius and the inflation radius beyond it (footprint_clearance looks that far)
        circum = math.hypot(*self.half_extent)
        self._reach = self.v_max * p.sim_time + 2.0 * circum + p.inflation_radius
        self._path: Path | None = None
        self._command = Command.stop()
        self._measured: tuple[float, float] | None = None
        self._points = np.zeros((0, 2))
        self._field: LocalField | None = None
        self._goal_field: GoalField | None = None
        self._goal_built = (0.0, 0.0)  # (arc length m of its goal, time s) of the wavefront
        self._now = 0.0  # s: the latest step's time
        self._blocked_since: float | None = None
        self._anchor: tuple[float, float, float] | None = None  # (x m, y m, t s) of the last progress

    # --- inputs ------------------------------------------------------------------------------------------
    def observe_odometry(self, odom: Odometry) -> None:
        """The measured body velocity the next window starts from."""
        self._measured = (float(odom.v), float(odom.omega))

    def follow(self, path: Path, grid: OccupancyGrid) -> None:
        """Start following ``path`` (nodes[0] is where the robot is) with the obstacles of ``grid``."""
        self._grid = grid
        self._path = path
        self._xy = path.xy()
        seg = np.diff(self._xy, axis=0)
        self._seg_len = np.hypot(seg[:, 0], seg[:, 1])
        self._cum = np.concatenate([[0.0], np.cumsum(self._seg_len)])
        self._progress = 0.0
        self._finished = False
        self._field = None
        self._goal_field = None
        self._blocked_since = None
        self._anchor = None

    # --- the path ----------------------------------------------------------------------------------------
    def _project(self, x: float, y: float) -> float:
        """Arc length (m) of the path point nearest (x, y), among the segments that start no farther than
        two lookaheads beyond the previous projection; never behind it."""
        if len(self._seg_len) == 0:
            return 0.0
        a, ab = self._xy[:-1], np.diff(self._xy, axis=0)
        t = np.clip(
            ((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / np.maximum(self._seg_len**2, 1e-18), 0, 1
        )
        d = np.hypot(a[:, 0] + t * ab[:, 0] - x, a[:, 1] + t * ab[:, 1] - y)
        d = np.where(self._cum[:-1] <= self._progress + 2.0 * self.params.lookahead, d, np.inf)
        k = int(np.argmin(d))
        return max(self._progress, float(self._cum[k] + t[k] * self._seg_len[k]))

    def _point_at(self, s: float) -> np.ndarray:
        """The path point at arc length s (m); beyond the end, on the last segment's line."""
        total = float(self._cum[-1])
        if s <= total or len(self._seg_len) == 0 or self._seg_len[-1] <= 0.0:
            s = min(s, total)
            return np.array(
                [np.interp(s, self._cum, self._xy[:, 0]), np.interp(s, self._cum, self._xy[:, 1])]
            )
        direction = (self._xy[-1] - self._xy[-2]) / self._seg_len[-1]
        return self._xy[-1] + (s - total) * direction

    def _local_path(self, s0: float, s1: float) -> np.ndarray:
        """(K, 2) the path between arc lengths s0 and s1 (m)."""
        inner = self._xy[(self._cum > s0) & (self._cum < s1)]
        return np.vstack([self._point_at(s0), inner, self._point_at(s1)])

    # --- the window and its scores -----------------------------------------------------------------------
    def _velocity(self) -> tuple[float, float]:
        return self._measured if self._measured is not None else (self._command.v, self._command.omega)

    def _ensure_field(self, pose: Pose2) -> LocalField:
        field = self._field
        if field is None or not field.covers(pose.x, pose.y, self._reach):
            half = self._reach + FIELD_SLACK
            field = LocalField(self._grid, self._points, (pose.x, pose.y), half, self.params.local_resolution)
            self._field = field
        return field

    def _free_goal(self, field: LocalField, s_goal: float) -> float:
        """The arc length (m) of the local goal: ``s_goal``, or the first path point after it (up to the
        field's reach) where the body's centre may stand, when an obstacle the scan shows covers it."""
        total = float(self._cum[-1])
        s = np.arange(s_goal, min(s_goal + self._reach, total), GOAL_CELL / 2.0)
        if len(s) == 0:
            return s_goal
        xy = self._points_at(s)
        free = np.flatnonzero(field.at(xy[:, 0], xy[:, 1]) >= min(self.half_extent))
        return float(s[free[0]]) if len(free) else s_goal

    def _points_at(self, s: np.ndarray) -> np.ndarray:
        """(K, 2) path points at arc lengths s (K,) (m) within the path."""
        return np.stack(
            [np.interp(s, self._cum, self._xy[:, 0]), np.interp(s, self._cum, self._xy[:, 1])], -1
        )

    def _path_blocked(self, scan: Scan, pose: Pose2) -> str:
        """Why the path ahead is blocked by the new scan (a reason for a replan), or ""."""
        p = self.params
        if p.blocked_path_distance <= 0.0:
            return ""
        base = unmapped_points(scan.points_in_base(), pose, self._grid, p.ignore_mapped_within)
        if len(base) <= p.blocked_points:
            return ""
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        pts = np.stack(
            [pose.x + c * base[:, 0] - s * base[:, 1], pose.y + s * base[:, 0] + c * base[:, 1]], -1
        )
        s0 = self._progress
        ahead = self._local_path(s0, min(s0 + p.blocked_path_distance, float(self._cum[-1])))
        on_path = int(np.count_nonzero(polyline_distance(pts, ahead) < min(self.half_extent) + p.margin))
        if on_path <= p.blocked_points:
            return ""
        return f"the path is blocked: {on_path} scan points on its next {p.blocked_path_distance:g} m"

    def _goal_distance(self, field: LocalField, s_goal: float) -> GoalField:
        """The wavefront to the local goal at arc length s_goal (m), built again when the goal has moved
        GOAL_REBUILD_DISTANCE along the path or the wavefront is GOAL_REBUILD_AGE old (a goal a little
        further along a straight path only adds a constant to every sample's distance, which changes no
        choice)."""
        built = self._goal_built
        if (
            self._goal_field is None
            or abs(s_goal - built[0]) > GOAL_REBUILD_DISTANCE
            or self._now - built[1] >= GOAL_REBUILD_AGE
        ):
            target = self._point_at(s_goal)
            self._goal_field = GoalField(
                field,
                (float(target[0]), float(target[1])),
                min(self.half_extent) + self.params.margin,
                GOAL_CELL,
            )
            self._goal_built = (s_goal, self._now)
        return self._goal_field

    def evaluate(self, pose: Pose2, velocity: tuple[float, float] | None = None) -> Evaluation:
        """Score the window at ``pose`` (map frame) from ``velocity`` (v m/s, omega rad/s; default the
        measured or last commanded one) on the current path and obstacles."""
        if self._path is None:
            raise RuntimeError("DWA.evaluate() called before follow()")
        p = self.params
        v0, w0 = self._velocity() if velocity is None else velocity
        window = dynamic_window(
            v0,
            w0,
            v_limits=(self.v_min, self.v_max),
            w_max=self.w_max,
            acc_v=self.acc_v,
            acc_w=self.acc_w,
            period=self.period,
        )
        v_axis, w_axis = sample_window(window, p.vx_samples, p.vth_samples)
        n = step_count(v_axis, w_axis, p.sim_time, p.sim_granularity, p.angular_sim_granularity)
        paths = rollout(pose.x, pose.y, pose.theta, v_axis, w_axis, p.sim_time / n, n)
        v, w = np.repeat(v_axis, len(w_axis)), np.tile(w_axis, len(v_axis))
        field = self._ensure_field(pose)
        body = self.half_extent, p.inflation_radius
        now = float(footprint_clearance(field, Poses.of(pose.as_array()[None, :]), *body)[0])
        clearance = least_clearance(field, Poses(paths.x, paths.y, paths.cos, paths.sin), *body)
        floor = min(p.margin, now) - 1e-9  # a robot already inside the margin must not come closer
        admissible = clearance >= floor
        cost = np.where(admissible, self._scores(pose, field, v, paths, clearance), np.inf)
        best = int(np.argmin(cost)) if admissible.any() else None
        return Evaluation(window, v, w, paths, clearance, admissible, cost, best)

    def _scores(
        self, pose: Pose2, field: LocalField, v: np.ndarray, paths: Trajectories, clearance: np.ndarray
    ) -> np.ndarray:
        """(S,) cost of each trajectory from its end pose and least body clearance (S,) (m)."""
        p = self.params
        s0 = self._progress
        s_goal = self._free_goal(field, min(s0 + p.lookahead, float(self._cum[-1])))
        local = self._local_path(s0, s_goal)
        front_target = self._point_at(s_goal + p.forward_point_distance)
        end = np.stack([paths.x[:, -1], paths.y[:, -1]], -1)
        tip = end + p.forward_point_distance * np.stack([paths.cos[:, -1], paths.sin[:, -1]], -1)
        path_d = polyline_distance(end, local)
        goal = self._xy[-1]
        if p.forward_point_distance > 0.0 and math.hypot(goal[0] - pose.x, goal[1] - pose.y) > (
            p.forward_point_distance
        ):  # the nose is kept on the path (as far as it reaches) away from the goal only (move_base's
            # alignment cost)
            path_d = path_d + polyline_distance(tip, self._local_path(s0, s_goal + p.forward_point_distance))
        goal_d = self._goal_distance(field, s_goal).distance(end[:, 0], end[:, 1])
        if p.forward_point_distance > 0.0:
            goal_d = goal_d + np.hypot(tip[:, 0] - front_target[0], tip[:, 1] - front_target[1])
        near = clearance < p.inflation_radius
        obstacle = np.where(
            near, MAX_COST * np.exp(-p.cost_scaling_factor * np.maximum(clearance - p.margin, 0.0)), 0.0
        )
        return (
            0.5 * p.path_distance_bias * path_d
            + 0.5 * p.goal_distance_bias * goal_d
            + p.occdist_scale * obstacle
            + p.speed_bias * (self.v_max - v)
        )

    # --- the step ----------------------------------------------------------------------------------------
    def step(self, estimate: Estimate, scan: Scan | None, t: float) -> ControlOutput:
        """One control step: command the best admissible velocity of the window."""
        if self._path is None:
            raise RuntimeError("DWA.step() called before follow()")
        ev = EventBuffer(t)
        self._now = t
        end = self._goal_or_lost(estimate, ev)
        if end is not None:
            return end
        pose = estimate.pose
        if scan is not None:
            self._points = scan.points_in_map(pose)
            self._field = None
        self._progress = self._project(pose.x, pose.y)
        blocked = self._path_blocked(scan, pose) if scan is not None else ""
        if blocked:
            return self._replan(blocked, ev)
        stalled = self._stalled(pose, t)
        if stalled:
            return self._replan(stalled, ev)
        result = self.evaluate(pose)
        if result.best is not None:
            self._blocked_since = None
            command = Command(float(result.v[result.best]), float(result.omega[result.best]))
            return self._output(command, "active", "", ev)
        return self._blocked(pose, result.window, t, ev)

    def _stalled(self, pose: Pose2, t: float) -> str:
        """Why the robot has made no progress (a reason for a replan), or "" while it has."""
        anchor = self._anchor
        if (
            anchor is None
            or math.hypot(pose.x - anchor[0], pose.y - anchor[1]) >= self.params.progress_distance
        ):
            self._anchor = (pose.x, pose.y, t)
            return ""
        if t - anchor[2] >= self.params.patience - 1e-9:
            self._anchor = (pose.x, pose.y, t)
            return f"no progress: moved less than {self.params.progress_distance:g} m in {self.params.patience:g} s"
        return ""

    def _replan(self, reason: str, ev: EventBuffer) -> ControlOutput:
        """Stop and ask for a replan (``obstacle_stop``), or give up past max_replans."""
        ev.add("obstacle_stop", reason, "warning")
        if self.replans.hit():
            why = f"replan bound hit ({self.replans.count - 1} replans)"
            ev.add("stuck", why, "error", **self.replans.data())
            return self._output(Command.stop(), "stuck", why, ev)
        return self._output(Command.stop(), "replan", reason, ev)

    def _blocked(self, pose: Pose2, window: Window, t: float, ev: EventBuffer) -> ControlOutput:
        """No admissible trajectory: brake as hard as the window allows and turn toward the lookahead
        point; after blocked_replan_after seconds of it, a replan (bounded by max_replans)."""
        if self._blocked_since is None:
            self._blocked_since = t
            ev.add("dwa_blocked", "no admissible trajectory in the window: stop and rotate", "warning")
        if t - self._blocked_since >= self.params.blocked_replan_after - 1e-9:
            self._blocked_since = None
            return self._replan(f"no admissible trajectory for {self.params.blocked_replan_after:g} s", ev)
        target = self._point_at(min(self._progress + self.params.lookahead, float(self._cum[-1])))
        alpha = float(heading_error(pose.x, pose.y, pose.theta, float(target[0]), float(target[1])))
        omega = min(max(math.copysign(self.w_max, alpha), window.w_lo), window.w_hi)
        return self._output(Command(window.v_lo, omega), "active", "no admissible trajectory", ev)


def make_dwa(params: Mapping[str, Any], ctx: ComponentContext) -> DWA:
    """Registry factory: controller ``dwa``."""
    return DWA(parse_params(DWAParams, params), ctx)
