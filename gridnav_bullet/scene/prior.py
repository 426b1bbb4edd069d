"""The map the robot is GIVEN: derived from the ground truth, partially known and noisy.

The paper's robot has a partially known occupancy grid. :func:`add_noise` makes a clean rasterized map look
like a SLAM product: probability noise on every cell, occupied speckles in free space, free holes inside
obstacles, and, for an outdated map, free-standing furniture moved or missing. Each effect is seeded by
the caller's RNG.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..grid import OccupancyGrid
from ..params import require


@dataclass(frozen=True)
class PriorNoise:
    """prob_sigma: std of Gaussian noise added to every probability (clipped to [0, 1]).
    speckles: share of FREE cells turned into occupied speckles. holes: share of OCCUPIED cells turned free.
    speckle_size: edge (cells) of each square speckle / hole.
    furniture_missing: share of the free-standing pieces (see below) left out of the map.
    furniture_shift: m, the others are drawn this far off, in a uniform direction (rounded to cells).
    furniture_min_area, furniture_max_area: m^2, a free-standing piece is a connected set of occupied cells
    (8-neighbours) of this size that does not touch the map's border; pieces joined to a wall are part of
    the wall, smaller ones are left as they are (a real SLAM map has hundreds of specks).
    """

    prob_sigma: float = 0.0
    speckles: float = 0.0
    holes: float = 0.0
    speckle_size: int = 1
    furniture_missing: float = 0.0
    furniture_shift: float = 0.0
    furniture_min_area: float = 0.1
    furniture_max_area: float = 4.0

    def __post_init__(self) -> None:
        require(self.prob_sigma >= 0, "prob_sigma", "must be >= 0")
        require(0 <= self.speckles <= 1, "speckles", "must be within [0, 1]")
        require(0 <= self.holes <= 1, "holes", "must be within [0, 1]")
        require(self.speckle_size >= 1, "speckle_size", "must be >= 1")
        require(0 <= self.furniture_missing <= 1, "furniture_missing", "must be within [0, 1]")
        require(self.furniture_shift >= 0, "furniture_shift", "must be >= 0")
        require(
            0 <= self.furniture_min_area <= self.furniture_max_area,
            "furniture_min_area",
            "must be within [0, furniture_max_area]",
        )

    @property
    def moves_furniture(self) -> bool:
        return self.furniture_missing > 0 or self.furniture_shift > 0

    @property
    def is_zero(self) -> bool:
        return self.prob_sigma == 0 and self.speckles == 0 and self.holes == 0 and not self.moves_furniture


def add_noise(grid: OccupancyGrid, noise: PriorNoise, rng: np.random.Generator) -> OccupancyGrid:
    """A noisy copy of ``grid`` (see :class:`PriorNoise`). Deterministic for a given RNG state."""
    if noise.is_zero:
        return grid
    p = grid.prob.astype(np.float64).copy()
    if noise.moves_furniture:
        p = move_furniture(p, noise, grid.resolution, rng)
    occ = p >= 0.5
    h, w = p.shape
    k = noise.speckle_size

    def _blobs(mask: np.ndarray, rate: float) -> np.ndarray:
        seeds = mask & (rng.random(mask.shape) < rate / (k * k))
        if k == 1:
            return seeds
        out = np.zeros_like(seeds)
        rr, cc = np.nonzero(seeds)
        for dr in range(k):
            for dc in range(k):
                out[np.clip(rr + dr, 0, h - 1), np.clip(cc + dc, 0, w - 1)] = True
        return out

    speck = _blobs(~occ, noise.speckles) if noise.speckles > 0 else np.zeros_like(occ)
    holes = _blobs(occ, noise.holes) & occ if noise.holes > 0 else np.zeros_like(occ)
    p[speck & ~occ] = 1.0
    p[holes] = 0.0
    if noise.prob_sigma > 0:
        p = p + rng.normal(0.0, noise.prob_sigma, p.shape)
    return grid.with_prob(np.clip(p, 0.0, 1.0).astype(np.float32))


def furniture_pieces(
    occupied: np.ndarray, min_cells: int, max_cells: int
) -> list[tuple[slice, slice, np.ndarray]]:
    """The free-standing pieces of an (H, W) bool map: 8-connected occupied components of min_cells to
    max_cells cells that do not touch the border, in label order (row-major by first cell). Each is
    (row slice, column slice, its mask within the slices)."""
    labels, _ = ndimage.label(occupied, structure=np.ones((3, 3), dtype=bool))
    h, w = occupied.shape
    pieces = []
    for i, box in enumerate(ndimage.find_objects(labels), start=1):
        if box is None:
            continue
        rows, cols = box
        if rows.start == 0 or cols.start == 0 or rows.stop == h or cols.stop == w:
            continue  # joined to the border: a wall
        mask = labels[box] == i
        if min_cells <= mask.sum() <= max_cells:
            pieces.append((rows, cols, mask))
    return pieces


def move_furniture(
    p: np.ndarray, noise: PriorNoise, resolution: float, rng: np.random.Generator
) -> np.ndarray:
    """A copy of the (H, W) probabilities with each free-standing piece (:func:`furniture_pieces` of
    p >= 0.5) left out with probability furniture_missing, else moved furniture_shift m in a uniform
    direction (clipped to the map). Draws two uniforms per piece, in the pieces' order."""
    out = p.copy()
    cell_area = resolution**2
    pieces = furniture_pieces(
        p >= 0.5, math.ceil(noise.furniture_min_area / cell_area), int(noise.furniture_max_area / cell_area)
    )
    h, w = p.shape
    moved = []
    for rows, cols, mask in pieces:
        u, phi = rng.random(), rng.uniform(0.0, 2.0 * math.pi)
        out[rows, cols][mask] = 0.0
        if u >= noise.furniture_missing and noise.furniture_shift > 0:
            dr = int(round(noise.furniture_shift * math.sin(phi) / resolution))
            dc = int(round(noise.furniture_shift * math.cos(phi) / resolution))
            rr, cc = np.nonzero(mask)
            moved.append((np.clip(rr + rows.start + dr, 0, h - 1), np.clip(cc + cols.start + dc, 0, w - 1)))
    for rr, cc in moved:  # after every piece left its old place, so no piece erases another
        out[rr, cc] = 1.0
    return out
