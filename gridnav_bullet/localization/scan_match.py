"""Scan-to-map registration for map updates: the pose near an estimate at which a scan fits the known map.

When the controller stops for a new obstacle, the runner adds the scan's end points to the map. Seen through
an estimate that is off by e, a known wall lands e away from itself: a phantom wall that narrows corridors
and doors (with 0.2 m of error it closed office1's doors in 3 of 3 seeds). Registering the scan first puts
the walls back on the walls, so only what is really new is added.

The search is correlative (as in Olson's correlative scan matching): every pose of a grid of positions and
headings around the estimate is scored by the mean distance of the end points to the nearest known obstacle,
each distance capped so that points of a new obstacle (far from anything mapped) weigh the same at every
pose and do not pull the match. A coarse pass over the whole window, then a fine one around its best. The
estimate is kept unless the best pose fits clearly better (:attr:`MatchParams.min_gain`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import Pose2, wrap_angle
from ..grid import OccupancyGrid
from ..registry import require


@dataclass(frozen=True)
class MatchParams:
    """reach_factor, reach_min, reach_max: the position window is +-clip(reach_factor * position std,
    reach_min, reach_max) m around the estimate; turn_factor, turn_min, turn_max: the same for the heading
    (rad, from the heading std). coarse_step (m) / coarse_turn (rad): the first pass's grid; fine_step /
    fine_turn: the second pass's, over one coarse cell around the first pass's best. cap (m): an end point
    counts at most this far from the map. max_points: end points used (evenly spread over the scan).
    min_gain: the match replaces the estimate only when it lowers the mean distance by at least this share
    of it (0.3 = 30 % lower), and min_points: only with at least this many end points."""

    reach_factor: float = 2.5
    reach_min: float = 0.1
    reach_max: float = 0.6
    turn_factor: float = 2.5
    turn_min: float = 0.05
    turn_max: float = 0.3
    coarse_step: float = 0.05
    coarse_turn: float = 0.02
    fine_step: float = 0.01
    fine_turn: float = 0.005
    cap: float = 0.3
    max_points: int = 90
    min_gain: float = 0.3
    min_points: int = 20

    def __post_init__(self) -> None:
        for name in ("reach_factor", "turn_factor", "reach_min", "turn_min", "cap", "min_gain"):
            require(getattr(self, name) >= 0, name, "must be >= 0")
        require(self.reach_max >= self.reach_min, "reach_max", "must be >= reach_min")
        require(self.turn_max >= self.turn_min, "turn_max", "must be >= turn_min")
        for name in ("coarse_step", "coarse_turn", "fine_step", "fine_turn"):
            require(getattr(self, name) > 0, name, "must be > 0")
        require(self.max_points >= 1, "max_points", "must be >= 1")
        require(self.min_points >= 1, "min_points", "must be >= 1")


@dataclass(frozen=True)
class Match:
    """The result of :func:`register_scan`: the pose to use (``best`` when ``accepted``, else the
    estimate), the estimate, the best pose found, the mean capped end-point distance (m) at the estimate and
    at the best pose, and the number of end points used."""

    pose: Pose2
    estimate: Pose2
    best: Pose2
    accepted: bool
    fit_before: float
    fit_after: float
    points: int

    @property
    def shift(self) -> tuple[float, float, float]:
        """(dx m, dy m, dtheta rad) from the estimate to the pose used."""
        return (
            self.pose.x - self.estimate.x,
            self.pose.y - self.estimate.y,
            float(wrap_angle(self.pose.theta - self.estimate.theta)),
        )


def _fits(
    grid: OccupancyGrid, points: np.ndarray, xy: np.ndarray, thetas: np.ndarray, cap: float
) -> np.ndarray:
    """(T, P) mean capped distance of the base-frame ``points`` (K, 2) to the map, for the base poses at
    every heading thetas (T,) and position xy (P, 2)."""
    c, s = np.cos(thetas)[:, None], np.sin(thetas)[:, None]
    px, py = points[:, 0][None], points[:, 1][None]
    rx, ry = c * px - s * py, s * px + c * py  # (T, K) the points rotated
    wx = rx[:, None, :] + xy[None, :, 0, None]  # (T, P, K)
    wy = ry[:, None, :] + xy[None, :, 1, None]
    rc = grid.world_to_cell(np.stack([wx, wy], axis=-1))
    rows = np.clip(rc[..., 0], 0, grid.height - 1)
    cols = np.clip(rc[..., 1], 0, grid.width - 1)
    # a point off the map is as far from everything as a point can count
    d = np.where(grid.in_bounds(rc), grid.distance_field()[rows, cols], cap)
    return np.minimum(d, cap).mean(axis=-1)


def _window(half: float, step: float) -> np.ndarray:
    n = max(0, int(math.floor(half / step + 1e-9)))
    return np.arange(-n, n + 1) * step


def register_scan(
    grid: OccupancyGrid,
    points: np.ndarray,
    estimate: Pose2,
    position_std: float,
    heading_std: float,
    params: MatchParams = MatchParams(),
) -> Match:
    """The pose near ``estimate`` at which the end points ``points`` (K, 2, base frame) best fit ``grid``'s
    obstacles (see the module's docstring); the estimate itself when the fit is not clearly better or there
    are fewer than ``min_points`` points."""
    p = params
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) > p.max_points:
        pts = pts[np.linspace(0, len(pts) - 1, p.max_points).round().astype(np.intp)]
    here = np.array([[estimate.x, estimate.y]])
    # no end point (a blackout): no evidence, as poor a fit as can be
    before = float(_fits(grid, pts, here, np.array([estimate.theta]), p.cap)[0, 0]) if len(pts) else p.cap
    if len(pts) < p.min_points:
        return Match(estimate, estimate, estimate, False, before, before, len(pts))
    reach = min(max(p.reach_factor * max(position_std, 0.0), p.reach_min), p.reach_max)
    turn = min(max(p.turn_factor * max(heading_std, 0.0), p.turn_min), p.turn_max)
    best_xy, best_theta, best_fit = here[0], estimate.theta, before
    for step, tstep, centre_xy, centre_theta, half, thalf in (
        (p.coarse_step, p.coarse_turn, here[0], estimate.theta, reach, turn),
        (p.fine_step, p.fine_turn, None, None, p.coarse_step, p.coarse_turn),
    ):
        cxy = best_xy if centre_xy is None else centre_xy
        cth = best_theta if centre_theta is None else centre_theta
        offsets = _window(half, step)
        ox, oy = np.meshgrid(offsets, offsets, indexing="ij")
        xy = cxy + np.stack([ox.ravel(), oy.ravel()], axis=-1)
        thetas = cth + _window(thalf, tstep)
        fits = _fits(grid, pts, xy, thetas, p.cap)
        t_i, p_i = np.unravel_index(int(np.argmin(fits)), fits.shape)
        if fits[t_i, p_i] < best_fit:
            best_xy, best_theta, best_fit = xy[p_i], float(thetas[t_i]), float(fits[t_i, p_i])
    best = Pose2(float(best_xy[0]), float(best_xy[1]), float(wrap_angle(best_theta)))
    accepted = best_fit <= (1.0 - p.min_gain) * before
    return Match(best if accepted else estimate, estimate, best, accepted, before, best_fit, len(pts))
