"""A second real localizer: an extended Kalman filter over (x, y, theta) on filterpy's ExtendedKalmanFilter.

One control step, Probabilistic Robotics' EKF localization with the odometry motion model and a pose
measurement. The state is (x, y, theta, bx, by): the pose and the map's bias, the offset (m) at which the
grid puts a match (see :func:`map_quantization`). The bias is a first-order Gauss-Markov process over the
distance driven (correlation length map_bias_length, variance res^2 / 12 per axis); without it the
filter takes the matches of one stretch of wall, which share the same offset, as independent: on the
test route its claimed std across the direction of travel fell to 5 mm with the error at 25 mm (mean
NEES 11-15 instead of 3.6-3.9 with it).

1. predict -- every odometry message: the increment since the last one, decomposed into rot1, trans, rot2
   (:func:`~gridnav_bullet.localization.motion.odometry_delta`), moves the mean; the covariance grows by
   G P G^T + V M V^T, G and V the Jacobians of the motion with respect to the state and to (rot1, trans,
   rot2), M the motion model's noise variances of that increment (alpha1..alpha4, the particle filter's
   model: noise proportional to the motion; no motion, no growth).
2. measure -- a scan that passes the update gate is registered on the map by the correlative scan matcher
   (:func:`~gridnav_bullet.localization.scan_match.search_scan`) in a window set by the filter's own std.
   The measurement is the pose and its covariance from the score surface (Olson's correlative scan
   matching): each searched pose gets the likelihood exp(-K * fit / surface_scale), K end points at mean
   capped distance fit, and the measurement is the likelihood-weighted mean and covariance of the poses
   of the fine pass, plus the search grid's quantization variance (step^2 / 12); it measures the pose
   plus the map's bias (z = pose + (bx, by)). A direction in which the spread
   reaches the edge of the window (std above flat_share of its half-width: the surface is flat there, a
   corridor seen along its axis) is measured on the coarse pass instead, and when it is flat there too it
   is left out of the measurement (the update is made in the remaining directions only).
3. gate -- the measurement is rejected when the scan fits badly at the matched pose (median end-point
   distance above lost_distance) or when its innovation's squared Mahalanobis distance exceeds the
   chi-square quantile ``gate_probability`` (dof = the measured directions). A rejected scan changes
   nothing: the filter goes on with odometry alone, its covariance growing with the motion.
4. lost -- after lost_after consecutive rejected scans the filter reports itself lost. While lost, each
   scan is matched over the widest window (reach_max, turn_max) around the estimate without the
   Mahalanobis gate; the first match that fits well re-initializes the filter at the match with the
   match's covariance (a kidnap within that window is recovered; a farther one stays lost: an EKF has
   one hypothesis and this one does no global search).
5. update gate -- as the particle filter's: a scan updates only once the odometry has moved update_min_d
   or turned update_min_a since the last update, within settle_updates updates of reset, while lost, or
   when the scan does not fit the current estimate (its median end-point distance there exceeds
   lost_distance, on at most max_points end points). Repeated matches of a standing robot are not independent measurements: taking them all
   would shrink the covariance below the error.

No randomness: the same odometry and scans give bit-identical estimates. Units SI, frame ``map``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.stats import chi2

from ..geometry import Pose2, wrap_angle
from ..grid import OccupancyGrid
from ..interfaces import ComponentContext, Estimate, Odometry, Scan
from ..params import parse_params, require
from .motion import OdometryDelta, OdometryNoise, motion_variances, odometry_delta
from .scan_match import MatchParams, SearchPass, point_distances, search_scan, subsample_points


@dataclass(frozen=True)
class KalmanParams:
    """Parameters of the EKF localizer (SI units).

    init_std: std of the initial belief around the start (m, m, rad). motion: alpha1..alpha4 of the
    odometry motion model. match: the correlative scan matcher's window and grids (its min_gain is not
    used: every match is a measurement; fewer points and a coarser fine pass than the map update's
    matcher: a seventh of its cost per match). map_bias_length (m): the distance driven over which the map's bias
    decorrelates (by 1/e). surface_scale (m): the end-point distance scale of the pose
    likelihood exp(-K * fit / surface_scale) over the search grid (smaller = sharper = a smaller
    measurement covariance). flat_share: a direction whose likelihood-weighted std exceeds this share of
    the search window's half-width is flat (a uniform spread has 0.577). gate_probability: the chi-square
    quantile of the innovation gate. lost_distance (m): a matched pose whose median end-point distance
    exceeds this is a bad fit (rejected; also opens the update gate). lost_after: consecutive rejected
    scans before the filter reports itself lost. update_min_d (m), update_min_a (rad), settle_updates:
    the update gate (either distance 0 = every scan).
    """

    init_std: tuple[float, float, float] = (0.1, 0.1, 0.05)
    motion: OdometryNoise = OdometryNoise()
    match: MatchParams = MatchParams(max_points=60, fine_step=0.02, fine_turn=0.01)
    map_bias_length: float = 2.0
    surface_scale: float = 0.05
    flat_share: float = 0.45
    gate_probability: float = 0.999
    lost_distance: float = 0.15
    lost_after: int = 5
    update_min_d: float = 0.1
    update_min_a: float = 0.1
    settle_updates: int = 5

    def __post_init__(self) -> None:
        require(all(s > 0 for s in self.init_std), "init_std", "must be > 0")
        require(self.surface_scale > 0, "surface_scale", "must be > 0")
        require(self.map_bias_length > 0, "map_bias_length", "must be > 0")
        require(0 < self.flat_share < 1, "flat_share", "must be within (0, 1)")
        require(0 < self.gate_probability < 1, "gate_probability", "must be within (0, 1)")
        require(self.lost_distance > 0, "lost_distance", "must be > 0")
        require(self.lost_after >= 1, "lost_after", "must be >= 1")
        require(self.update_min_d >= 0, "update_min_d", "must be >= 0 (0 = every scan)")
        require(self.update_min_a >= 0, "update_min_a", "must be >= 0 (0 = every scan)")
        require(self.settle_updates >= 0, "settle_updates", "must be >= 0")


@dataclass(frozen=True, eq=False)
class PoseMeasurement:
    """A scan match as a measurement: ``z`` (3,) the matched pose [x, y, theta], ``covariance`` (3, 3) its
    covariance from the score surface, ``basis`` (3, D) the measured directions (columns, orthonormal; D =
    3 unless a direction was flat), ``median_distance`` (m) the median end-point distance at z."""

    z: np.ndarray
    covariance: np.ndarray
    basis: np.ndarray
    median_distance: float


@dataclass(frozen=True)
class KalmanHealth:
    """What the filter says about itself (for the runner's events and the docs' tables).

    lost: see the module docstring. updates: scans that updated the filter; skipped: scans the update gate
    let pass; rejected: matches rejected (bad fit or gate); rejected_in_row: the current run of rejected
    scans; flat: matches that left out at least one flat direction; blind: scans with too few end points to
    match; recovered: re-initializations after being lost; last_mahalanobis: the last match's squared
    Mahalanobis distance (nan before any); last_median_distance (m): the last match's median end-point
    distance; settled: updates since reset or since the last recovery."""

    lost: bool = False
    updates: int = 0
    skipped: int = 0
    rejected: int = 0
    rejected_in_row: int = 0
    flat: int = 0
    blind: int = 0
    recovered: int = 0
    last_mahalanobis: float = math.nan
    last_median_distance: float = math.nan
    settled: int = 0


class _OdometryEKF(ExtendedKalmanFilter):
    """filterpy's EKF with the odometry motion model as its state propagation: u = (rot1, trans, rot2,
    phi), phi the bias's decay factor over the increment."""

    def predict_x(self, u: Any = 0) -> None:
        rot1, trans, rot2, phi = u
        heading = self.x[2, 0] + rot1
        self.x = np.array(
            [
                [self.x[0, 0] + trans * math.cos(heading)],
                [self.x[1, 0] + trans * math.sin(heading)],
                [float(wrap_angle(heading + rot2))],
                [phi * self.x[3, 0]],
                [phi * self.x[4, 0]],
            ]
        )


