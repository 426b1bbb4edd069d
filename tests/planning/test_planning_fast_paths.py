"""The planners' fast paths against slow, independent oracles: the lattice's precomputed children (inner
children read off the outer segment's running minimum), the bordered clearance lookup, the CSR grid graph,
block maxima, the restricted lower bound and the pruned exact obstacle distances of node inflation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.planning import assert_valid, make_planner, rooms_map
from scipy.sparse.csgraph import connected_components

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import rasterize_rects
from gridnav_bullet.planning.children import ChildTable, PaddedField, sample_distances
from gridnav_bullet.planning.fields import (
    _MOVES16,
    ClearanceLookup,
    GoalDistance,
    block_max,
    coarse_free,
    components16,
    grid_graph,
    obstacle_distance,
)
from gridnav_bullet.planning.inflation import segment_obstacle_distance


def test_sample_distances_hit_every_radius_within_the_spacing() -> None:
    dist, index = sample_distances(np.array([0.5, 1.0, 1.7]), 0.025)
    assert dist[0] == 0.0 and dist[-1] == pytest.approx(1.7)
    np.testing.assert_allclose(dist[index], [0.5, 1.0, 1.7])
    assert np.all(np.diff(dist) > 0.0) and np.max(np.diff(dist)) <= 0.025 + 1e-12


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.9])
def test_child_validity_matches_sampling_each_child_alone(heading: float) -> None:
    grid = rooms_map(0.9)
    lookup = ClearanceLookup.of(grid, border=30)
    padded = PaddedField.of(lookup, 1.0)
    spacing = 0.025
    delta = np.deg2rad(np.arange(-45.0, 45.1, 7.5))
    table = ChildTable.build(delta, np.array([0.5, 1.0]), math.radians(7.5), spacing)
    fan = table.fan(heading, grid.resolution)
    rng = np.random.default_rng(5)
    seen = set()
    for x, y in rng.uniform(0.4, 9.6, size=(60, 2)):
        cell = padded.cell_of(x, y)
        vals = padded.at(cell, fan.sample_cells)
        np.testing.assert_allclose(vals, lookup(fan.sample_xy + (x, y)))  # same cells as the plain lookup
        fast = table.valid(vals, 0.35, 0.45)
        # oracle: each child on its own, its segment sampled at most `spacing` apart from the parent
        for k in range(len(table.turn)):
            ang = heading + table.turn[k]
            r = table.dist[k]
            t = np.linspace(0.0, r, int(math.ceil(r / spacing)) + 1)
            pts = np.stack([x + t * math.cos(ang), y + t * math.sin(ang)], axis=-1)
            v = lookup(pts)
            expect = bool(np.all(v >= 0.35) and v[-1] >= 0.45)
            assert fast[k] == expect, (x, y, k)
            seen.add(expect)
    assert seen == {True, False}


def test_bordered_lookup_matches_the_grid_and_reads_zero_off_the_map() -> None:
    grid = rooms_map(1.0)
    lookup = ClearanceLookup.of(grid, border=3)
    rng = np.random.default_rng(2)
    inside = rng.uniform(0.0, 9.999, size=(500, 2))
    np.testing.assert_allclose(lookup(inside), grid.clearance_at(inside))
    outside = np.array(
        [[-0.01, 5.0], [5.0, 10.01], [1e300, 2.0], [-np.inf, 1.0], [np.nan, 3.0], [3.0, np.nan]]
    )
    np.testing.assert_array_equal(lookup(outside), 0.0)


@pytest.mark.parametrize("seed", range(6))
def test_components16_match_the_graph(seed: int) -> None:
    free = np.random.default_rng(seed).random((23, 17)) < 0.45
    _, comp = connected_components(grid_graph(free, _MOVES16, 1.0), directed=False)
    labels = components16(free)
    cells = np.flatnonzero(free)
    same_graph = comp[cells][:, None] == comp[cells][None, :]
    same_labels = labels.ravel()[cells][:, None] == labels.ravel()[cells][None, :]
    np.testing.assert_array_equal(same_labels, same_graph)
    assert np.all(labels[~free] == 0)


def test_grid_graph_matches_a_dense_oracle() -> None:
    rng = np.random.default_rng(4)
    free = rng.random((9, 11)) < 0.7
    graph = grid_graph(free, _MOVES16, 0.2).toarray()
    h, w = free.shape
    dense = np.zeros((h * w, h * w))
    for r in range(h):
        for c in range(w):
            for dr, dc in _MOVES16:
                rr, cc = r + dr, c + dc
                if free[r, c] and 0 <= rr < h and 0 <= cc < w and free[rr, cc]:
                    dense[r * w + c, rr * w + cc] = 0.2 * math.hypot(dr, dc)
    np.testing.assert_allclose(graph, dense)


@pytest.mark.parametrize("shape", [(8, 8), (9, 13), (1, 5)])
def test_block_max_matches_a_loop(shape: tuple[int, int]) -> None:
    field = np.random.default_rng(1).random(shape)
    got = block_max(field, 4)
    for i in range(got.shape[0]):
        for j in range(got.shape[1]):
            assert got[i, j] == field[4 * i : 4 * i + 4, 4 * j : 4 * j + 4].max()


def test_restricted_bound_is_admissible_and_cuts_off_a_door_too_narrow() -> None:
    grid = rooms_map(0.8)  # 0.8 m doorways: a 0.5 m clearance cannot pass them, 0.35 m can
    goal, start = (8.5, 8.3), np.array([[1.5, 1.5]])
    loose = GoalDistance.build(grid, goal, 0.35, 0.2)
    free, _ = coarse_free(grid, goal, 0.5, 0.2)
    restricted = loose.restricted(free)
    exact = GoalDistance.build(grid, goal, 0.5, 0.2)
    assert np.isfinite(loose(start)).all()
    assert np.isinf(restricted(start)).all() and np.isinf(exact(start)).all()
    ok = np.isfinite(exact.dist)
    assert np.all(np.isfinite(restricted.dist[ok])), "no cell the exact bound reaches is cut off"
    assert np.all(restricted.dist[ok] <= exact.dist[ok] + 1e-9), "never above the exact bound"


def test_pruned_obstacle_distances_equal_the_full_window() -> None:
    grid = rasterize_rects([(1.0, 1.0, 1.5, 3.0), (2.6, 0.0, 2.7, 2.0)], 0.05, (0.0, 0.0, 4.0, 4.0))
    rng = np.random.default_rng(8)
    cap, spacing = 0.8, 0.025
    for _ in range(20):
        xy = np.cumsum(rng.uniform(-0.7, 0.7, size=(rng.integers(2, 12), 2)), axis=0) + rng.uniform(
            0.5, 3.5, 2
        )
        got = segment_obstacle_distance(grid, xy, spacing, cap)
        expect = [obstacle_distance(grid, xy[:1], cap)[0]]
        for a, b in zip(xy[:-1], xy[1:], strict=True):
            n = max(2, int(np.ceil(np.hypot(*(b - a)) / spacing)) + 1)
            expect.append(obstacle_distance(grid, a + np.linspace(0, 1, n)[:, None] * (b - a), cap).min())
        np.testing.assert_allclose(got, expect, rtol=0, atol=1e-12)


@pytest.mark.parametrize(("theta_m", "precisions"), [(50.0, (1.0, 0.6)), (45.0, (0.3,))])
def test_lattices_whose_headings_do_not_close_the_circle_keep_the_invariants(theta_m, precisions) -> None:
    # theta_m 50 deg at P = 1 gives 12.5 deg steps (28.8 per turn): heading indices are not taken modulo
    grid = rooms_map(1.2)
    start, goal = Pose2(1.5, 1.5, 0.4), Pose2(8.5, 8.3)
    path = make_planner("lattice", theta_m=theta_m, precisions=list(precisions)).plan(grid, start, goal)
    assert_valid(grid, path, start, goal)
