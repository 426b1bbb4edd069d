"""Node inflation (paper Table 1, corrected as in DESIGN.md 1.3).

Each node n gets the largest precision P_n in {step, 2 step, ..., 1} whose circle C(n, P_n R) is free, where
"free" means no occupied cell square (and nothing beyond the map border) meets the closed disk of radius
P_n R. Candidates are tested BEFORE P is raised (the printed loop raises first and tests later). P_n never
drops below ``step``, Table 1's starting value, even when that first circle is not free; the planners only
produce nodes whose clearance exceeds it. The node's speed is P_n * S_max.
"""

from __future__ import annotations

import numpy as np

from ..grid import OccupancyGrid
from .fields import obstacle_distance


def precision_candidates(step: float) -> np.ndarray:
    """(K,) increasing candidate precisions step, 2 step, ... capped at 1 (1 is always the last one)."""
    k = int(np.floor(1.0 / step + 1e-9))
    cands = step * np.arange(1, k + 1)
    return cands if np.isclose(cands[-1], 1.0) else np.append(cands, 1.0)


def inflate_precisions(grid: OccupancyGrid, xy: np.ndarray, robot_size: float, step: float) -> np.ndarray:
    """(N,) P_n for the (N, 2) node positions (m). robot_size: R (m). step: the precision increment."""
    cands = precision_candidates(step)
    dist = obstacle_distance(grid, xy, robot_size + grid.resolution)  # (N,) m, capped above R
    free = cands[None, :] * robot_size < dist[:, None]  # (N, K); nested circles, so monotone in K
    n_free = np.sum(np.cumprod(free, axis=1), axis=1)
    return np.where(n_free > 0, cands[np.maximum(n_free - 1, 0)], cands[0])
