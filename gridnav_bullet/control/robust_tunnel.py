"""The paper's tunnel controller, tracked in the odometry frame between nodes (registry name
``robust_tunnel``).

The paper's controller (control/tunnel.py) compares every map estimate with the tunnel; under a
considerable localization error the estimate wanders and jumps, so the robot leaves the tunnel without
moving off it, twists, re-anchors the tunnel on the drifted estimate and chases the error. This controller
splits the frames as Nav2 does (map -> odom -> base_link): odometry is smooth and drifts slowly, the map
correction jumps. At the start of each segment it takes the map -> odom correction

    T = estimate (+) odom^-1        (the mean over the last ``anchor_window`` s of estimates)

and holds it for the whole segment: the pose it compares with the tunnel and the node is T (+) odom, which
moves only as the wheels move. The correction is taken again only where a segment begins (a node is
reached, the localizer is found again, a new path is followed), where the robot stands still or twists.
Leaving the tunnel then means the wheels really went off the line (slip, a push, a bad twist): the tunnel
is re-anchored on the odometry pose without a new correction (``correct_on_exit`` takes one).

The tracked pose reaches the paper's logic only through the parent's pose hook, ``_control_pose``: the
override returns the step's tracked pose, and takes the new correction where the parent says a tunnel is
about to be built. ``pass_nodes`` overrides the parent's ``_node_passed`` hook,
``register_stops`` its ``_recount_obstacles`` hook. Everything else (twist then drive, held commands, the
obstacle checks, the bounds) is the paper controller's, inherited. A controller that is not given odometry
(no :meth:`observe_odometry` call) falls back on the map estimate, i.e. behaves exactly as ``tunnel``.

Frames: estimates, tunnel circles and the corrected odometry pose in ``map``; odometry in ``odom``.
Units: m, s, rad.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..geometry import Pose2, circular_mean
from ..grid import OccupancyGrid
from ..interfaces import ComponentContext, ControlOutput, Estimate, Odometry, Path, Scan
from ..localization.scan_match import register_scan
from ..params import parse_params, require
from .common import EventBuffer
from .tunnel import Anchor, KeptScan, TunnelController, TunnelParams


@dataclass(frozen=True)
class RobustTunnelParams(TunnelParams):
    """The tunnel controller's parameters (see :class:`~gridnav_bullet.control.tunnel.TunnelParams`) and:

    anchor_window (s, 0 = the newest estimate only): the map -> odom correction taken at a segment's start
      is the mean of the corrections of the estimates over this long a window before it (white jitter of
      the estimate averages out; a slow error does not, and is taken as it is).
    correct_on_exit: when the odometry pose leaves the tunnel, also take a new correction from the
      estimate (False: re-anchor the tunnel on the odometry pose only).
    register_stops: before an obstacle stop, register the scan on the follow() map near the tracked pose
      (localization/scan_match.py) and count again the points that are not known obstacles, placed from
      the registered pose: a known wall seen through an estimate off by more than the check's tolerance
      then does not stop the robot; a new obstacle still does.
    register_anchor: the correction taken at a segment's start is refined by registering the newest scan
      on the follow() map near the pose it gives (the same correlative matcher; kept when the fit is not
      clearly better): where the lidar sees the walls decides where the robot is, not the estimate alone.
    anchor_fit (m, 0 = off): and only when the scan then fits the map well, its mean (capped) end-point
      distance to the nearest obstacle at most this; a better but poor fit (a corridor matched one door
      off) keeps the averaged correction.
    replan_from_correction: a replan starts from the pose a new correction gives (averaged and, with
      register_anchor, registered on the newest scan; interfaces.PlanStartSource) instead of the estimate:
      an estimate inside a wall's clearance no longer blocks the start.
    lost_drive (m, 0 = stop as the paper does): while the localizer reports itself lost, go on for up to
      this far (odometry, straight-line from where it was lost) on the held correction (+) odometry,
      with the last localized estimate's covariance; the lidar-registered correction taken at the next
      node re-localizes the tunnel. Beyond it, the paper's stop-and-wait (max_lost_time). The base_link
      safety checks do not use the estimate and stay on (the ``safety.stop_when_lost`` a stack sets off
      with it).
    pass_nodes: an intermediate node also counts as reached once the tracked pose is inside the node's
      circle (P_n R) and past the line through the node square to the planned step (previous node ->
      node). The paper's reach circle (reach_fraction P_n R) alone makes a robot whose heading is off by
      more than the aim bound drive past the node, leave the tunnel, turn back to the node and turn again
      to the next one. The last node keeps the reach circle (goal_reach).
    """

    anchor_window: float = 1.0
    correct_on_exit: bool = False
    register_stops: bool = True
    register_anchor: bool = True
    anchor_fit: float = 0.0
    replan_from_correction: bool = True
    lost_drive: float = 0.0
    pass_nodes: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        require(math.isfinite(self.lost_drive) and self.lost_drive >= 0.0, "lost_drive", "must be >= 0 (m)")
        require(self.anchor_fit >= 0.0, "anchor_fit", "must be >= 0 (m)")
        require(
            math.isfinite(self.anchor_window) and self.anchor_window >= 0.0,
            "anchor_window",
            "must be >= 0 (s)",
        )


def map_from_odom(estimate: Pose2, odom: Pose2) -> Pose2:
    """The correction T with T (+) odom = estimate: the odom frame's pose in the map frame."""
    return estimate.compose(odom.inverse())


