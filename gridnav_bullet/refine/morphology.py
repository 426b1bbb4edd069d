"""Baseline refiner: morphological opening and closing of the thresholded map.

Opening (erosion, then dilation) with a k x k square removes occupied features narrower than k cells;
closing (dilation, then erosion) fills free features narrower than k cells. This is the textbook way to
clean speckles and holes -- and it shows why a safety rule is needed: opening with k = 3 removes every
wall 1 or 2 cells thick, which opens passages the world does not have (docs/refinement.md measures it).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from scipy import ndimage

from ..grid import PAPER_THRESHOLD, OccupancyGrid
from ..interfaces import ComponentContext
from ..params import parse_params, require
from .threshold import as_binary_grid, threshold_cells


@dataclass(frozen=True)
class MorphologyParams:
    """threshold: occupied when p >= threshold. opening, closing: edge (cells) of the square structuring
    element of each operation; 1 skips it. order: which operation runs first."""

    threshold: float = PAPER_THRESHOLD
    opening: int = 3
    closing: int = 3
    order: Literal["open_close", "close_open"] = "open_close"

    def __post_init__(self) -> None:
        require(0.0 < self.threshold <= 1.0, "threshold", f"must be within (0, 1], got {self.threshold}")
        require(self.opening >= 1, "opening", f"must be >= 1 cell, got {self.opening}")
        require(self.closing >= 1, "closing", f"must be >= 1 cell, got {self.closing}")


def _padded_op(op: Any, occupied: np.ndarray, k: int) -> np.ndarray:
    """Apply a binary morphology op with a k x k square; the map is padded by repeating its border so
    that the edge of the map behaves like its content continued."""
    if k <= 1:
        return occupied
    padded = np.pad(occupied, k, mode="edge")
    return op(padded, structure=np.ones((k, k), dtype=bool))[k:-k, k:-k]


def open_close(occupied: np.ndarray, params: MorphologyParams) -> np.ndarray:
    """(H, W) bool: the thresholded map opened and closed in ``params.order``."""
    steps = [(ndimage.binary_opening, params.opening), (ndimage.binary_closing, params.closing)]
    if params.order == "close_open":
        steps.reverse()
    for op, k in steps:
        occupied = _padded_op(op, occupied, k)
    return occupied


@dataclass(frozen=True)
class MorphologyRefiner:
    """MapRefiner: threshold, then opening and closing (an unsafe baseline; see the module docstring)."""

    params: MorphologyParams = MorphologyParams()

    def refine(self, grid: OccupancyGrid) -> OccupancyGrid:
        """A grid of the same geometry with prob exactly 0.0 or 1.0."""
        return as_binary_grid(grid, open_close(threshold_cells(grid, self.params.threshold), self.params))


def make_morphology(
    params: Mapping[str, Any] | None, ctx: ComponentContext | None = None
) -> MorphologyRefiner:
    """Registry factory for refiner ``morphology``. ``ctx`` is not needed (accepted for the contract)."""
    del ctx
    return MorphologyRefiner(parse_params(MorphologyParams, params))
