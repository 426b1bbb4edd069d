"""The robot's working map during a run: the prior map plus what the lidar added on replans, and the rules
by which added cells are taken back (docs/architecture.md, decision 6).

On every replan the runner hands :meth:`WorkingMap.update` the newest scan and the pose to place it from
(the estimate, or the estimate registered on the prior map by ``localization/scan_match.py``):

1. cells that earlier updates ADDED and that this scan's beams now pass through are freed (an obstacle
   that moved away, spurious returns); the prior map's own obstacles are freed only with
   ``free_prior_after = n > 0`` (the robust stack), once beams have passed through them in n updates while
   no end point of those scans lay within the protection distance of them (an outdated map's moved or
   removed furniture: without it a post the prior holds 0.4 m off its place closes a gap for good, and the
   real post beside it is never mapped because its points re-observe the phantom). The protection keeps the
   faces of real obstacles, which a beam grazes through a poor estimate: their own end points lie beside
   them. Only cells within ``PRIOR_FREE_RANGE`` of the sensor count, where a heading error moves a beam
   little;
2. scan end points farther than the re-observation tolerance from every obstacle already in the map are
   marked occupied (a point nearer than that re-observes a known obstacle through the estimate's error);
   the points of a held safety stop are added from 0.1 m on, where this scan sees them too;
3. added cells under the robot's own body are freed: the robot cannot stand inside an obstacle, so those
   are points the estimate's error put there (without it a robot stopped beside a new box found its own
   start blocked).

Frames: poses and points in ``map``; units m. Grids are :class:`~gridnav_bullet.grid.OccupancyGrid`
(``prob[i, j]``, row 0 at the bottom).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..clearance import std_widened
from ..geometry import Pose2
from ..grid import OccupancyGrid
from ..interfaces import Estimate, Event, Scan
from ..localization.scan_match import register_scan

#: a scan point within this distance (m) of an obstacle already in the map re-observes it; only points
#: farther away are added to the map on a replan
REOBSERVED_DISTANCE = 0.1
#: ...widened by this many times the estimate's position std, up to REOBSERVED_MAX (m)
REOBSERVED_STD_FACTOR = 2.0
REOBSERVED_MAX = 0.3
#: a prior obstacle cell counts as seen through only within this distance (m) of the sensor, and only when no
#: end point of the scan lies within PRIOR_PROTECT (m, at least the re-observation tolerance) of its centre
PRIOR_FREE_RANGE = 3.5
PRIOR_PROTECT = 0.15
#: a held stop's point is mapped only where the update's scan has an end point within this distance (m)
HELD_CONFIRM = 0.1


def reobserved_tolerance(position_std: float) -> float:
    """The distance (m) within which a scan point re-observes an obstacle already in the map, for an
    estimate of this position std (m): a wall seen through a poor estimate lands off the wall by about the
    estimate's error."""
    return std_widened(REOBSERVED_DISTANCE, REOBSERVED_STD_FACTOR, position_std, REOBSERVED_MAX)


@dataclass(frozen=True)
class MapUpdate:
    """What one update did: ``points`` scan end points added, ``cleared`` added cells freed again,
    ``prior_freed`` prior obstacle cells freed (``free_prior_after``)."""

    points: int
    cleared: int
    prior_freed: int = 0


