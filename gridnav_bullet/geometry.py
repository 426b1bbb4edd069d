"""Planar geometry: poses, angle wrapping and vectorized frame transforms.

Conventions: metres and radians; theta is measured counter-clockwise from the map's +x axis.
Frames: ``map`` (world), ``base_link`` (robot centre, x forward), ``laser``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Pose2:
    """A planar pose in some frame, usually ``map``.

    Fields:
        x [m]: position.
        y [m]: position.
        theta [rad]: heading, counter-clockwise from the x axis.
    """

    x: float
    y: float
    theta: float = 0.0

    def as_array(self) -> np.ndarray:
        """(3,) float64 array [x, y, theta]."""
        return np.array([self.x, self.y, self.theta], dtype=float)

    @staticmethod
    def from_array(a: np.ndarray | list[float] | tuple[float, ...]) -> Pose2:
        """The pose [x, y] or [x, y, theta] (theta 0 when absent)."""
        return Pose2(float(a[0]), float(a[1]), float(a[2]) if len(a) > 2 else 0.0)

    def compose(self, other: Pose2) -> Pose2:
        """self (+) other: ``other`` is expressed in this pose's frame."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            wrap_angle(self.theta + other.theta),
        )

    def apply(self, points: np.ndarray) -> np.ndarray:
        """(K, 2) points given in this pose's frame (m), in the parent frame: the position part of
        :meth:`compose` for many points at once."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.stack([self.x + c * p[:, 0] - s * p[:, 1], self.y + s * p[:, 0] + c * p[:, 1]], axis=-1)

    def inverse(self) -> Pose2:
        """The pose that composed with this one gives the identity."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2(-c * self.x - s * self.y, s * self.x - c * self.y, wrap_angle(-self.theta))

    def relative_to(self, base: Pose2) -> Pose2:
        """This pose expressed in ``base``'s frame (base^-1 (+) self)."""
        return base.inverse().compose(self)

    def distance_to(self, other: Pose2 | tuple[float, float]) -> float:
        """The distance (m) between the positions."""
        ox, oy = (other.x, other.y) if isinstance(other, Pose2) else (other[0], other[1])
        return math.hypot(self.x - ox, self.y - oy)


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (or array of angles) to [-pi, pi)."""
    if isinstance(a, np.ndarray):
        return (a + np.pi) % (2.0 * np.pi) - np.pi
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def transform_points(poses: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Transform points given in each pose's frame into the parent frame.

    poses: (N, 3) [x, y, theta]; points: (B, 2) in the child frame.
    Returns (N, B, 2) points in the parent frame. One numpy evaluation, no Python loop.
    """
    poses = np.atleast_2d(poses)
    c = np.cos(poses[:, 2])[:, None]
    s = np.sin(poses[:, 2])[:, None]
    px, py = points[None, :, 0], points[None, :, 1]
    x = poses[:, 0:1] + c * px - s * py
    y = poses[:, 1:2] + s * px + c * py
    return np.stack([x, y], axis=-1)


def circular_mean(angles: np.ndarray, weights: np.ndarray | None = None) -> float:
    """Weighted circular mean of angles (rad)."""
    w = np.ones_like(angles) if weights is None else weights
    return float(math.atan2(float(np.sum(w * np.sin(angles))), float(np.sum(w * np.cos(angles)))))


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p (..., 2) to the segment a-b (each (2,))."""
    ab = b - a
    denom = float(ab @ ab)
    if denom == 0.0:
        return np.linalg.norm(p - a, axis=-1)
    t = np.clip(((p - a) @ ab) / denom, 0.0, 1.0)
    proj = a + t[..., None] * ab
    return np.linalg.norm(p - proj, axis=-1)
