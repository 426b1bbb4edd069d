"""The map the robot is GIVEN: derived from the ground truth, partially known and noisy.

The paper's robot has a partially known occupancy grid. :func:`add_noise` makes a clean rasterized map look
like a SLAM product: probability noise on every cell, occupied speckles in free space, free holes inside
obstacles. Each effect is seeded by the caller's RNG.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grid import OccupancyGrid
from .registry import require


@dataclass(frozen=True)
class PriorNoise:
    """prob_sigma: std of Gaussian noise added to every probability (clipped to [0, 1]).
    speckles: share of FREE cells turned into occupied speckles. holes: share of OCCUPIED cells turned free.
    speckle_size: edge (cells) of each square speckle / hole."""

    prob_sigma: float = 0.0
    speckles: float = 0.0
    holes: float = 0.0
    speckle_size: int = 1

    def __post_init__(self) -> None:
        require(self.prob_sigma >= 0, "prob_sigma", "must be >= 0")
        require(0 <= self.speckles <= 1, "speckles", "must be within [0, 1]")
        require(0 <= self.holes <= 1, "holes", "must be within [0, 1]")
        require(self.speckle_size >= 1, "speckle_size", "must be >= 1")

    @property
    def is_zero(self) -> bool:
        return self.prob_sigma == 0 and self.speckles == 0 and self.holes == 0


def add_noise(grid: OccupancyGrid, noise: PriorNoise, rng: np.random.Generator) -> OccupancyGrid:
    """A noisy copy of ``grid`` (see :class:`PriorNoise`). Deterministic for a given RNG state."""
    if noise.is_zero:
        return grid
    p = grid.prob.astype(np.float64).copy()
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
