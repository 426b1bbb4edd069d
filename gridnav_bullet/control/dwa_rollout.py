"""The dynamic window approach's vectorized kernel: the window, its samples and their trajectories, and
the distance of points from a polyline (the body's clearance along them is in :mod:`.dwa_field`).

Frames: ``map`` (m, rad, heading counter-clockwise from +x). Every function works on all samples at once:
S samples of (v, omega), N simulated poses each, as (S, N) arrays; nothing loops over samples or steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Window:
    """The velocities reachable within one control period: v in [v_lo, v_hi] (m/s), omega in [w_lo, w_hi]
    (rad/s)."""

    v_lo: float
    v_hi: float
    w_lo: float
    w_hi: float


def dynamic_window(
    v0: float,
    w0: float,
    *,
    v_limits: tuple[float, float],
    w_max: float,
    acc_v: float,
    acc_w: float,
    period: float,
) -> Window:
    """The window around the current velocity (v0 m/s, w0 rad/s): what the drive reaches within ``period``
    (s) at ``acc_v`` (m/s^2) and ``acc_w`` (rad/s^2), cut to the speed limits ``v_limits`` (m/s) and
    +-``w_max`` (rad/s). A current velocity outside the limits (odometry noise, a backing safety layer)
    gives the limit nearest to what is reachable, so the window is never empty."""
    v_min, v_max = v_limits

    def cut(lo: float, hi: float, a: float, b: float) -> tuple[float, float]:
        lo, hi = min(max(lo, a), b), min(max(hi, a), b)
        return (lo, hi) if lo <= hi else (hi, hi)

    v_lo, v_hi = cut(v0 - acc_v * period, v0 + acc_v * period, v_min, v_max)
    w_lo, w_hi = cut(w0 - acc_w * period, w0 + acc_w * period, -w_max, w_max)
    return Window(v_lo, v_hi, w_lo, w_hi)


def _axis(lo: float, hi: float, n: int) -> np.ndarray:
    """n evenly spaced values over [lo, hi]; the one nearest 0 is 0 when 0 lies inside (a straight
    line, a stop), and a one-point interval gives one value."""
    if hi - lo <= 1e-12:
        return np.array([lo])
    values = np.linspace(lo, hi, n)
    if lo < 0.0 < hi:
        values[np.argmin(np.abs(values))] = 0.0
    return values


def sample_window(window: Window, v_samples: int, w_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """The axes of the sample grid over the window: (V,) speeds (m/s) and (W,) turn rates (rad/s), at most
    ``v_samples`` and ``w_samples`` of them. The samples are their V x W pairs, v major (sample k =
    (v[k // W], w[k % W]))."""
    return _axis(window.v_lo, window.v_hi, v_samples), _axis(window.w_lo, window.w_hi, w_samples)


def step_count(v: np.ndarray, w: np.ndarray, sim_time: float, granularity: float, angular: float) -> int:
    """How many poses N simulate ``sim_time`` (s) so that no sample moves more than ``granularity`` (m)
    or turns more than ``angular`` (rad) between two of them (move_base's sim_granularity and
    angular_sim_granularity)."""
    far = float(np.max(np.abs(v))) * sim_time / granularity
    turn = float(np.max(np.abs(w))) * sim_time / angular
    return max(1, math.ceil(max(far, turn) - 1e-9))


@dataclass(frozen=True, eq=False)
class Trajectories:
    """(S, N) simulated poses: positions x, y (m) and heading cosines and sines."""

    x: np.ndarray
    y: np.ndarray
    cos: np.ndarray
    sin: np.ndarray

    def poses(self) -> np.ndarray:
        """(S, N, 3) poses [x, y, theta] (m, rad in (-pi, pi])."""
        return np.stack([self.x, self.y, np.arctan2(self.sin, self.cos)], axis=-1)


def rollout(
    x: float, y: float, theta: float, v: np.ndarray, w: np.ndarray, dt: float, n: int
) -> Trajectories:
    """The constant-velocity arcs of the V x W samples (v (V,) x w (W,), v major) from (x, y, theta), at
    times dt, 2 dt, ..., n dt (s): the exact unicycle in complex numbers, heading e^{i(theta + w t)} and
    position p0 + v e^{i theta} (e^{i w t} - 1) / (i w) (v t e^{i theta} for w = 0). The heading and the
    arc depend on w and t only: W x N exponentials, the rest is products."""
    times = dt * np.arange(1, n + 1)
    turn = np.exp(1j * w[:, None] * times[None, :])  # (W, N)
    straight = np.abs(w) < 1e-9
    safe_w = np.where(straight, 1.0, w)
    arc = np.where(straight[:, None], times[None, :], (turn - 1.0) / (1j * safe_w[:, None]))
    start = complex(math.cos(theta), math.sin(theta))
    pos = (complex(x, y) + (start * v)[:, None, None] * arc[None]).reshape(-1, n)
    heading = np.broadcast_to(start * turn, (len(v), len(w), n)).reshape(-1, n)
    return Trajectories(pos.real.copy(), pos.imag.copy(), heading.real.copy(), heading.imag.copy())


def polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """(...,) distance (m) from each of ``points`` (..., 2) to the polyline (K, 2) (one point: to it)."""
    if len(polyline) == 1:
        return np.hypot(points[..., 0] - polyline[0, 0], points[..., 1] - polyline[0, 1])
    a, ab = polyline[:-1], np.diff(polyline, axis=0)
    rel = points[..., None, :] - a
    t = np.clip(np.sum(rel * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), 1e-18), 0.0, 1.0)
    off = rel - t[..., None] * ab
    return np.sqrt(np.min(off[..., 0] ** 2 + off[..., 1] ** 2, axis=-1))
