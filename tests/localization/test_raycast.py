"""The numpy ray caster against analytic distances (a room with a box) and a fine-marching oracle."""

from __future__ import annotations

import numpy as np
import pytest

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid, rasterize_rects
from gridnav_bullet.localization.raycast import cast_rays, synthesize_scan

RES = 0.05
INNER = (0.2, 0.2, 5.8, 3.8)  # free interior of the room (x0, y0, x1, y1), on cell boundaries
BOX = (2.0, 1.5, 3.0, 2.5)


def room() -> OccupancyGrid:
    walls = [(0, 0, 6, 0.2), (0, 3.8, 6, 4), (0, 0, 0.2, 4), (5.8, 0, 6, 4), BOX]
    return rasterize_rects(walls, RES, (0.0, 0.0, 6.0, 4.0))


def slab_entry(o: np.ndarray, d: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """Distance along unit direction d from o to where the ray ENTERS box (inf when it misses)."""
    lo, hi = np.array(box[:2]), np.array(box[2:])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - o) / d, (hi - o) / d
    t_near = np.nanmax(np.minimum(t1, t2), axis=-1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=-1)
    return np.where((t_near <= t_far) & (t_far >= 0), np.maximum(t_near, 0.0), np.inf)


def slab_exit(o: np.ndarray, d: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """Distance from o (inside box) along d to where the ray leaves it."""
    lo, hi = np.array(box[:2]), np.array(box[2:])
    with np.errstate(divide="ignore"):
        t = np.where(d > 0, (hi - o) / d, np.where(d < 0, (lo - o) / d, np.inf))
    return t.min(axis=-1)


def test_ranges_match_analytic_room_with_box() -> None:
    grid = room()
    rng = np.random.default_rng(3)
    # origins inside the room, outside the box; random and axis-aligned directions
    o = rng.uniform([0.3, 0.3], [5.7, 3.7], size=(400, 2))
    o = o[
        ~(
            (o[:, 0] > BOX[0] - 0.05)
            & (o[:, 0] < BOX[2] + 0.05)
            & (o[:, 1] > BOX[1] - 0.05)
            & (o[:, 1] < BOX[3] + 0.05)
        )
    ]
    a = np.concatenate(
        [
            rng.uniform(-np.pi, np.pi, o.shape[0] // 2),
            rng.choice([0, np.pi / 2, np.pi, -np.pi / 2], o.shape[0] - o.shape[0] // 2),
        ]
    )
    d = np.stack([np.cos(a), np.sin(a)], axis=-1)
    expected = np.minimum(slab_exit(o, d, INNER), slab_entry(o, d, BOX))
    got = cast_rays(grid, o, a, range_max=10.0)
    np.testing.assert_allclose(got, expected, atol=1e-9)


def test_fine_marching_oracle_on_speckled_map() -> None:
    rng = np.random.default_rng(11)
    prob = (rng.random((40, 50)) < 0.08).astype(np.float32)
    grid = OccupancyGrid(prob, 0.1, (-1.0, 2.0))
    o = rng.uniform([-0.9, 2.1], [3.9, 5.9], size=(200, 2))
    keep = ~grid.occupied()[tuple(grid.world_to_cell(o).T)]
    o = o[keep]
    a = rng.uniform(-np.pi, np.pi, o.shape[0])
    got = cast_rays(grid, o, a, range_max=3.0)
    step = 1e-4
    t = np.arange(0.0, 3.0 + step, step)
    pts = o[:, None, :] + t[None, :, None] * np.stack([np.cos(a), np.sin(a)], -1)[:, None, :]
    rc = grid.world_to_cell(pts)
    inside = grid.in_bounds(rc)
    occ = np.zeros(inside.shape, bool)
    occ[inside] = grid.occupied()[rc[inside][:, 0], rc[inside][:, 1]]
    # the first sample in an occupied cell, unless the ray left the map before
    first_hit = np.where(occ.any(1), occ.argmax(1), t.size)
    first_out = np.where((~inside).any(1), (~inside).argmax(1), t.size)
    oracle = np.where(first_hit < first_out, t[np.minimum(first_hit, t.size - 1)], np.inf)
    finite = np.isfinite(oracle)
    assert finite.sum() > 50 and (~finite).sum() > 5
    np.testing.assert_array_equal(np.isfinite(got), finite)
    assert np.all(got[finite] <= oracle[finite] + 1e-9)
    assert np.all(got[finite] >= oracle[finite] - step - 1e-9)


def test_no_return_cases_and_start_inside_wall() -> None:
    grid = room()
    # out of range: 1 m to the wall face at x = 0.2, range_max 0.5 m
    assert cast_rays(grid, [[1.2, 1.0]], [np.pi], range_max=0.5)[0] == np.inf
    # exactly at range_max counts as a return
    assert cast_rays(grid, [[0.7, 1.0]], [np.pi], range_max=0.5)[0] == pytest.approx(0.5)
    # leaves the map through a gap: an all-free map has no returns
    free = OccupancyGrid(np.zeros((10, 10), np.float32), 0.1)
    assert np.all(np.isinf(cast_rays(free, [[0.5, 0.5]] * 4, [0, 1, 2, 3], range_max=5.0)))
    # origin off the map, and origin inside a wall
    assert cast_rays(grid, [[-1.0, 1.0]], [0.0], range_max=5.0)[0] == np.inf
    assert cast_rays(grid, [[0.1, 1.0]], [0.0], range_max=5.0)[0] == 0.0


def test_synthesize_scan_uses_sensor_pose_and_frames() -> None:
    grid = room()
    pose = Pose2(2.5, 1.0, np.pi / 2)  # facing +y, 0.5 m below the box
    mount = Pose2(0.1, 0.0, 0.0)  # laser 0.1 m ahead of base_link
    scan = synthesize_scan(
        grid, pose, np.array([0.0, np.pi / 2, -np.pi / 2]), range_max=8.0, sensor_pose=mount
    )
    # laser at (2.5, 1.1): forward hits the box bottom at y = 1.5; left (-x) the wall at x = 0.2; right 5.8
    np.testing.assert_allclose(scan.ranges, [0.4, 2.3, 3.3], atol=1e-9)
    # end points land on the walls in the map frame
    pts = scan.points_in_map(pose)
    np.testing.assert_allclose(pts, [[2.5, 1.5], [0.2, 1.1], [5.8, 1.1]], atol=1e-9)
