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
from dataclasses import dataclass, replace

import numpy as np

from ..geometry import Pose2, wrap_angle
from ..grid import OccupancyGrid
from ..params import require


@dataclass(frozen=True)
class MatchParams:
    """reach_factor, reach_min, reach_max: the position window is +-clip(reach_factor * position std,
    reach_min, reach_max) m around the estimate; turn_factor, turn_min, turn_max: the same for the heading
    (rad, from the heading std). coarse_step (m) / coarse_turn (rad): the first pass's grid; fine_step /
    fine_turn: the second pass's, over one coarse cell around the first pass's best. cap (m): an end point
    counts at most this far from the map. max_points: end points used (evenly spread over the scan).
    min_gain: the match replaces the estimate only when it lowers the mean distance by at least this share
    of it (0.3 = 30 % lower). min_points: and only with at least this many end points."""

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
    # grid.world_to_cell and grid.in_bounds, written out on the two index arrays (the same arithmetic,
    # without stacking (T, P, K, 2) arrays)
    col = np.floor((wx - grid.origin[0]) / grid.resolution).astype(np.int64)
    row = np.floor((wy - grid.origin[1]) / grid.resolution).astype(np.int64)
    inside = (row >= 0) & (row < grid.height) & (col >= 0) & (col < grid.width)
    np.clip(row, 0, grid.height - 1, out=row)
    np.clip(col, 0, grid.width - 1, out=col)
    # a point off the map is as far from everything as a point can count
    d = np.where(inside, grid.distance_field()[row, col], cap)
    return np.minimum(d, cap, out=d).mean(axis=-1)


def _window(half: float, step: float) -> np.ndarray:
    n = max(0, int(math.floor(half / step + 1e-9)))
    return np.arange(-n, n + 1) * step


@dataclass(frozen=True, eq=False)
class SearchPass:
    """One pass of the correlative search: the poses it scored, as every heading ``thetas`` (T,) at every
    position ``xy`` (P, 2) (map frame, m and rad), and ``fits`` (T, P): the mean capped end-point distance
    (m) at each; ``step`` (m) and ``turn`` (rad): the grid's spacing; ``reach`` (m) and ``span`` (rad): the
    half-widths of its window."""

    xy: np.ndarray
    thetas: np.ndarray
    fits: np.ndarray
    step: float
    turn: float
    reach: float
    span: float


@dataclass(frozen=True, eq=False)
class ScanSearch:
    """What :func:`search_scan` found: the best pose, the fit at the estimate and at the best pose (mean
    capped end-point distance, m), the end points used (K, 2, base frame) and the coarse and fine passes
    (None when there were fewer than ``min_points`` points and nothing was searched)."""

    best: Pose2
    fit_before: float
    fit_after: float
    points: np.ndarray
    coarse: SearchPass | None
    fine: SearchPass | None


def subsample_points(points: np.ndarray, max_points: int) -> np.ndarray:
    """(min(K, max_points), 2) float64: ``max_points`` of the (K, 2) points, evenly spread over them."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) > max_points:
        pts = pts[np.linspace(0, len(pts) - 1, max_points).round().astype(np.intp)]
    return pts


def search_scan(
    grid: OccupancyGrid,
    points: np.ndarray,
    estimate: Pose2,
    position_std: float,
    heading_std: float,
    params: MatchParams = MatchParams(),
) -> ScanSearch:
    """The correlative search of :func:`register_scan` with its score surfaces: a coarse pass over the
    window set by the stds, then a fine one over one coarse cell around the coarse pass's best. The best
    pose is the estimate unless a pass found a lower fit."""
    p = params
    pts = subsample_points(points, p.max_points)
    here = np.array([[estimate.x, estimate.y]])
    # no end point (a blackout): no evidence, as poor a fit as can be
    before = float(_fits(grid, pts, here, np.array([estimate.theta]), p.cap)[0, 0]) if len(pts) else p.cap
    if len(pts) < p.min_points:
        return ScanSearch(estimate, before, before, pts, None, None)
    reach = min(max(p.reach_factor * max(position_std, 0.0), p.reach_min), p.reach_max)
    turn = min(max(p.turn_factor * max(heading_std, 0.0), p.turn_min), p.turn_max)
    best_xy, best_theta, best_fit = here[0], estimate.theta, before
    passes = []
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
        passes.append(SearchPass(xy, thetas, fits, step, tstep, half, thalf))
        t_i, p_i = np.unravel_index(int(np.argmin(fits)), fits.shape)
        if fits[t_i, p_i] < best_fit:
            best_xy, best_theta, best_fit = xy[p_i], float(thetas[t_i]), float(fits[t_i, p_i])
    best = Pose2(float(best_xy[0]), float(best_xy[1]), float(wrap_angle(best_theta)))
    return ScanSearch(best, before, best_fit, pts, passes[0], passes[1])


def point_distances(grid: OccupancyGrid, points: np.ndarray, pose: Pose2, cap: float) -> np.ndarray:
    """(K,) the capped distance (m) of each base-frame end point (K, 2) seen from ``pose`` to the map."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    wx = pose.x + c * pts[:, 0] - s * pts[:, 1]
    wy = pose.y + s * pts[:, 0] + c * pts[:, 1]
    rc = grid.world_to_cell(np.stack([wx, wy], axis=-1))
    rows = np.clip(rc[..., 0], 0, grid.height - 1)
    cols = np.clip(rc[..., 1], 0, grid.width - 1)
    d = np.where(grid.in_bounds(rc), grid.distance_field()[rows, cols], cap)
    return np.minimum(d, cap)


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
    found = search_scan(grid, points, estimate, position_std, heading_std, params)
    n = len(found.points)
    if found.coarse is None:
        return Match(estimate, estimate, estimate, False, found.fit_before, found.fit_before, n)
    accepted = found.fit_after <= (1.0 - params.min_gain) * found.fit_before
    pose = found.best if accepted else estimate
    return Match(pose, estimate, found.best, accepted, found.fit_before, found.fit_after, n)


