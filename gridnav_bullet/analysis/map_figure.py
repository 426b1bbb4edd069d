"""Figure: a prior map next to what each refiner makes of it (``gridnav map``).

Panels, left to right: the prior's occupancy probabilities, then one panel per refiner (black = occupied).
Every refiner panel after the first also marks what it changed against the paper's plain threshold
(p >= 0.1): cells it added in blue, cells it removed in red. Axes in metres (map frame), equal aspect.
Uses matplotlib's object API with the Agg renderer: no pyplot, no global backend state.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.patches import Patch

from ..grid import OccupancyGrid
from ..interfaces import MapRefiner

ADDED_RGBA = (0.15, 0.45, 1.0, 0.85)  # occupied after refinement, free after thresholding
REMOVED_RGBA = (1.0, 0.15, 0.1, 0.95)  # free after refinement, occupied after thresholding
PANEL_WIDTH_IN = 4.6  # inches per panel
DPI = 150


def _changes_rgba(refined: np.ndarray, thresholded: np.ndarray) -> np.ndarray:
    """(H, W, 4) float overlay: ADDED where refined & ~thresholded, REMOVED where the reverse."""
    rgba = np.zeros((*refined.shape, 4))
    rgba[refined & ~thresholded] = ADDED_RGBA
    rgba[~refined & thresholded] = REMOVED_RGBA
    return rgba


def _draw_map(ax: Axes, grid: OccupancyGrid, title: str, *, cmap: str = "gray_r") -> AxesImage:
    image = ax.imshow(
        grid.prob, origin="lower", extent=grid.extent, cmap=cmap, vmin=0.0, vmax=1.0, interpolation="nearest"
    )
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_aspect("equal")
    return image


def render_refinement(
    prior: OccupancyGrid, refiners: Mapping[str, MapRefiner], out: Path, title: str = ""
) -> dict[str, OccupancyGrid]:
    """Refine ``prior`` with each refiner and write the side-by-side figure to ``out`` (PNG, PDF or SVG
    by suffix). Returns the refined grids by refiner name, in the given order."""
    refined = {name: refiner.refine(prior) for name, refiner in refiners.items()}
    thresholded = prior.occupied()
    n = 1 + len(refined)
    height, width = prior.shape
    panel_h = PANEL_WIDTH_IN * min(max(height / width, 0.3), 3.0) + 0.9
    fig = Figure(figsize=(PANEL_WIDTH_IN * n, panel_h), layout="constrained")
    axes = fig.subplots(1, n, sharex=True, sharey=True, squeeze=False)[0]
    image = _draw_map(
        axes[0], prior, f"prior: p(occupied), {width} x {height} cells @ {prior.resolution:g} m"
    )
    fig.colorbar(image, ax=axes[0], shrink=0.7, label="p")
    axes[0].set_ylabel("y (m)")
    for i, (ax, (name, grid)) in enumerate(zip(axes[1:], refined.items(), strict=True)):
        occ = grid.prob > 0.5
        added, removed = int(np.sum(occ & ~thresholded)), int(np.sum(~occ & thresholded))
        label = f"{name}: {occ.mean():.1%} occupied"
        changed = i > 0 or name != "threshold"
        if changed:
            label += f"\n+{added} / -{removed} cells vs threshold"
        _draw_map(ax, grid, label)
        if changed:  # drawn over the map
            overlay = _changes_rgba(occ, thresholded)
            ax.imshow(overlay, origin="lower", extent=grid.extent, interpolation="nearest")
    handles = [Patch(color=ADDED_RGBA, label="added"), Patch(color=REMOVED_RGBA, label="removed")]
    fig.legend(handles=handles, loc="outside lower right", ncols=2, fontsize=8, frameon=False)
    if title:
        fig.suptitle(title)
    out = Path(out)
    fig.savefig(out, dpi=DPI)
    return refined
