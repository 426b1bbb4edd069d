"""The safety rule: the refined map never opens a passage the world does not have.

Property: every cell occupied in the noise-free rasterized ground truth stays occupied, for random walls
(1-5 cells thick, any orientation, any offset against the block grid) and rectangles; and on every
shared ROS map, every thresholded cell outside a speckle stays occupied. Speckles and filled components
are checked against skimage's labelling, an implementation independent of the one the refiner uses.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers.shared import shared_map_yamls
from hypothesis import given, settings
from hypothesis import strategies as st
from skimage import measure, morphology

from gridnav_bullet.grid import OccupancyGrid, load_ros_map, rasterize_rects
from gridnav_bullet.interfaces import RobotGeometry
from gridnav_bullet.refine.hopfield import HopfieldParams, HopfieldRefiner
from gridnav_bullet.refine.morphology import MorphologyRefiner
from gridnav_bullet.scene.prior import PriorNoise, add_noise

RES = 0.05  # m per cell; block 10 cells for the 0.5 m robot; speckles <= 4 cells (0.01 m^2)


def rasterize_wall(shape: tuple[int, int], p0, p1, thickness: float) -> np.ndarray:
    """(H, W) bool supercover of a straight wall: the cells whose square overlaps the rectangle of
    length |p1 - p0| and the given thickness centred on the segment (cell units; cell (i, j) covers
    x in [j, j+1], y in [i, i+1]). Exact, by the separating axis test on the four axes x, y, u, n."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    length = float(np.hypot(*d))
    u = d / length
    n = np.array([-u[1], u[0]])
    centre = (p0 + p1) / 2
    half_len, half_t = length / 2, thickness / 2
    yy, xx = np.mgrid[0 : shape[0], 0 : shape[1]]
    rel = np.stack([xx + 0.5 - centre[0], yy + 0.5 - centre[1]], axis=-1)
    cell_u = 0.5 * (abs(u[0]) + abs(u[1]))
    on_x = np.abs(rel[..., 0]) < half_len * abs(u[0]) + half_t * abs(n[0]) + 0.5
    on_y = np.abs(rel[..., 1]) < half_len * abs(u[1]) + half_t * abs(n[1]) + 0.5
    on_u = np.abs(rel @ u) < half_len + cell_u
    on_n = np.abs(rel @ n) < half_t + cell_u
    return on_x & on_y & on_u & on_n


def test_wall_rasterizer_matches_hand_counts():
    shape = (10, 10)
    axis = rasterize_wall(shape, (2.0, 3.0), (8.0, 3.0), 2.0)  # y in [2, 4], x in [2, 8]: rows 2, 3
    assert np.array_equal(np.argwhere(axis.any(axis=1)).ravel(), [2, 3])
    assert axis.sum() == 12
    shifted = rasterize_wall(shape, (2.0, 3.5), (8.0, 3.5), 1.0)  # y in [3, 4]: one row
    assert shifted.sum() == 6
    diagonal = rasterize_wall(shape, (1.0, 1.0), (9.0, 9.0), 0.2)
    assert diagonal[np.arange(1, 9), np.arange(1, 9)].all()
    assert measure.label(diagonal, connectivity=1).max() == 1  # a supercover is 4-connected


walls = st.tuples(
    st.floats(22.0, 38.0),  # centre x (cells): any offset against the 10-cell block grid
    st.floats(22.0, 38.0),  # centre y
    st.floats(0.0, np.pi),  # direction: any orientation, diagonals included
    st.floats(5.0, 36.0),  # length: more than the 4-cell speckle limit; the wall stays inside the map
    st.floats(1.0, 5.0),  # thickness (cells)
)


def wall_map(spec_list, size: int = 60) -> np.ndarray:
    occ = np.zeros((size, size), dtype=bool)
    for cx, cy, angle, length, thickness in spec_list:
        half = 0.5 * length * np.array([np.cos(angle), np.sin(angle)])
        occ |= rasterize_wall(occ.shape, np.array([cx, cy]) - half, np.array([cx, cy]) + half, thickness)
    return occ