# ----------------------------------------------------------------------------------------------------------
# The wide match: re-localizing a lost or diverged localizer
# ----------------------------------------------------------------------------------------------------------

#: the wide search of :func:`wide_match`: +-1.5 m and +-0.6 rad at 0.1 m / 0.04 rad, then one coarse cell
#: at 0.02 m / 0.01 rad (about 30 000 poses of 60 end points, then 1 000)
WIDE_SEARCH = MatchParams(
    reach_factor=0.0,
    reach_min=1.5,
    reach_max=1.5,
    turn_factor=0.0,
    turn_min=0.6,
    turn_max=0.6,
    coarse_step=0.1,
    coarse_turn=0.04,
    fine_step=0.02,
    fine_turn=0.01,
    max_points=60,
)


@dataclass(frozen=True)
class WideMatchParams:
    """When :func:`wide_match` calls a wide match good. max_fit (m): the mean capped end-point distance at
    the best pose at most this; min_on_map: at least this share of the end points within on_map (m) of a
    mapped obstacle; max_ratio: the best fit at most this share of the fit at the pose the localizer
    claims (its estimate clearly worse); unique_ratio: and its score at most this share of the best score
    at least apart (m) from it (the scan does not fit another place about as well: a row of desks);
    candidates: how many coarse places (besides the pose searched around and the best place near it) get
    a fine pass; min_clearance (m): a place with less clearance on the map is no candidate (the robot
    stands in free space); prior_scale (m): the places are ranked by fit x (1 + d / prior_scale), d their
    distance from the pose searched around (the odometry track drifts slowly: a place 1.5 m from it must
    fit twice as well), and the uniqueness test compares those scores; search: the correlative search's
    window and steps."""

    max_fit: float = 0.14
    min_on_map: float = 0.5
    on_map: float = 0.1
    max_ratio: float = 0.75
    unique_ratio: float = 0.8
    apart: float = 0.5
    candidates: int = 4
    min_clearance: float = 0.1
    prior_scale: float = 1.5
    search: MatchParams = WIDE_SEARCH

    def __post_init__(self) -> None:
        require(self.max_fit > 0, "max_fit", "must be > 0 (m)")
        require(0.0 <= self.min_on_map <= 1.0, "min_on_map", "must be in [0, 1]")
        require(self.on_map > 0, "on_map", "must be > 0 (m)")
        require(self.max_ratio > 0, "max_ratio", "must be > 0")
        require(self.unique_ratio > 0, "unique_ratio", "must be > 0")
        require(self.apart >= 0, "apart", "must be >= 0 (m)")
        require(self.candidates >= 1, "candidates", "must be >= 1")
        require(self.min_clearance >= 0, "min_clearance", "must be >= 0 (m)")
        require(self.prior_scale > 0, "prior_scale", "must be > 0 (m)")


@dataclass(frozen=True)
class WideMatch:
    """The result of :func:`wide_match`: the best pose around ``around``, its fit (mean capped end-point
    distance, m) and share of end points on the map, the fit at the localizer's ``claimed`` pose, the best
    score at least ``apart`` from the best pose (``runner_up``, see :func:`wide_match`), and
    whether the match is good enough to reset the localizer at ``best``."""

    around: Pose2
    claimed: Pose2
    best: Pose2
    fit: float
    on_map: float
    claimed_fit: float
    runner_up: float
    good: bool


