"""Baseline localizers: ``truth`` (the simulator's pose), ``odometry`` (dead reckoning) and ``noisy``
(truth plus a configurable error model). They let the loop run with a known, controllable error before a
real filter is involved, and give the sweeps their x axis ("localization error of x metres").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry import Pose2, wrap_angle
from ..grid import OccupancyGrid
from ..interfaces import ComponentContext, Estimate, Odometry, Scan
from ..registry import parse_params, require


class TruthLocalizer:
    """Reports the true pose. Its covariance is a small constant so consumers that widen tolerances by the
    estimate's spread see a sensible value."""

    def __init__(self, std: float = 0.01) -> None:
        self._pose = Pose2(0.0, 0.0, 0.0)
        self._stamp = 0.0
        self._cov = np.diag([std**2, std**2, (std / 0.5) ** 2])

    def reset(self, initial: Pose2, grid: OccupancyGrid, stamp: float = 0.0) -> None:
        self._pose, self._stamp = initial, stamp

    def predict(self, odom: Odometry) -> None:
        self._stamp = odom.stamp

    def correct(self, scan: Scan) -> None:
        pass  # the truth needs no correction

    def observe_truth(self, pose: Pose2, stamp: float) -> None:
        self._pose, self._stamp = pose, stamp

    def estimate(self) -> Estimate:
        return Estimate(self._stamp, self._pose, self._cov.copy())


class OdometryLocalizer:
    """Dead reckoning: the start pose composed with the odometry's motion since the start. Its error grows
    without bound; the covariance grows with distance travelled (``drift`` m per m, ``drift_heading`` rad per m)."""

    def __init__(self, drift: float = 0.02, drift_heading: float = 0.02) -> None:
        self._start = Pose2(0.0, 0.0, 0.0)
        self._odom0: Pose2 | None = None
        self._pose = self._start
        self._stamp = 0.0
        self._travel = 0.0
        self._last: Pose2 | None = None
        self._drift, self._drift_heading = drift, drift_heading

    def reset(self, initial: Pose2, grid: OccupancyGrid, stamp: float = 0.0) -> None:
        self._start, self._pose, self._stamp = initial, initial, stamp
        self._odom0 = None
        self._last = None
        self._travel = 0.0

    def predict(self, odom: Odometry) -> None:
        if self._odom0 is None:
            self._odom0 = odom.pose
        if self._last is not None:
            self._travel += odom.pose.distance_to(self._last)
        self._last = odom.pose
        self._pose = self._start.compose(odom.pose.relative_to(self._odom0))
        self._stamp = odom.stamp

    def correct(self, scan: Scan) -> None:
        pass  # dead reckoning ignores the lidar

    def estimate(self) -> Estimate:
        s = (self._drift * self._travel) ** 2 + 1e-6
        h = (self._drift_heading * self._travel) ** 2 + 1e-6
        return Estimate(self._stamp, self._pose, np.diag([s, s, h]))


@dataclass(frozen=True)
class NoiseModel:
    """Error added to the true pose by the ``noisy`` localizer (all independent, from the component's RNG).

    bias: m, a constant offset of this length in a direction drawn once per run; bias_heading: rad, constant.
    walk: m per sqrt(s), a random walk of the position error, reflected at walk_limit (m);
    walk_heading: rad per sqrt(s), the same for heading, reflected at walk_heading_limit (rad).
    jitter: m, white Gaussian noise per estimate (std); jitter_heading: rad.
    """

    bias: float = 0.0
    bias_heading: float = 0.0
    walk: float = 0.0
    walk_limit: float = 0.3
    walk_heading: float = 0.0
    walk_heading_limit: float = 0.2
    jitter: float = 0.0
    jitter_heading: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "bias",
            "walk",
            "walk_limit",
            "walk_heading",
            "walk_heading_limit",
            "jitter",
            "jitter_heading",
        ):
            require(getattr(self, name) >= 0, name, "must be >= 0")

    @staticmethod
    def level(error: float) -> NoiseModel:
        """The error model the sweeps use for a nominal position error ``error`` (m): half of it a slowly
        wandering offset, half white jitter, and a matching heading error of error / 0.5 m rad."""
        return NoiseModel(
            walk=error * 0.5,
            walk_limit=error,
            jitter=error * 0.5,
            walk_heading=error,
            walk_heading_limit=error,
            jitter_heading=error * 0.4,
        )


