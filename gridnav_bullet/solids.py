"""Upright primitive solids of a static world (boxes turned about z, vertical cylinders, spheres) and their
footprints in an occupancy grid.

A :class:`Solid` is what a Gazebo world's collision shapes become (:mod:`gridnav_bullet.scene.sdf`): the
simulator builds each as the same pybullet primitive (:class:`gridnav_bullet.sim.world.World`), the maps
rasterize its footprint (:func:`rasterize_solids`: a cell the footprint overlaps is occupied, as
:func:`gridnav_bullet.grid.rasterize_rects` does for rectangles). Units: metres and radians, map frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

Rect = tuple[float, float, float, float]  # (x_min, y_min, x_max, y_max), m

#: the primitive kinds a Solid may be
SOLID_KINDS = ("box", "cylinder", "sphere")

#: touching is not overlapping: a footprint must reach this far (m) into a cell to occupy it
_EPS = 1e-9


@dataclass(frozen=True)
class Solid:
    """One primitive, upright. kind: "box", "cylinder" (axis along z) or "sphere". centre: (x, y, z) m.
    half: box half extents along its own axes (m, the third along z); cylinder (radius, radius, half
    length); sphere (radius, radius, radius). yaw: rad about z (boxes; 0 for the others). name: where it
    came from ("model::link::collision")."""

    kind: str
    centre: tuple[float, float, float]
    half: tuple[float, float, float]
    yaw: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        if self.kind not in SOLID_KINDS:
            raise ValueError(f"kind: {self.kind!r} is not one of {', '.join(SOLID_KINDS)}")
        if not all(math.isfinite(v) for v in (*self.centre, *self.half, self.yaw)):
            raise ValueError("centre: the centre, size and yaw must be finite")
        if not all(h > 0.0 for h in self.half):
            raise ValueError(f"half: the size must be positive, got {self.half}")

    @property
    def radius(self) -> float:
        """m: the radius of a cylinder or sphere (a box's half length)."""
        return self.half[0]

    @property
    def z_range(self) -> tuple[float, float]:
        """(bottom, top) m."""
        return (self.centre[2] - self.half[2], self.centre[2] + self.half[2])

    def bounds(self) -> Rect:
        """The footprint's axis-aligned bounding rectangle (m)."""
        x, y, _ = self.centre
        if self.kind == "box":
            c, s = abs(math.cos(self.yaw)), abs(math.sin(self.yaw))
            ex = self.half[0] * c + self.half[1] * s
            ey = self.half[0] * s + self.half[1] * c
        else:
            ex = ey = self.radius
        return (x - ex, y - ey, x + ex, y + ey)

    def in_band(self, top: float) -> bool:
        """True when the solid reaches into the slab from the floor (z = 0) up to ``top`` (m): the solids
        the 2-D maps hold."""
        lo, hi = self.z_range
        return hi > 0.0 and lo < top


def solids_bounds(solids: Sequence[Solid]) -> Rect | None:
    """The bounding rectangle of every footprint (m); None without solids."""
    if not solids:
        return None
    b = np.array([s.bounds() for s in solids])
    return (float(b[:, 0].min()), float(b[:, 1].min()), float(b[:, 2].max()), float(b[:, 3].max()))


def rasterize_solids(
    prob: np.ndarray, resolution: float, origin: tuple[float, float], solids: Sequence[Solid]
) -> np.ndarray:
    """A copy of ``prob`` (row 0 at the bottom, cell (0, 0)'s lower-left corner at ``origin``) with every
    cell that a solid's footprint overlaps set to 1: a disc for a cylinder or a sphere (its widest
    section), a turned rectangle for a box. Only interiors count: a footprint that touches a cell's edge
    leaves it as it was."""
    out = np.array(prob, dtype=np.float32)
    h, w = out.shape
    x0, y0 = origin
    half = resolution / 2.0
    for s in solids:
        bx0, by0, bx1, by1 = s.bounds()
        c0 = max(int(math.floor((bx0 - x0) / resolution)), 0)
        c1 = min(int(math.ceil((bx1 - x0) / resolution)), w)
        r0 = max(int(math.floor((by0 - y0) / resolution)), 0)
        r1 = min(int(math.ceil((by1 - y0) / resolution)), h)
        if c0 >= c1 or r0 >= r1:
            continue
        cx = x0 + (np.arange(c0, c1) + 0.5) * resolution
        cy = y0 + (np.arange(r0, r1) + 0.5) * resolution
        dx = cx[None, :] - s.centre[0]
        dy = cy[:, None] - s.centre[1]
        if s.kind == "box":
            hit = _box_overlaps(dx, dy, s, half)
        else:  # the nearest point of each cell to the disc's centre lies inside the disc
            nx = np.maximum(np.abs(dx) - half, 0.0)
            ny = np.maximum(np.abs(dy) - half, 0.0)
            hit = nx * nx + ny * ny < (s.radius - _EPS) ** 2
        out[r0:r1, c0:c1][hit] = 1.0
    return out


def _box_overlaps(dx: np.ndarray, dy: np.ndarray, s: Solid, half: float) -> np.ndarray:
    """Cells (offsets dx, dy of their centres from the box's, m) whose square of half edge ``half`` shares
    interior with the turned box: the separating-axis test on the cell's two axes and the box's two."""
    c, sn = math.cos(s.yaw), math.sin(s.yaw)
    ac, as_ = abs(c), abs(sn)
    hx, hy = s.half[0], s.half[1]
    along = dx * c + dy * sn  # the offset along the box's own x axis
    across = -dx * sn + dy * c
    return (
        (np.abs(dx) < half + hx * ac + hy * as_ - _EPS)
        & (np.abs(dy) < half + hx * as_ + hy * ac - _EPS)
        & (np.abs(along) < hx + half * (ac + as_) - _EPS)
        & (np.abs(across) < hy + half * (ac + as_) - _EPS)
    )