#: the measurement's dependence on the state: z = (x + bx, y + by, theta)
_H = np.array([[1.0, 0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0, 0.0]])


def motion_jacobians(theta: float, delta: OdometryDelta) -> tuple[np.ndarray, np.ndarray]:
    """G (3, 3): d(next state)/d(state); V (3, 3): d(next state)/d(rot1, trans, rot2), at heading theta."""
    heading = theta + delta.rot1
    c, s = math.cos(heading), math.sin(heading)
    t = delta.trans
    g = np.array([[1.0, 0.0, -t * s], [0.0, 1.0, t * c], [0.0, 0.0, 1.0]])
    v = np.array([[-t * s, c, 0.0], [t * c, s, 0.0], [1.0, 0.0, 1.0]])
    return g, v


def surface_spread(search_pass: SearchPass, points: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The likelihood-weighted mean [x, y, theta] and covariance of the pass's poses, each
    weighted by exp(-points * (fit - best fit) / scale), with the grid's quantization variance
    (step^2 / 12, turn^2 / 12) added. Returned as (mean (3,), covariance (3, 3))."""
    sp = search_pass
    centre_theta = float(sp.thetas[len(sp.thetas) // 2])  # the window is symmetric about its centre
    w = np.exp(-(points / scale) * (sp.fits - sp.fits.min()))  # (T, P)
    w /= w.sum()
    wt, wp = w.sum(axis=1), w.sum(axis=0)  # marginals over headings (T,) and positions (P,)
    dth = sp.thetas - centre_theta  # the window's headings are not wrapped: offsets stay small
    mean = np.array([wp @ sp.xy[:, 0], wp @ sp.xy[:, 1], centre_theta + wt @ dth])
    dx, dy = sp.xy[:, 0] - mean[0], sp.xy[:, 1] - mean[1]
    dt = dth - (mean[2] - centre_theta)
    cxx, cyy, cxy = wp @ (dx * dx), wp @ (dy * dy), wp @ (dx * dy)
    cxt, cyt = dt @ w @ dx, dt @ w @ dy
    ctt = wt @ (dt * dt)
    cov = np.array([[cxx, cxy, cxt], [cxy, cyy, cyt], [cxt, cyt, ctt]])
    cov += np.diag([sp.step**2 / 12.0, sp.step**2 / 12.0, sp.turn**2 / 12.0])
    return mean, cov


def flat_directions(cov: np.ndarray, search_pass: SearchPass, share: float) -> tuple[np.ndarray, np.ndarray]:
    """Split the covariance's directions into measured and flat ones: the eigenvectors of the position
    block whose std exceeds ``share`` of the window's half-width (reach), and the heading when its std
    exceeds ``share`` of the half-span. Returns (measured (3, D), flat (3, 3 - D)) orthonormal columns."""
    values, vectors = np.linalg.eigh(cov[:2, :2])
    keep, drop = [], []
    for k in range(2):
        column = np.array([vectors[0, k], vectors[1, k], 0.0])
        (drop if math.sqrt(max(values[k], 0.0)) > share * search_pass.reach else keep).append(column)
    heading = np.array([0.0, 0.0, 1.0])
    (drop if math.sqrt(max(cov[2, 2], 0.0)) > share * search_pass.span else keep).append(heading)
    as_matrix = lambda cols: np.array(cols).T.reshape(3, len(cols))  # noqa: E731
    return as_matrix(keep), as_matrix(drop)


def map_quantization(grid: OccupancyGrid) -> float:
    """The variance (m^2) per axis of the map's bias: res^2 / 12 + res^2 / 16. An end point counts as on
    a wall anywhere in the wall's boundary cell, so the best fits form a flat floor one cell wide, and
    where in it a match lands depends on which walls the scan sees (uniform over a cell: res^2 / 12); and
    the cell lookup (floor) counts a point on a cell's lower edge as inside it and one on its upper edge as
    outside, which shifts matches by about a quarter cell (res / 4, squared: res^2 / 16) towards -x and
    -y. Measured on the test room from 123 poses along its route: the matcher's error was 0.018 and
    0.020 m RMS (mean -0.011 and -0.008 m) in x and y; this variance is 0.019 m squared at 5 cm."""
    return grid.resolution**2 * (1.0 / 12.0 + 1.0 / 16.0)


class KalmanLocalizer:
    """EKF localization on wheel odometry and scan-to-map registration (see the module docstring).
    Implements interfaces.Localizer and interfaces.MapAware. Draws no random numbers."""

    def __init__(self, params: KalmanParams) -> None:
        self.params = params
        self._ekf = _OdometryEKF(dim_x=5, dim_z=3)
        self._grid: OccupancyGrid | None = None
        self._odom: Pose2 | None = None  # the latest odometry
        self._odom_at_update: Pose2 | None = None  # the odometry at the last update
        self._stamp = 0.0
        self._health = KalmanHealth()
        self._gate = {d: float(chi2.ppf(params.gate_probability, d)) for d in (1, 2, 3)}

    # --- Localizer -----------------------------------------------------------------------------------
    def reset(self, initial: Pose2, grid: OccupancyGrid, stamp: float = 0.0) -> None:
        """Start at ``initial`` (map frame) with covariance diag(init_std^2), ``grid`` as the map."""
        self._grid = grid
        self._start(initial.as_array(), np.diag(np.square(np.asarray(self.params.init_std, dtype=float))))
        self._odom = None
        self._odom_at_update = None
        self._stamp = stamp
        self._health = KalmanHealth()

    def update_map(self, grid: OccupancyGrid) -> None:
        """interfaces.MapAware: match later scans against ``grid`` (new obstacles marked), belief unchanged."""
        self._require_reset()
        self._grid = grid

    def predict(self, odom: Odometry) -> None:
        """Move the mean by the odometry increment since the last call; grow the covariance by the motion
        model's noise of that increment (none when the odometry did not move)."""
        self._require_reset()
        self._stamp = odom.stamp
        if self._odom is None:
            self._odom = self._odom_at_update = odom.pose
            return
        if odom.pose == self._odom:
            return
        delta = odometry_delta(self._odom, odom.pose)
        self._odom = odom.pose
        if delta.is_zero:
            return
        assert self._grid is not None
        g, v = motion_jacobians(float(self._ekf.x[2, 0]), delta)
        phi = math.exp(-delta.trans / self.params.map_bias_length)
        f, q = np.eye(5), np.zeros((5, 5))
        f[:3, :3], f[3, 3], f[4, 4] = g, phi, phi
        q[:3, :3] = (v * motion_variances(delta, self.params.motion)) @ v.T  # V diag(M) V^T
        q[3, 3] = q[4, 4] = map_quantization(self._grid) * (1.0 - phi * phi)  # keeps the bias stationary
        self._ekf.F, self._ekf.Q = f, q
        self._ekf.predict(u=(delta.rot1, delta.trans, delta.rot2, phi))

    def correct(self, scan: Scan) -> None:
        """Register the scan on the map and fuse the match (steps 2-5 of the module docstring)."""
        self._require_reset()
        self._stamp = scan.stamp
        points = scan.points_in_base()
        h = self._health
        if len(points) < self.params.match.min_points:
            self._health = replace(h, blind=h.blind + 1)  # no evidence: nothing to compare with the map
            return
        if not h.lost and not self._gate_open(points):
            self._health = replace(h, skipped=h.skipped + 1)
            return
        measurement = self._measure(points, widest=h.lost)
        if measurement is None:
            self._reject(math.nan, math.nan)
            return
        if h.lost:
            if measurement.median_distance > self.params.lost_distance:
                self._reject(math.nan, measurement.median_distance)
            else:
                self._reinitialize(measurement)
            return
        d2 = self._mahalanobis(measurement)
        dof = measurement.basis.shape[1]
        if measurement.median_distance > self.params.lost_distance or d2 > self._gate[dof]:
            self._reject(d2, measurement.median_distance)
            return
        self._update(measurement)
        self._health = replace(
            self._health,
            updates=self._health.updates + 1,
            rejected_in_row=0,
            flat=self._health.flat + (dof < 3),
            last_mahalanobis=d2,
            last_median_distance=measurement.median_distance,
            settled=self._health.settled + 1,
        )

    def estimate(self) -> Estimate:
        """The filter's mean and covariance, ``lost`` as in :meth:`health`."""
        self._require_reset()
        x = self._ekf.x[:3, 0]
        cov = 0.5 * (self._ekf.P[:3, :3] + self._ekf.P[:3, :3].T)
        return Estimate(self._stamp, Pose2(float(x[0]), float(x[1]), float(x[2])), cov, self._health.lost)

    def health(self) -> dict[str, Any]:
        """The counters of :class:`KalmanHealth` as a dict."""
        return dict(self._health.__dict__)

    # --- steps ---------------------------------------------------------------------------------------
    def _gate_open(self, points: np.ndarray) -> bool:
        """Whether this scan updates the filter: the odometry moved update_min_d or turned update_min_a
        since the last update (either 0: always), fewer than settle_updates updates since reset or the
        last recovery, or the scan does not fit the current estimate (median end-point distance above
        lost_distance)."""
        p, h = self.params, self._health
        if h.settled < p.settle_updates or self._odom is None or self._odom_at_update is None:
            return True
        dx, dy = self._odom.x - self._odom_at_update.x, self._odom.y - self._odom_at_update.y
        turned = abs(float(wrap_angle(self._odom.theta - self._odom_at_update.theta)))
        if math.hypot(dx, dy) >= p.update_min_d or turned >= p.update_min_a:
            return True
        assert self._grid is not None
        here = self.estimate().pose
        used = subsample_points(points, p.match.max_points)
        return float(np.median(point_distances(self._grid, used, here, p.match.cap))) > p.lost_distance

    def _measure(self, points: np.ndarray, *, widest: bool) -> PoseMeasurement | None:
        """The scan match around the estimate as a :class:`PoseMeasurement`; None when every direction
        is flat. ``widest``: search the matcher's widest window (reach_max, turn_max)."""
        assert self._grid is not None
        p, m = self.params, self.params.match
        e = self.estimate()
        pos_std = math.inf if widest else e.position_std
        head_std = math.inf if widest else e.heading_std
        found = search_scan(self._grid, points, e.pose, pos_std, head_std, m)
        if found.coarse is None or found.fine is None:
            return None  # fewer than min_points end points after max_points' subsampling
        k = len(found.points)
        mean, cov = surface_spread(found.fine, k, p.surface_scale)
        measured, flat = flat_directions(cov, found.fine, p.flat_share)
        if flat.shape[1]:
            mean, cov = surface_spread(found.coarse, k, p.surface_scale)
            measured, flat = flat_directions(cov, found.coarse, p.flat_share)
        if measured.shape[1] == 0:
            return None
        z = np.array([mean[0], mean[1], float(wrap_angle(mean[2]))])
        median = float(np.median(point_distances(self._grid, found.points, Pose2(*z), m.cap)))
        return PoseMeasurement(z, cov, measured, median)

    def _mahalanobis(self, m: PoseMeasurement) -> float:
        """The squared Mahalanobis distance of the measured directions' innovation."""
        nu = self._state_innovation(m.z)
        b = m.basis
        s = b.T @ (_H @ self._ekf.P @ _H.T + m.covariance) @ b
        y = b.T @ nu
        return float(y @ np.linalg.solve(s, y))

    def _state_innovation(self, z: np.ndarray) -> np.ndarray:
        """(3,) z - H x, the heading difference wrapped."""
        nu = z - _H @ self._ekf.x[:, 0]
        nu[2] = float(wrap_angle(nu[2]))
        return nu

    def _update(self, m: PoseMeasurement) -> None:
        """filterpy's EKF update with the measurement projected on the measured directions: z' = B^T z,
        H' = B^T H, R = B^T C B; the heading's wrap handled by measuring B^T (H x + wrapped innovation)."""
        b = m.basis
        h = b.T @ _H
        z = b.T @ (_H @ self._ekf.x[:, 0] + self._state_innovation(m.z))
        self._ekf.update(
            z.reshape(-1, 1),
            HJacobian=lambda _x: h,
            Hx=lambda state: h @ state,
            R=b.T @ m.covariance @ b,
        )
        self._ekf.x[2, 0] = float(wrap_angle(self._ekf.x[2, 0]))
        self._odom_at_update = self._odom

    def _reinitialize(self, m: PoseMeasurement) -> None:
        """Restart at the match with the match's covariance (flat directions keep their window-wide
        spread): the recovery after being lost."""
        self._start(m.z, m.covariance)
        self._odom_at_update = self._odom
        h = self._health
        self._health = replace(
            h,
            lost=False,
            updates=h.updates + 1,
            rejected_in_row=0,
            recovered=h.recovered + 1,
            last_median_distance=m.median_distance,
            settled=0,
        )

    def _start(self, pose: np.ndarray, covariance: np.ndarray) -> None:
        """State (pose, zero bias), covariance blockdiag(covariance, the map bias's variance)."""
        assert self._grid is not None
        self._ekf.x = np.concatenate([np.asarray(pose, dtype=float), [0.0, 0.0]]).reshape(5, 1)
        p = np.zeros((5, 5))
        p[:3, :3] = covariance
        p[3, 3] = p[4, 4] = map_quantization(self._grid)
        self._ekf.P = p

    def _reject(self, d2: float, median: float) -> None:
        h = self._health
        in_row = h.rejected_in_row + 1
        self._health = replace(
            h,
            rejected=h.rejected + 1,
            rejected_in_row=in_row,
            lost=h.lost or in_row >= self.params.lost_after,
            last_mahalanobis=d2,
            last_median_distance=median,
        )

    def _require_reset(self) -> None:
        if self._grid is None:
            raise RuntimeError("KalmanLocalizer: call reset(initial, grid) first")


def make_ekf(params: Mapping[str, Any], ctx: ComponentContext) -> KalmanLocalizer:
    """Registry factory for localizer ``ekf`` (draws nothing from ctx.rng)."""
    return KalmanLocalizer(parse_params(KalmanParams, params))