@settings(max_examples=120, deadline=None)
@given(spec=st.lists(walls, min_size=1, max_size=4), seed=st.integers(0, 2**32 - 1))
def test_random_walls_are_never_opened(spec, seed):
    truth = wall_map(spec)
    rng = np.random.default_rng(seed)
    # a realistic prior: probabilities, never crossing the 0.1 threshold, plus extra occupied speckles
    prob = np.where(truth, rng.uniform(0.1, 1.0, truth.shape), rng.uniform(0.0, 0.0999, truth.shape))
    prob[rng.random(truth.shape) < 0.01] = 1.0
    grid = OccupancyGrid(prob, RES)
    refined = HopfieldRefiner().refine(grid).prob > 0.5
    assert not np.any(truth & ~refined)


@settings(max_examples=80, deadline=None)
@given(
    rects=st.lists(
        st.tuples(st.floats(0.1, 2.5), st.floats(0.1, 2.5), st.floats(0.05, 0.25), st.floats(0.25, 1.5)),
        min_size=1,
        max_size=5,
    ),
    vertical=st.lists(st.booleans(), min_size=5, max_size=5),
    offset=st.tuples(st.floats(0.0, 0.5), st.floats(0.0, 0.5)),
)
def test_rasterized_rectangles_are_never_opened(rects, vertical, offset):
    """Axis-aligned walls 1-5 cells thick from grid.rasterize_rects, at every offset of the block grid
    (the map origin moves by up to one block)."""
    boxes = []
    for (x, y, t, length), v in zip(rects, vertical, strict=False):
        w, h = (t, length) if v else (length, t)
        boxes.append((x, y, x + w, y + h))
    ox, oy = offset
    truth = rasterize_rects(boxes, RES, (-ox, -oy, 3.0, 3.0)).prob > 0.5
    grid = OccupancyGrid(truth.astype(np.float32), RES, (-ox, -oy))
    refined = HopfieldRefiner().refine(grid).prob > 0.5
    assert not np.any(truth & ~refined)


@pytest.mark.parametrize("offset", range(10))
@pytest.mark.parametrize("thickness", [1, 2, 3])
def test_thin_walls_survive_at_every_block_offset_while_the_literal_method_erases_them(thickness, offset):
    truth = np.zeros((40, 40), dtype=bool)
    truth[10 + offset : 10 + offset + thickness, 3:37] = True
    grid = OccupancyGrid(truth.astype(np.float32), RES)
    safe = HopfieldRefiner().refine(grid).prob > 0.5
    literal = HopfieldRefiner(HopfieldParams(mode="literal")).refine(grid).prob > 0.5
    assert not np.any(truth & ~safe)
    if thickness <= 2:
        assert np.any(truth & ~literal)  # the unsafe method really opens it


def test_morphology_opening_erases_a_thin_wall():
    """The baseline is unsafe: that is what the table in docs/refinement.md shows."""
    truth = np.zeros((30, 30), dtype=bool)
    truth[14, 2:28] = True
    refined = MorphologyRefiner().refine(OccupancyGrid(truth.astype(np.float32), RES)).prob > 0.5
    assert not refined[14, 5:25].any()


def test_noise_speckles_never_remove_true_walls_and_holes_get_filled():
    rng = np.random.default_rng(11)
    truth_grid = rasterize_rects(
        [
            (0, 0, 6, 0.1),
            (0, 0, 0.1, 6),
            (0, 5.9, 6, 6),
            (5.9, 0, 6, 6),
            (2.0, 1.0, 2.1, 5.0),
            (3, 3, 4.5, 4.5),
        ],
        RES,
        (0, 0, 6, 6),
    )
    noisy = add_noise(truth_grid, PriorNoise(prob_sigma=0.02, speckles=0.02), rng)
    refined = HopfieldRefiner().refine(noisy).prob > 0.5
    truth = truth_grid.prob > 0.5
    assert not np.any(truth & ~refined)


def isolated_small_components(occupied: np.ndarray, max_cells: int, half_side: int) -> np.ndarray:
    """Oracle for the speckle rule, one component at a time: skimage's labels, and for each small
    component the union of the squares of ``half_side`` around its cells, built cell by cell."""
    labels = measure.label(occupied, connectivity=2)
    out = np.zeros_like(occupied)
    h, w = occupied.shape
    for region in measure.regionprops(labels):
        if region.area > max_cells:
            continue
        own = labels == region.label
        near = np.zeros_like(occupied)
        for r, c in region.coords:
            near[max(r - half_side, 0) : r + half_side + 1, max(c - half_side, 0) : c + half_side + 1] = True
        if not np.any(near & occupied & ~own):
            out |= own
    return out


