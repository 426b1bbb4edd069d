"""Baseline localizers with a known, controllable error: ``truth``, ``odometry``, ``noisy``, ``noisy_white``.

``truth`` reports the simulator's pose, ``odometry`` dead reckoning, ``noisy`` the truth plus a correlated
error process like a real localizer's and ``noisy_white`` the truth plus the earlier error model (half of it
white jitter, kept so older tables can be reproduced). They let the loop run with a known error and give
the sweeps their x axis ("localization error of x metres").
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
from ..params import parse_params, require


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
    """Error added to the true pose by the ``noisy_white`` localizer (all independent, from the component's RNG).

    bias: m, a constant offset of this length in a direction drawn once per run; bias_heading: rad, constant.
    walk: m per sqrt(s), a random walk of the position error, reflected at walk_limit.
    walk_limit (m): the random walk's bound. walk_heading: rad per sqrt(s), the same for heading,
    reflected at walk_heading_limit. walk_heading_limit (rad): the heading walk's bound.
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


@dataclass(frozen=True)
class CorrelatedNoise:
    """The ``noisy`` localizer's error: what a real localizer's error looks like, with a known size.

    level: m, the long-run RMS of the 2-D position error (sqrt(E[ex^2 + ey^2])), all terms included.
    tau: s, the time constant of the correlated error (its autocorrelation at lag tau is 1/e).
    heading: rad per m; the heading error's long-run RMS is heading * level.
    jitter: the white part's share of the RMS: white Gaussian noise redrawn at every estimate with RMS
    jitter * level (position, 2-D) and jitter * heading * level (heading).
    jump_rate: 1/s, the Poisson rate of jumps; jump_size: the size of a jump in units of level (a step of
    jump_size * level in a uniform direction, and +-heading * jump_size * level in heading, added to the
    correlated error, which then decays with tau: a filter that snapped to a wrong match).

    The correlated error is first-order Gauss-Markov per axis (x, y, heading), discretized exactly:
    e_{k+1} = a e_k + sqrt(1 - a^2) s w_k + jump_k with a = exp(-dt / tau) and w_k ~ N(0, 1). Its
    stationary std s is what the level leaves after the jitter and the jumps (see :meth:`budget`).
    """

    level: float = 0.1
    tau: float = 5.0
    heading: float = 1.0
    jitter: float = 0.1
    jump_rate: float = 0.0
    jump_size: float = 2.0

    def __post_init__(self) -> None:
        require(self.level >= 0, "level", "must be >= 0")
        require(self.tau > 0, "tau", "must be positive")
        require(self.heading >= 0, "heading", "must be >= 0")
        require(0 <= self.jitter <= 1, "jitter", "must be within [0, 1] (a share of level)")
        require(self.jump_rate >= 0, "jump_rate", "must be >= 0")
        require(self.jump_size >= 0, "jump_size", "must be >= 0")
        require(
            self.jump_share() <= 1.0 - self.jitter**2,
            "jump_rate",
            f"jumps of {self.jump_size:g} level at {self.jump_rate:g}/s alone exceed the level "
            f"(jump_rate * jump_size^2 * tau / 2 must stay below 1 - jitter^2 = {1 - self.jitter**2:g})",
        )

    def jump_share(self, dt: float | None = None) -> float:
        """The jumps' share of the position mean square (in units of level^2) at step dt (s): the stationary
        variance of decaying steps, p jump_size^2 / (1 - a^2) with p = 1 - exp(-jump_rate dt) the chance of
        a jump per step; dt None: the continuous-time limit, jump_rate * jump_size^2 * tau / 2."""
        if self.jump_rate == 0 or self.jump_size == 0:
            return 0.0
        if dt is None or dt <= 0:
            return self.jump_rate * self.jump_size**2 * self.tau / 2.0
        p = -math.expm1(-self.jump_rate * dt)
        return p * self.jump_size**2 / -math.expm1(-2.0 * dt / self.tau)

    def budget(self, dt: float | None = None) -> tuple[float, float, float]:
        """The shares of the three terms (Gauss-Markov, jumps, jitter) in the error's mean square at step
        dt (s; None: continuous time), the same for every axis; they sum to 1, so the RMS position error
        is level and the RMS heading error heading * level."""
        jumps = self.jump_share(dt)
        white = self.jitter**2
        return max(0.0, 1.0 - jumps - white), jumps, white

    def covariance(self) -> np.ndarray:
        """The error's stationary covariance (3, 3): diag(level^2 / 2, level^2 / 2, (heading level)^2)."""
        var_xy = self.level**2 / 2.0
        return np.diag([var_xy, var_xy, (self.heading * self.level) ** 2])


class CorrelatedNoisyLocalizer:
    """The true pose plus :class:`CorrelatedNoise`. Reports the error's stationary covariance (so the
    normalized estimation error squared averages the dimension, 3). Draws 3 normals (Gauss-Markov),
    3 uniforms (jump: occurrence, direction, heading sign) and 3 normals (jitter) per estimate, whatever
    the data, so the random stream is the same for every run of a seed."""

    def __init__(self, noise: CorrelatedNoise, rng: np.random.Generator) -> None:
        self.noise = noise
        self._rng = rng
        self._truth = Pose2(0.0, 0.0, 0.0)
        self._stamp = 0.0
        self._last_t: float | None = None
        self._correlated = np.zeros(3)  # x, y (m), heading (rad): Gauss-Markov plus decaying jumps
        self._err = np.zeros(3)
        self._scale = np.array([1.0, 1.0, 1.0])
        self.jumps = 0  # jumps so far (for tests and the docs' statistics)

    def reset(self, initial: Pose2, grid: OccupancyGrid, stamp: float = 0.0) -> None:
        n = self.noise
        # per-axis std of the whole error: level / sqrt(2) in x and y, heading * level in heading
        self._scale = np.array([n.level / math.sqrt(2.0), n.level / math.sqrt(2.0), n.heading * n.level])
        self._correlated = self._initial_error()
        self._err = self._correlated.copy()
        self._truth, self._stamp, self._last_t = initial, stamp, stamp
        self.jumps = 0

    def _initial_error(self) -> np.ndarray:
        """A draw from the correlated part's stationary distribution (the jumps' part taken as Gaussian),
        so the error has its long-run size from the start."""
        gm, jumps, _ = self.noise.budget()
        return self._rng.standard_normal(3) * self._scale * math.sqrt(gm + jumps)

    def predict(self, odom: Odometry) -> None:
        self._stamp = odom.stamp

    def correct(self, scan: Scan) -> None:
        pass  # the error model is independent of the scans

    def observe_truth(self, pose: Pose2, stamp: float) -> None:
        dt = max(0.0, stamp - (self._last_t if self._last_t is not None else stamp))
        self._last_t = stamp
        self._correlated = self._propagate(self._correlated, dt)
        self._err = self._correlated + self._jitter()
        self._truth, self._stamp = pose, stamp

    def _propagate(self, e: np.ndarray, dt: float) -> np.ndarray:
        """One exact Gauss-Markov step of dt (s) plus a jump with probability 1 - exp(-jump_rate dt)."""
        n = self.noise
        w = self._rng.standard_normal(3)
        u = self._rng.random(3)
        if dt <= 0:
            return e
        gm, _, _ = n.budget(dt)
        a = math.exp(-dt / n.tau)
        out = a * e + math.sqrt((1.0 - a * a) * gm) * self._scale * w
        if u[0] < -math.expm1(-n.jump_rate * dt):
            out = out + self._jump(u[1], u[2])
        return out

    def _jump(self, u_direction: float, u_sign: float) -> np.ndarray:
        """A step of jump_size * level in a uniform direction and +-heading * jump_size * level in heading."""
        n = self.noise
        self.jumps += 1
        size = n.jump_size * n.level
        phi = 2.0 * math.pi * u_direction
        sign = 1.0 if u_sign < 0.5 else -1.0
        return np.array([size * math.cos(phi), size * math.sin(phi), sign * n.heading * size])

    def _jitter(self) -> np.ndarray:
        return self._rng.standard_normal(3) * self._scale * self.noise.jitter

    def estimate(self) -> Estimate:
        e = self._err
        p = Pose2(self._truth.x + e[0], self._truth.y + e[1], float(wrap_angle(self._truth.theta + e[2])))
        return Estimate(self._stamp, p, self.noise.covariance() + np.diag([1e-6, 1e-6, 1e-6]))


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
    """std (m): the position standard deviation the ``truth`` localizer reports (not applied)."""

    std: float = 0.01

    def __post_init__(self) -> None:
        require(self.std > 0, "std", "must be positive")


@dataclass(frozen=True)
class OdometryParams:
    """drift: m per m, the reported position std grows by this per metre travelled. drift_heading: rad
    per m, the same for the heading."""

    drift: float = 0.02
    drift_heading: float = 0.02

    def __post_init__(self) -> None:
        require(self.drift >= 0 and self.drift_heading >= 0, "drift", "must be >= 0")


@dataclass(frozen=True)
class NoisyWhiteParams:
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


def make_noisy_white(params: Mapping[str, Any], ctx: ComponentContext) -> NoisyLocalizer:
    """Registry factory for localizer ``noisy_white`` (the earlier ``noisy``: same parameters, same draws)."""
    p = parse_params(NoisyWhiteParams, params)
    noise = NoiseModel.level(p.level) if p.level is not None else p.noise
    return NoisyLocalizer(noise, ctx.rng)


def make_noisy(params: Mapping[str, Any], ctx: ComponentContext) -> CorrelatedNoisyLocalizer:
    """Registry factory for localizer ``noisy`` (parameters: :class:`CorrelatedNoise`)."""
    return CorrelatedNoisyLocalizer(parse_params(CorrelatedNoise, params), ctx.rng)