class WorkingMap:
    """The prior map plus the cells replans added (and may free again).

    prior: the robot's prior map. body_radius: m, the disc around the pose whose added cells are freed (the
    robot's inradius; one cell is added). free_prior_after: 0 = the prior's obstacles are never freed; n > 0
    = a prior obstacle cell that beams passed through in n updates is freed (see the module's docstring)."""

    def __init__(self, prior: OccupancyGrid, body_radius: float, free_prior_after: int = 0) -> None:
        if free_prior_after < 0:
            raise ValueError(f"free_prior_after must be >= 0, got {free_prior_after}")
        self.prior = prior
        self.base = prior  # the prior without the obstacle cells beams showed empty
        self.grid = prior  # the current map: base + added cells
        self.body_radius = float(body_radius)
        self.free_prior_after = int(free_prior_after)
        self._added = np.zeros(prior.shape, dtype=bool)  # (rows, cols): cells an update marked
        self._through = np.zeros(prior.shape, dtype=np.int32)  # updates whose beams passed a prior cell
        self._prior_freed = np.zeros(prior.shape, dtype=bool)

    @property
    def prior_freed(self) -> np.ndarray:
        """(rows, cols) bool, read-only: the prior obstacle cells updates freed."""
        view = self._prior_freed.view()
        view.flags.writeable = False
        return view

    @property
    def added(self) -> np.ndarray:
        """(rows, cols) bool, read-only: the cells updates marked and have not freed."""
        view = self._added.view()
        view.flags.writeable = False
        return view

    def update(
        self,
        scan: Scan,
        pose: Pose2,
        position_std: float,
        within: float = math.inf,
        held: np.ndarray | None = None,
    ) -> MapUpdate:
        """Free what the scan sees through, add its new end points (placed from ``pose``; only those within
        ``within`` m of it), free the body's disc; ``position_std`` (m) is the estimate's, for the
        re-observation tolerance. held: (K, 2) base_link points (m) of the scan that held a safety stop,
        added where they lie farther than REOBSERVED_DISTANCE from the map's obstacles (whatever the
        estimate's std widens the tolerance to) and this scan has an end point within HELD_CONFIRM of them
        (not a spurious return): they stopped the robot, and a post the map holds 0.2-0.3 m off its place
        would otherwise leave its gap open; nearer, they are the wall the map has."""
        tol = reobserved_tolerance(position_std)
        pts = ends = scan.points_in_map(pose)
        cleared = self.clear_seen_through(scan, pose, short=tol)
        freed = self._free_prior(scan, pose, ends, tol) if self.free_prior_after else 0
        if math.isfinite(within):
            pts = pts[np.hypot(pts[:, 0] - pose.x, pts[:, 1] - pose.y) <= within]
        if len(pts):
            pts = pts[self.grid.clearance_at(pts) > tol]
        if held is not None and len(held):
            h = pose.apply(held)
            h = h[self.grid.clearance_at(h) > REOBSERVED_DISTANCE]
            if len(h) and len(ends):  # only where this scan sees them too (not a spurious return)
                h = h[cKDTree(ends).query(h, k=1)[0] <= HELD_CONFIRM]
            pts = np.vstack([pts.reshape(-1, 2), h])
        self.grid = self.grid.mark_points(pts, 1.0)
        rc = self.grid.world_to_cell(pts)
        rc = rc[self.grid.in_bounds(rc)]
        self._added[rc[:, 0], rc[:, 1]] = True
        cleared += self.clear_footprint(pose)
        return MapUpdate(int(len(pts)), cleared, freed)

    def registered(self, scan: Scan, est: Estimate, t: float) -> tuple[Pose2, Event | None]:
        """The pose near the estimate at which the scan fits the prior map's obstacles (those not freed)
        (localization/scan_match.py), so known walls seen through a poor estimate do not come back as
        phantom walls beside themselves, and its ``scan_registered`` event at ``t`` (s); the estimate and
        None when the match is not accepted."""
        match = register_scan(self.base, scan.points_in_base(), est.pose, est.position_std, est.heading_std)
        if not match.accepted:
            return match.pose, None
        dx, dy, dth = match.shift
        return match.pose, Event(
            t,
            "scan_registered",
            f"map update: the scan fits the map {math.hypot(dx, dy):.2f} m and {dth:+.3f} rad from the "
            f"estimate (mean end-point distance {match.fit_before:.3f} -> {match.fit_after:.3f} m)",
            "info",
            {
                "shift": [dx, dy, dth],
                "fit_before": match.fit_before,
                "fit_after": match.fit_after,
                "points": match.points,
            },
        )

    def clear(self, scan: Scan, pose: Pose2, position_std: float, within: float) -> MapUpdate:
        """Nav2's clear-costmap-except-region recovery (``clear_map``, :mod:`gridnav_bullet.stack.recovery`): every added cell back to the prior, then this scan's
        update (from ``pose``) with its end points within ``within`` m only (what stopped the robot stays
        mapped). ``cleared`` counts the added cells taken back."""
        freed = int(np.count_nonzero(self._added))
        self.grid = self.base
        self._added = np.zeros(self.prior.shape, dtype=bool)
        done = self.update(scan, pose, position_std, within)
        return MapUpdate(done.points, freed + done.cleared, done.prior_freed)

    def clear_footprint(self, pose: Pose2) -> int:
        """Free the ADDED cells whose centres lie within ``body_radius`` plus one cell of ``pose``; returns
        the cells freed."""
        grid = self.grid
        r = self.body_radius + grid.resolution
        rc = grid.world_to_cell(np.array([pose.x, pose.y]))
        k = int(np.ceil(r / grid.resolution))
        rows = np.arange(rc[0] - k, rc[0] + k + 1)
        cols = np.arange(rc[1] - k, rc[1] + k + 1)
        rr, cc = np.meshgrid(rows, cols, indexing="ij")
        inside = grid.in_bounds(np.stack([rr, cc], axis=-1))
        rr, cc = rr[inside], cc[inside]
        centres = grid.cell_to_world(np.stack([rr, cc], axis=-1))
        near = np.hypot(centres[:, 0] - pose.x, centres[:, 1] - pose.y) <= r
        rr, cc = rr[near], cc[near]
        hit = self._added[rr, cc]
        return self._free(rr[hit], cc[hit])

    def clear_seen_through(self, scan: Scan, pose: Pose2, short: float) -> int:
        """Free the ADDED cells this scan's beams (from ``pose``) pass through (:meth:`seen_through`);
        returns the cells freed."""
        if not self._added.any():
            return 0
        return self._free(*np.nonzero(self.seen_through(scan, pose, short) & self._added))

    def seen_through(self, scan: Scan, pose: Pose2, short: float, reach: float = math.inf) -> np.ndarray:
        """(rows, cols) bool: the cells this scan's beams (from ``pose``) pass through. Beams are sampled
        every half cell up to ``short`` (m, at least 1.5 cells) short of their end point, so a surface seen
        again through a slightly different estimate is not eroded, and up to ``reach`` (m) from the sensor;
        no-return beams (inf) pass up to range_max, beams without a reading (nan: dropout, blackout) pass
        nothing."""
        grid = self.grid
        res = grid.resolution
        hit = np.zeros(grid.shape, dtype=bool)
        ranges = np.where(np.isposinf(scan.ranges), scan.range_max, scan.ranges) - max(1.5 * res, short)
        ranges = np.minimum(ranges, reach)
        keep = ranges > 0  # False for nan
        if not keep.any():
            return hit
        sensor = pose.compose(scan.sensor_pose)
        ang = scan.angles[keep] + sensor.theta
        length = ranges[keep]
        steps = np.arange(0.0, float(length.max()), 0.5 * res)  # (K,) m along each beam
        inside = steps[None, :] <= length[:, None]  # (B, K)
        xs = sensor.x + steps[None, :] * np.cos(ang)[:, None]
        ys = sensor.y + steps[None, :] * np.sin(ang)[:, None]
        rc = grid.world_to_cell(np.stack([xs[inside], ys[inside]], axis=-1))
        rc = rc[grid.in_bounds(rc)]
        hit[rc[:, 0], rc[:, 1]] = True
        return hit

    def _free_prior(self, scan: Scan, pose: Pose2, ends: np.ndarray, tol: float) -> int:
        """Count this update against the prior obstacle cells its beams passed within PRIOR_FREE_RANGE of
        the sensor and none of its end points ``ends`` ((K, 2), map frame) lies near, and free those
        counted ``free_prior_after`` times; a cell an end point lies near starts its count again. Returns
        the cells freed."""
        base_occ = self.base.occupied()
        if not base_occ.any():
            return 0
        near = self.seen_through(scan, pose, short=tol, reach=PRIOR_FREE_RANGE)
        candidates = np.argwhere(near & base_occ & ~self._added)
        protect = max(tol, PRIOR_PROTECT)
        occ_rc = np.argwhere(base_occ & (self._through > 0))
        if len(ends):
            tree = cKDTree(ends)
            if len(candidates):
                d, _ = tree.query(self.grid.cell_to_world(candidates), k=1)
                candidates = candidates[d > protect]
            if len(occ_rc):  # an end point beside a counted cell: the count starts again
                d, _ = tree.query(self.grid.cell_to_world(occ_rc), k=1)
                reset = occ_rc[d <= protect]
                self._through[reset[:, 0], reset[:, 1]] = 0
        if len(candidates) == 0:
            return 0
        rows, cols = candidates[:, 0], candidates[:, 1]
        self._through[rows, cols] += 1
        done = self._through[rows, cols] >= self.free_prior_after
        rows, cols = rows[done], cols[done]
        if len(rows) == 0:
            return 0
        prob = self.base.prob.copy()
        prob[rows, cols] = 0.0
        base = self.base.with_prob(prob)
        base.derive_distance_field(self.base)
        self.base = base
        grid_prob = self.grid.prob.copy()
        grid_prob[rows, cols] = 0.0
        self.grid = self.grid.with_prob(grid_prob)
        self._prior_freed[rows, cols] = True
        self._through[rows, cols] = 0
        return int(len(rows))

    def _free(self, rows: np.ndarray, cols: np.ndarray) -> int:
        """Give the added cells (rows, cols) back their prior probability; returns how many."""
        if len(rows) == 0:
            return 0
        prob = self.grid.prob.copy()
        prob[rows, cols] = self.base.prob[rows, cols]
        self.grid = self.grid.with_prob(prob)
        self._added[rows, cols] = False
        return int(len(rows))