def mean_pose(poses: np.ndarray) -> Pose2:
    """Mean of (N, 3) poses [x, y, theta]: arithmetic in x and y, circular in theta."""
    return Pose2(float(poses[:, 0].mean()), float(poses[:, 1].mean()), circular_mean(poses[:, 2]))


class RobustTunnelController(TunnelController):
    """:class:`TunnelController` that tracks the corrected odometry pose within a segment; also
    :class:`~gridnav_bullet.interfaces.OdometryAware` and :class:`~gridnav_bullet.interfaces.PoseTracker`."""

    params: RobustTunnelParams

    def __init__(self, params: RobustTunnelParams, ctx: ComponentContext) -> None:
        super().__init__(params, ctx)
        self._odom: Odometry | None = None
        self._correction: Pose2 | None = None  # map -> odom, held for the segment
        window = max(1, int(round(params.anchor_window * ctx.control_rate)) + 1)
        self._recent: deque[tuple[float, float, float]] = deque(maxlen=window)  # corrections, newest last
        self._map_estimate: Estimate | None = None  # the localizer's estimate of this step
        self._current: Estimate | None = None  # what the tunnel logic sees this step (_control_pose)
        self._last_scan: tuple[np.ndarray, Pose2] | None = None  # newest end points (base) and odom there
        self._good: Estimate | None = None  # the newest estimate that was not lost
        self._lost_at: Pose2 | None = None  # odometry pose where the localizer was lost (lost_drive)

    # --- the odometry hook ------------------------------------------------------------------------------
    def observe_odometry(self, odom: Odometry) -> None:
        """interfaces.OdometryAware: the wheel odometry of this control step (called before step())."""
        self._odom = odom

    def planning_pose(self) -> Pose2 | None:
        """interfaces.PlanStartSource: the pose a new correction gives (None without odometry or with
        replan_from_correction off: the runner plans from the estimate)."""
        if not self.params.replan_from_correction or self._odom is None or not self._recent:
            return None
        self._take_correction()
        assert self._correction is not None
        return self._correction.compose(self._odom.pose)

    def tracked_pose(self) -> Pose2 | None:
        """interfaces.PoseTracker: the held correction (+) the odometry now; None before the first segment
        or without odometry."""
        if self._odom is None or self._correction is None:
            return None
        return self._correction.compose(self._odom.pose)

    def reanchor(self, pose: Pose2) -> None:
        """interfaces.PoseTracker: the correction that puts the track at ``pose`` now; the recent
        corrections (taken from the estimates before) are replaced by it."""
        if self._odom is None:
            return
        self._correction = map_from_odom(pose, self._odom.pose)
        c = self._correction
        self._recent.clear()
        self._recent.append((c.x, c.y, c.theta))
        self._lost_at = None

    @property
    def correction(self) -> Pose2 | None:
        """The held map -> odom correction (None before the first segment or without odometry)."""
        return self._correction

    # --- the step -----------------------------------------------------------------------------------
    def follow(self, path: Path, grid: OccupancyGrid) -> None:
        super().follow(path, grid)
        self._correction = None  # a new path: the first segment takes a new correction

    def step(self, estimate: Estimate, scan: Scan | None, t: float) -> ControlOutput:
        """Remember the estimate's correction, then run the paper's step on the corrected odometry pose."""
        self._map_estimate = estimate
        if scan is not None and self._odom is not None:
            self._last_scan = (scan.points_in_base(), self._odom.pose)
        if self._good is None:  # the first estimate is the pose the localizer was reset to, lost or not
            self._good = replace(estimate, lost=False)
        if self._odom is not None and (not estimate.lost or not self._recent):
            c = map_from_odom(estimate.pose, self._odom.pose)
            self._recent.append((c.x, c.y, c.theta))
        if self._drives_lost(estimate):
            assert self._good is not None
            self._current = self._tracked(replace(self._good, stamp=estimate.stamp))
        elif self._odom is None or self._correction is None or estimate.lost:
            self._current = estimate
        else:
            self._current = self._tracked(estimate)
        return super().step(estimate, scan, t)

    def _drives_lost(self, estimate: Estimate) -> bool:
        """Whether this step goes on despite a lost localizer (lost_drive): lost, with a localized estimate
        before (or the first one: a filter that calls itself lost at its first scan, on a map whose
        furniture moved, was reset where the robot stands) and the odometry within lost_drive of where it
        was lost. Lost before the first segment, the correction is taken from that estimate."""
        if not estimate.lost:
            self._good, self._lost_at = estimate, None
            return False
        p = self.params
        if p.lost_drive <= 0.0 or self._odom is None or self._good is None:
            return False
        if self._correction is None:
            self._take_correction()
            if self._correction is None:
                return False
        if self._lost_at is None:
            self._lost_at = self._odom.pose
        return self._odom.pose.distance_to(self._lost_at) <= p.lost_drive

    def _tracked(self, estimate: Estimate) -> Estimate:
        """The estimate with its pose replaced by correction (+) odometry (covariance and lost kept)."""
        assert self._odom is not None and self._correction is not None
        pose = self._correction.compose(self._odom.pose)
        return Estimate(estimate.stamp, pose, estimate.covariance, estimate.lost)

    def _take_correction(self) -> None:
        """A new map -> odom correction from the recent estimates; the tracked pose follows it."""
        if self._odom is None or not self._recent or self._map_estimate is None:
            return
        self._correction = mean_pose(np.asarray(self._recent, dtype=float))
        if self.params.register_anchor:
            self._correction = self._registered(self._correction)
        self._current = self._tracked(self._map_estimate)

    def _registered(self, correction: Pose2) -> Pose2:
        """The correction that puts the newest scan where it fits the map best, near where ``correction``
        puts it; ``correction`` itself without a scan, a map, or a clearly better fit."""
        if self._last_scan is None or self._grid is None or self._map_estimate is None:
            return correction
        pts, odom_there = self._last_scan
        est = self._current if self._current is not None else self._map_estimate  # its covariance
        match = register_scan(
            self._grid, pts, correction.compose(odom_there), est.position_std, est.heading_std
        )
        good = self.params.anchor_fit <= 0.0 or match.fit_after <= self.params.anchor_fit
        return map_from_odom(match.pose, odom_there) if match.accepted and good else correction

    # --- the parent's hooks -----------------------------------------------------------------------------
    def _control_pose(
        self, estimate: Estimate, anchor: Anchor | None = None, ev: EventBuffer | None = None
    ) -> Estimate:
        """The pose hook: the tracked pose of this step (after any new correction). A tunnel built for a new
        node ("segment") or after the localizer was found again ("recovered") first takes a new
        correction; a tunnel exit ("exit") keeps the held one unless correct_on_exit."""
        if anchor is not None and (anchor != "exit" or self.params.correct_on_exit):
            assert ev is not None
            self._take_correction()
            if self._correction is not None:
                ev.add(
                    "odom_correction",
                    "map -> odom correction taken from the estimate",
                    correction=[self._correction.x, self._correction.y, self._correction.theta],
                )
        return self._current if self._current is not None else estimate

    def _node_passed(self, pose: Pose2) -> bool:
        """pass_nodes: an intermediate node's circle entered beyond the line square to the planned step."""
        seg, path = self._segment, self._path
        assert seg is not None and path is not None
        if not self.params.pass_nodes or seg.index == 0 or seg.index >= len(path.nodes) - 1:
            return False
        prev = path.nodes[seg.index - 1]
        dx, dy = pose.x - seg.node.x, pose.y - seg.node.y
        if math.hypot(dx, dy) > seg.radius:
            return False
        return dx * (seg.node.x - prev.x) + dy * (seg.node.y - prev.y) >= 0.0

    def _recount_obstacles(self, count: int) -> int:
        """register_stops: the count again with each kept scan placed from the pose at which it fits the
        follow() map (a scan that does not fit clearly better keeps its pose and tolerance)."""
        if not self.params.register_stops or self._grid is None:
            return count
        heading_std = self._map_estimate.heading_std if self._map_estimate is not None else 0.0
        registered: list[KeptScan] = []
        for pts, pose, std in self._scans:
            match = register_scan(self._grid, pts, pose, std, heading_std)
            registered.append((pts, match.pose, 0.0) if match.accepted else (pts, pose, std))
        return self._count_obstacles(registered)


def make_robust_tunnel(params: Mapping[str, Any], ctx: ComponentContext) -> RobustTunnelController:
    """Registry factory: controller ``robust_tunnel``."""
    return RobustTunnelController(parse_params(RobustTunnelParams, params), ctx)
