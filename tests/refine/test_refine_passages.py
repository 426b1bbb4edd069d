"""The refiner keeps passages and small obstacles: a door of the thresholded map narrows by at most one
cell on each side wherever the block grid falls, no cell's clearance shrinks by more than one cell, and
obstacles of two cells or more are never removed (only isolated single cells are)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.shared import shared_map_yamls
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from gridnav_bullet.grid import OccupancyGrid, load_ros_map
from gridnav_bullet.refine.hopfield import HopfieldParams, HopfieldRefiner

RES = 0.05  # m per cell: blocks of 10 cells for the 0.5 m robot


def clearance_cells(occupied: np.ndarray) -> np.ndarray:
    """(H, W) distance (cells) from each cell centre to the nearest occupied one, the border occupied:
    an independent copy of OccupancyGrid.distance_field."""
    return ndimage.distance_transform_edt(~np.pad(occupied, 1, constant_values=True))[1:-1, 1:-1]


def door_map(width: int, thickness: int, wall_row: int, door_col: int) -> np.ndarray:
    """A 70 x 90 map: a wall across it (rows wall_row .. + thickness) with a door of ``width`` cells
    starting at column door_col, the map's outline as walls (rooms of about 90 x 30 cells each side)."""
    occ = np.zeros((70, 90), dtype=bool)
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    occ[wall_row : wall_row + thickness, :] = True
    occ[wall_row : wall_row + thickness, door_col : door_col + width] = False
    return occ


@pytest.mark.parametrize("sides", [1, 2])
@settings(max_examples=150, deadline=None)
@given(
    width=st.integers(12, 30),  # 0.6 - 1.5 m
    thickness=st.integers(1, 3),
    row_offset=st.integers(0, 9),  # where the wall falls in its block
    col_offset=st.integers(0, 9),  # where the door falls in its block
    vertical=st.booleans(),
)
# offsets where blocks that may fill anywhere cut a 0.6 m door in a 3-cell wall by 2 cells on one side
@example(width=12, thickness=3, row_offset=0, col_offset=8, vertical=True)
@example(width=12, thickness=3, row_offset=2, col_offset=0, vertical=False)
def test_a_door_narrows_by_at_most_one_cell_on_each_side_at_any_block_offset(
    sides, width, thickness, row_offset, col_offset, vertical
):
    """block_sides 1 (a lining wherever a block is filled) keeps the bound; the default 2 leaves a
    straight door exactly as wide as the thresholded map has it."""
    occ = door_map(width, thickness, 30 + row_offset, 30 + col_offset)
    if vertical:
        occ = occ.T.copy()
    refiner = HopfieldRefiner(HopfieldParams(block_sides=sides))
    refined = refiner.refine(OccupancyGrid(occ.astype(np.float32), RES)).prob > 0.5
    if vertical:
        occ, refined = occ.T, refined.T
    lo, hi = 30 + col_offset, 30 + col_offset + width  # the door's free columns [lo, hi)
    for row in range(30 + row_offset, 30 + row_offset + thickness):
        assert not refined[row, lo + 1 : hi - 1].any(), f"row {row}: door narrowed by more than a cell"
        assert sides == 1 or not refined[row, lo:hi].any(), f"row {row}: a jamb moved"
    # the passage's bottleneck (max-min clearance across the wall) drops by at most one cell
    before, after = clearance_cells(occ), clearance_cells(refined)
    band = slice(30 + row_offset, 30 + row_offset + thickness)
    assert after[band, lo:hi].max(axis=1).min() >= before[band, lo:hi].max(axis=1).min() - 1.0


rooms = st.lists(
    st.tuples(st.integers(0, 59), st.integers(0, 59), st.integers(1, 20), st.integers(1, 4)),
    min_size=1,
    max_size=12,
)


@pytest.mark.parametrize("sides", [1, 2])
@settings(max_examples=120, deadline=None)
@given(boxes=rooms, seed=st.integers(0, 2**32 - 1), density=st.floats(0.0, 0.05))
def test_no_free_cell_loses_more_than_one_cell_of_clearance(sides, boxes, seed, density):
    """Random boxes and bars 1-20 cells long and 1-4 thick, plus random single and double cells: every
    cell free in the refined map keeps its thresholded clearance minus at most one cell."""
    rng = np.random.default_rng(seed)
    occ = rng.random((60, 60)) < density
    occ |= np.roll(occ & (rng.random(occ.shape) < 0.5), 1, axis=int(rng.integers(0, 2)))
    for r, c, length, t in boxes:
        h, w = (length, t) if (r + c) % 2 else (t, length)
        occ[r : r + h, c : c + w] = True
    refiner = HopfieldRefiner(HopfieldParams(block_sides=sides))
    refined = refiner.refine(OccupancyGrid(occ.astype(np.float32), RES)).prob > 0.5
    loss = clearance_cells(occ) - clearance_cells(refined)
    assert loss[~refined].max(initial=0.0) <= 1.0 + 1e-9


POSTS = {
    "pair": [(0, 0), (0, 1)],
    "upright pair": [(0, 0), (1, 0)],
    "diagonal pair": [(0, 0), (1, 1)],
    "L": [(0, 0), (0, 1), (1, 0)],
    "square": [(0, 0), (0, 1), (1, 0), (1, 1)],
    "bar": [(0, 0), (0, 1), (0, 2), (0, 3)],
}


@pytest.mark.parametrize("shape", POSTS, ids=list(POSTS))
def test_a_post_of_two_cells_or_more_survives_anywhere_in_a_block(shape):
    """One lone post at each of the 100 offsets of a 10-cell block (posts 20 cells apart: isolated by
    the robot's size), at the 0.05 m resolution."""
    occ = np.zeros((200, 200), dtype=bool)
    for i in range(10):
        for j in range(10):
            for dr, dc in POSTS[shape]:
                occ[20 * i + i + 2 + dr, 20 * j + j + 2 + dc] = True  # offset (i, j) within its block
    for iso in (None, 0.0):
        refined = HopfieldRefiner(HopfieldParams(speckle_isolation=iso)).refine(
            OccupancyGrid(occ.astype(np.float32), RES)
        )
        assert (refined.prob > 0.5)[occ].all()


def test_single_cell_speckles_alone_are_removed():
    occ = np.zeros((60, 60), dtype=bool)
    occ[[7, 23, 41], [9, 33, 50]] = True  # lone cells, far apart
    occ[50, 10:12] = True  # a two-cell post
    out = HopfieldRefiner().refine(OccupancyGrid(occ.astype(np.float32), RES)).prob > 0.5
    assert not out[[7, 23, 41], [9, 33, 50]].any() and out[50, 10:12].all()
    keep = HopfieldRefiner(HopfieldParams(speckle_cells=0)).refine(OccupancyGrid(occ.astype(np.float32), RES))
    assert (keep.prob > 0.5)[occ].all()


@pytest.mark.parametrize("path", shared_map_yamls(), ids=lambda p: p.parent.name)
def test_shared_maps_keep_their_clearance_and_their_posts(path):
    grid = load_ros_map(path)
    for sides in (1, 2):
        r = HopfieldRefiner(HopfieldParams(block_sides=sides)).refine_detailed(grid)
        loss = clearance_cells(r.thresholded) - clearance_cells(r.refined)
        assert loss[~r.refined].max(initial=0.0) <= 1.0 + 1e-9
    labels, _ = ndimage.label(r.thresholded, structure=np.ones((3, 3), dtype=bool))
    sizes = np.bincount(labels.ravel())
    assert np.all(sizes[labels[r.thresholded & ~r.refined]] == 1)  # only single cells ever go