class NoisyLocalizer:
    """The true pose corrupted by :class:`NoiseModel`. Reports the model's own covariance."""

    def __init__(self, noise: NoiseModel, rng: np.random.Generator) -> None:
        self.noise = noise
        self._rng = rng
        self._truth = Pose2(0.0, 0.0, 0.0)
        self._stamp = 0.0
        self._walk = np.zeros(3)
        self._bias = np.zeros(3)
        self._last_t: float | None = None
        self._err = np.zeros(3)

    def reset(self, initial: Pose2, grid: OccupancyGrid, stamp: float = 0.0) -> None:
        n = self.noise
        a = self._rng.uniform(-math.pi, math.pi)
        self._bias = np.array([n.bias * math.cos(a), n.bias * math.sin(a), n.bias_heading])
        self._walk = np.zeros(3)
        self._truth, self._stamp, self._last_t = initial, stamp, stamp

    def predict(self, odom: Odometry) -> None:
        self._stamp = odom.stamp

    def correct(self, scan: Scan) -> None:
        pass  # the error model is independent of the scans

    def observe_truth(self, pose: Pose2, stamp: float) -> None:
        n = self.noise
        dt = max(0.0, stamp - (self._last_t if self._last_t is not None else stamp))
        self._last_t = stamp
        if dt > 0 and (n.walk > 0 or n.walk_heading > 0):
            step = self._rng.normal(0.0, 1.0, 3) * np.sqrt(dt) * np.array([n.walk, n.walk, n.walk_heading])
            self._walk = _reflect(
                self._walk + step, np.array([n.walk_limit, n.walk_limit, n.walk_heading_limit])
            )
        jitter = self._rng.normal(0.0, 1.0, 3) * np.array([n.jitter, n.jitter, n.jitter_heading])
        self._err = self._bias + self._walk + jitter
        self._truth, self._stamp = pose, stamp

    def estimate(self) -> Estimate:
        n = self.noise
        e = self._err
        p = Pose2(self._truth.x + e[0], self._truth.y + e[1], float(wrap_angle(self._truth.theta + e[2])))
        var_xy = n.bias**2 / 2 + (n.walk_limit**2 / 3 if n.walk > 0 else 0.0) + n.jitter**2 + 1e-6
        var_h = n.bias_heading**2 + (n.walk_heading_limit**2 / 3 if n.walk_heading > 0 else 0.0)
        var_h += n.jitter_heading**2 + 1e-6
        return Estimate(self._stamp, p, np.diag([var_xy, var_xy, var_h]))


def _reflect(x: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """Reflect each component of x into [-limit, limit] (a zero limit pins it at 0)."""
    out = np.zeros_like(x)
    nz = limit > 0
    span = 2 * limit[nz]
    y = np.mod(x[nz] + limit[nz], 2 * span)
    out[nz] = np.where(y > span, 2 * span - y, y) - limit[nz]
    return out


# --- factories --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TruthParams:
    std: float = 0.01  # m, the reported (not applied) standard deviation

    def __post_init__(self) -> None:
        require(self.std > 0, "std", "must be positive")


@dataclass(frozen=True)
class OdometryParams:
    drift: float = 0.02
    drift_heading: float = 0.02

    def __post_init__(self) -> None:
        require(self.drift >= 0 and self.drift_heading >= 0, "drift", "must be >= 0")


@dataclass(frozen=True)
class NoisyParams:
    """noise: the error model; level: a shorthand (m) that sets the whole model (NoiseModel.level) and
    cannot be combined with noise."""

    noise: NoiseModel = NoiseModel()
    level: float | None = None

    def __post_init__(self) -> None:
        require(self.level is None or self.level >= 0, "level", "must be >= 0")
        require(
            self.level is None or self.noise == NoiseModel(), "level", "give either level or noise, not both"
        )


def make_truth(params: Mapping[str, Any], ctx: ComponentContext) -> TruthLocalizer:
    return TruthLocalizer(parse_params(TruthParams, params).std)


def make_odometry(params: Mapping[str, Any], ctx: ComponentContext) -> OdometryLocalizer:
    p = parse_params(OdometryParams, params)
    return OdometryLocalizer(p.drift, p.drift_heading)


def make_noisy(params: Mapping[str, Any], ctx: ComponentContext) -> NoisyLocalizer:
    p = parse_params(NoisyParams, params)
    noise = NoiseModel.level(p.level) if p.level is not None else p.noise
    return NoisyLocalizer(noise, ctx.rng)