@pytest.mark.parametrize("path", shared_map_yamls(), ids=lambda p: p.parent.name)
def test_shared_maps_keep_every_obstacle_but_isolated_speckles(path):
    grid = load_ros_map(path)
    r = HopfieldRefiner(robot=RobotGeometry()).refine_detailed(grid)
    speckle = isolated_small_components(r.thresholded, 1, int(np.ceil(0.5 / grid.resolution - 1e-9)))
    assert not np.any(r.thresholded & ~speckle & ~r.refined)
    # what was removed is isolated single cells the Hopfield map calls free, and nothing else
    assert np.array_equal(r.removed, speckle & ~r.hopfield)
    assert np.array_equal(r.thresholded & ~r.refined, r.removed)
    # what was added: Hopfield block cells with kept obstacles on 2 of their 4 edges, gaps <= 0.1 m
    # sharing an edge with a kept obstacle, then free components too small for the footprint
    kept = r.thresholded & ~r.removed
    touching = morphology.dilation(kept, footprint=morphology.disk(1)).astype(bool) & ~kept
    edges = sum(
        np.pad(kept, 1)[1 + dr : 1 + dr + kept.shape[0], 1 + dc : 1 + dc + kept.shape[1]].astype(int)
        for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1))
    )
    kept = kept | (r.hopfield & ~kept & (edges >= 2))
    k = int(np.floor(0.1 / grid.resolution + 1e-9)) + 1
    free = np.pad(~kept, k, mode="edge")
    covered = morphology.opening(free, footprint=np.ones((k, k), dtype=bool))[k:-k, k:-k].astype(bool)
    kept |= ~kept & ~covered & touching
    free_labels = measure.label(~kept, connectivity=1)
    free_sizes = np.bincount(free_labels.ravel())
    small_free = (free_sizes * grid.resolution**2 < 0.25)[free_labels] & (free_labels > 0)
    assert np.array_equal(r.refined, kept | small_free)


def test_holes_in_thin_walls_are_closed():
    truth = np.zeros((40, 40), dtype=bool)
    truth[20, 2:38] = True
    prior = truth.copy()
    prior[20, [8, 15, 16, 30]] = False  # one- and two-cell holes
    grid = OccupancyGrid(prior.astype(np.float32), RES)
    assert not np.any(truth & ~(HopfieldRefiner().refine(grid).prob > 0.5))
    open_gaps = HopfieldRefiner(HopfieldParams(gap_width=0.0)).refine(grid).prob > 0.5
    assert not open_gaps[20, 8] and not open_gaps[20, 30]


def test_a_cluster_of_small_blobs_is_kept_and_a_lone_one_removed():
    """Table legs 0.3 m apart are no speckles; a lone single cell 1 m from everything is. With the
    isolation test off, single cells beside the legs go too, and the legs (2 x 2 cells) still stay."""
    occ = np.zeros((80, 80), dtype=bool)
    legs = [(20, 20), (20, 26), (26, 20), (26, 26)]
    for r, c in legs:
        occ[r : r + 2, c : c + 2] = True
    occ[60, 60] = True
    grid = OccupancyGrid(occ.astype(np.float32), RES)
    kept = HopfieldRefiner().refine(grid).prob > 0.5
    assert all(kept[r, c] for r, c in legs) and not kept[60, 60]
    occ[23, 23] = True  # a single cell amid the legs
    grid = OccupancyGrid(occ.astype(np.float32), RES)
    assert (HopfieldRefiner().refine(grid).prob > 0.5)[23, 23]
    bare = HopfieldRefiner(HopfieldParams(speckle_isolation=0.0)).refine(grid).prob > 0.5
    assert all(bare[r : r + 2, c : c + 2].all() for r, c in legs) and not bare[23, 23] and not bare[60, 60]


@pytest.mark.parametrize("path", shared_map_yamls(), ids=lambda p: p.parent.name)
def test_shared_maps_without_speckle_removal_keep_every_thresholded_cell(path):
    grid = load_ros_map(path)
    refined = HopfieldRefiner(HopfieldParams(speckle_cells=0)).refine(grid).prob > 0.5
    assert not np.any(grid.occupied() & ~refined)