def wide_match(
    grid: OccupancyGrid,
    points: np.ndarray,
    around: Pose2,
    claimed: Pose2,
    params: WideMatchParams = WideMatchParams(),
) -> WideMatch:
    """A wide correlative match of the end points ``points`` (K, 2, base frame) on ``grid`` around the pose
    ``around`` (e.g. an odometry track), judged against the localizer's ``claimed`` pose: the coarse pass of
    the module's search (:data:`WIDE_SEARCH`) over the places with ``min_clearance`` on the map, a fine pass
    around ``around`` itself, around the best coarse place near it and around each of the ``candidates``
    best coarse places at least ``apart`` from each other; the candidate of the lowest score (fit x (1 + d /
    prior_scale), d from ``around``) wins, then :class:`WideMatchParams`'s tests (``runner_up``: the lowest
    score of the candidates at least ``apart`` from the winner, else the lowest coarse fit that far)."""
    p = params
    found = search_scan(grid, points, around, 0.0, 0.0, p.search)
    cap = p.search.cap
    if found.coarse is None:
        return WideMatch(around, claimed, around, found.fit_before, 0.0, cap, cap, False)
    coarse = _free_only(grid, found.coarse, p.min_clearance)
    places = _candidates(coarse, around, p)
    refined = [r for r in (_fine_pass(grid, found.points, q, p) for q in places) if math.isfinite(r[1])]
    if not refined:
        return WideMatch(around, claimed, around, cap, 0.0, cap, cap, False)

    def score(pose: Pose2, fit: float) -> float:
        return fit * (1.0 + pose.distance_to(around) / p.prior_scale)

    best, fit = min(refined, key=lambda r: score(*r))
    others = [score(*r) for r in refined if r[0].distance_to(best) >= p.apart]
    runner_up = min(others) if others else _runner_up(coarse, best, p.apart, cap)
    on_map = float(np.mean(point_distances(grid, found.points, best, cap) <= p.on_map))
    claimed_fit = float(point_distances(grid, found.points, claimed, cap).mean())
    good = (
        fit <= p.max_fit
        and on_map >= p.min_on_map
        and fit <= p.max_ratio * claimed_fit
        and score(best, fit) <= p.unique_ratio * runner_up
    )
    return WideMatch(around, claimed, best, fit, on_map, claimed_fit, runner_up, good)


def _free_only(grid: OccupancyGrid, coarse: SearchPass, min_clearance: float) -> SearchPass:
    """The coarse pass with the places that have less than ``min_clearance`` (m) on the map scored inf: a
    robot is not inside a wall, nor in the unknown beyond the map's walls (where every end point lands on
    an occupied cell and fits perfectly)."""
    blocked = grid.clearance_at(coarse.xy) < min_clearance
    if not blocked.any():
        return coarse
    fits = np.where(blocked[None, :], np.inf, coarse.fits)
    return replace(coarse, fits=fits)


def _candidates(coarse: SearchPass, around: Pose2, p: WideMatchParams) -> list[Pose2]:
    """``around``, the coarse place of lowest fit within ``p.apart`` of it, and the ``p.candidates`` coarse
    places of lowest fit (each at its best heading), every two of those at least ``p.apart`` apart: a
    narrow true optimum the coarse grid straddles is refined too."""
    per_place = coarse.fits.min(axis=0)  # (P,)
    heading = coarse.thetas[coarse.fits.argmin(axis=0)]
    order = np.argsort(per_place, kind="stable")
    order = order[np.isfinite(per_place[order])]
    chosen = [around]
    near = order[np.hypot(coarse.xy[order, 0] - around.x, coarse.xy[order, 1] - around.y) < p.apart]
    if len(near):
        i = near[0]
        chosen.append(Pose2(float(coarse.xy[i, 0]), float(coarse.xy[i, 1]), float(heading[i])))
    spread: list[Pose2] = []
    for i in order:
        if len(spread) >= p.candidates:
            break
        x, y = coarse.xy[i]
        if all(math.hypot(x - c.x, y - c.y) >= p.apart for c in spread):
            spread.append(Pose2(float(x), float(y), float(heading[i])))
    return chosen + spread


def _fine_pass(
    grid: OccupancyGrid, pts: np.ndarray, centre: Pose2, p: WideMatchParams
) -> tuple[Pose2, float]:
    """The best pose and fit on the fine grid over one coarse cell around ``centre``, over the places with
    ``p.min_clearance`` (inf when there is none)."""
    s = p.search
    offsets = _window(s.coarse_step, s.fine_step)
    ox, oy = np.meshgrid(offsets, offsets, indexing="ij")
    xy = np.array([centre.x, centre.y]) + np.stack([ox.ravel(), oy.ravel()], axis=-1)
    thetas = centre.theta + _window(s.coarse_turn, s.fine_turn)
    fits = _fits(grid, pts, xy, thetas, s.cap)
    fits[:, grid.clearance_at(xy) < p.min_clearance] = np.inf
    t_i, p_i = np.unravel_index(int(np.argmin(fits)), fits.shape)
    pose = Pose2(float(xy[p_i, 0]), float(xy[p_i, 1]), float(wrap_angle(thetas[t_i])))
    return pose, float(fits[t_i, p_i])


def _runner_up(coarse: SearchPass, best: Pose2, apart: float, cap: float) -> float:
    """The lowest coarse fit at positions at least ``apart`` (m) from ``best`` (any heading): the runner-up
    when no other candidate is that far."""
    far = np.hypot(coarse.xy[:, 0] - best.x, coarse.xy[:, 1] - best.y) >= apart
    return float(coarse.fits[:, far].min()) if far.any() else cap
