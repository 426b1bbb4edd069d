"""The paper's plain threshold (section 2): a cell is occupied when p >= 0.1, free otherwise.

Also the shared first step of every refiner here: :func:`threshold_cells` validates the grid and returns
the (H, W) bool occupancy the other refiners start from.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import BadInput
from ..grid import PAPER_THRESHOLD, OccupancyGrid
from ..interfaces import ComponentContext
from ..params import parse_params, require


def check_grid(grid: OccupancyGrid) -> None:
    """BadInput unless ``grid.prob`` is a non-empty 2-D array of finite probabilities in [0, 1].

    OccupancyGrid checks this when it is built; the check is repeated because ``prob`` is a mutable array
    that may have been edited in place since.
    """
    prob = grid.prob
    if prob.ndim != 2 or prob.size == 0:
        raise BadInput(None, "prob", f"a map needs a non-empty 2-D array of cells, got shape {prob.shape}")
    lo, hi = float(np.min(prob)), float(np.max(prob))
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo < 0.0 or hi > 1.0:
        raise BadInput(None, "prob", f"probabilities must be finite and within [0, 1], got [{lo}, {hi}]")


def threshold_cells(grid: OccupancyGrid, threshold: float) -> np.ndarray:
    """(H, W) bool: True (occupied, the paper's +1) where p >= threshold; False (free, -1) elsewhere."""
    check_grid(grid)
    return grid.prob >= threshold


def as_binary_grid(grid: OccupancyGrid, occupied: np.ndarray) -> OccupancyGrid:
    """A grid of ``grid``'s geometry whose prob is exactly 1.0 where ``occupied`` and 0.0 elsewhere."""
    return grid.with_prob(occupied.astype(np.float32))


@dataclass(frozen=True)
class ThresholdParams:
    """threshold: a cell is occupied when its probability is >= this value (the paper: 0.1)."""

    threshold: float = PAPER_THRESHOLD

    def __post_init__(self) -> None:
        require(0.0 < self.threshold <= 1.0, "threshold", f"must be within (0, 1], got {self.threshold}")


@dataclass(frozen=True)
class ThresholdRefiner:
    """MapRefiner: the thresholded map, nothing else (the baseline every other refiner is compared to)."""

    params: ThresholdParams = ThresholdParams()

    def refine(self, grid: OccupancyGrid) -> OccupancyGrid:
        """A grid of the same geometry with prob 1.0 where p >= threshold and 0.0 elsewhere."""
        return as_binary_grid(grid, threshold_cells(grid, self.params.threshold))


def make_threshold(params: Mapping[str, Any] | None, ctx: ComponentContext | None = None) -> ThresholdRefiner:
    """Registry factory for refiner ``threshold``. ``ctx`` is not needed (accepted for the contract)."""
    del ctx
    return ThresholdRefiner(parse_params(ThresholdParams, params))
