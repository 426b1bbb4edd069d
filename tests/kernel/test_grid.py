"""OccupancyGrid: the world<->cell transform, derived fields, rasterization, and ROS map_server files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers.shared import shared_map_yamls
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from gridnav_bullet.errors import BadInput
from gridnav_bullet.grid import (
    UNKNOWN_P,
    OccupancyGrid,
    load_ros_map,
    merge_cells_to_rects,
    rasterize_rects,
    resample,
    save_ros_map,
)


def _write_map(tmp_path: Path, pixels: np.ndarray, **doc) -> Path:
    """A ROS map: pixels (rows top to bottom) as a PGM, and its YAML."""
    Image.fromarray(pixels.astype(np.uint8), mode="L").save(tmp_path / "m.pgm")
    meta = {
        "image": "m.pgm",
        "resolution": 0.1,
        "origin": [-1.0, 2.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        **doc,
    }
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(meta))
    return path


def test_image_orientation_and_origin(tmp_path):
    px = np.full((4, 6), 254, np.uint8)  # free
    px[0, 0] = 0  # black pixel in the TOP-LEFT corner of the image
    g = load_ros_map(_write_map(tmp_path, px))
    assert g.shape == (4, 6) and g.resolution == 0.1 and g.origin == (-1.0, 2.0)
    # the image's top row is the map's largest y: row index 3
    assert g.prob[3, 0] == 1.0 and g.prob.sum() == 1.0
    # that cell's centre in the world: x = -1 + 0.05, y = 2 + 3 * 0.1 + 0.05
    np.testing.assert_allclose(g.cell_to_world(np.array([3, 0])), [-0.95, 2.35])
    assert not g.is_free(-0.95, 2.35) and g.is_free(-0.95, 2.05)


def test_thresholds_trinary_scale_raw_and_negate(tmp_path):
    # p = (255 - v) / 255: v=0 -> 1.0 (occupied), v=255 -> 0 (free), v=150 -> 0.41 (between: unknown)
    px = np.array([[0, 150, 255]], np.uint8)
    tri = load_ros_map(_write_map(tmp_path, px))
    np.testing.assert_allclose(tri.prob[0], [1.0, UNKNOWN_P, 0.0])
    scale = load_ros_map(_write_map(tmp_path, px, mode="scale"))
    p_mid = (255 - 150) / 255
    np.testing.assert_allclose(scale.prob[0], [1.0, (p_mid - 0.196) / (0.65 - 0.196), 0.0], rtol=1e-6)
    raw = load_ros_map(_write_map(tmp_path, px, mode="raw"))
    np.testing.assert_allclose(raw.prob[0], px[0] / 255.0, rtol=1e-6)
    neg = load_ros_map(_write_map(tmp_path, px, negate=1))  # p = v / 255: black is free
    np.testing.assert_allclose(neg.prob[0], [0.0, UNKNOWN_P, 1.0])


def test_transparent_pixels_are_unknown(tmp_path):
    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[..., 3] = 255
    rgba[0, 1, 3] = 0  # transparent
    rgba[1, :, :3] = 255  # white = free
    Image.fromarray(rgba, mode="RGBA").save(tmp_path / "m.png")
    g = load_ros_map(_write_map(tmp_path, np.zeros((1, 1)), image="m.png"))
    assert g.prob[1, 1] == UNKNOWN_P  # image row 0 is map row 1
    assert g.prob[1, 0] == 1.0 and g.prob[0, 0] == 0.0


def test_save_and_load_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    prob = (rng.random((30, 40)) < 0.2).astype(np.float32)
    g = OccupancyGrid(prob, 0.05, (1.5, -2.0))
    back = load_ros_map(save_ros_map(g, tmp_path / "out.yaml"))
    assert back.origin == g.origin and back.resolution == g.resolution
    np.testing.assert_array_equal(back.prob, g.prob)


@pytest.mark.parametrize(
    "doc,field",
    [
        ({"resolution": -0.05}, "resolution"),
        ({"resolution": float("nan")}, "resolution"),
        ({"free_thresh": 0.9}, "free_thresh"),
        ({"negate": 3}, "negate"),
        ({"mode": "fancy"}, "mode"),
        ({"origin": [0, 0, 1.0]}, "origin"),
        ({"image": "missing.pgm"}, "image"),
    ],
)
def test_bad_map_files_name_the_field(tmp_path, doc, field):
    with pytest.raises(BadInput) as info:
        load_ros_map(_write_map(tmp_path, np.zeros((2, 2)), **doc))
    assert info.value.field == field and info.value.source.endswith("m.yaml")


def test_an_image_that_is_not_an_image(tmp_path):
    path = _write_map(tmp_path, np.zeros((2, 2)))
    (tmp_path / "m.pgm").write_bytes(b"not an image at all")
    with pytest.raises(BadInput) as info:
        load_ros_map(path)
    assert info.value.field == "image"


@pytest.mark.parametrize("path", shared_map_yamls(), ids=lambda p: p.parent.name)
def test_shared_maps_load_with_their_published_geometry(path):
    meta = yaml.safe_load(path.read_text())
    g = load_ros_map(path)
    with Image.open(path.parent / meta["image"]) as im:
        w, h = im.size
    assert g.shape == (h, w)
    assert g.origin == (float(meta["origin"][0]), float(meta["origin"][1]))
    assert 0.0 < g.occupied(0.65).mean() < 0.5  # some walls, mostly not wall


def test_world_cell_transform_and_bounds():
    g = OccupancyGrid(np.zeros((10, 20)), 0.5, (-5.0, 1.0))
    rc = np.array([[0, 0], [9, 19], [3, 7]])
    np.testing.assert_array_equal(g.world_to_cell(g.cell_to_world(rc)), rc)
    outside = g.world_to_cell(np.array([[-5.1, 1.2], [5.0, 1.2], [0.0, 0.9], [0.0, 6.0]]))
    assert not g.in_bounds(outside).any()  # negative indices are out of bounds, never wrapped
    assert g.extent == (-5.0, 5.0, 1.0, 6.0)


def test_distance_field_against_brute_force():
    rng = np.random.default_rng(3)
    occ = rng.random((25, 30)) < 0.05
    g = OccupancyGrid(occ.astype(np.float32), 0.1)
    d = g.distance_field()
    rr, cc = np.mgrid[0:25, 0:30]
    orr, occ_c = np.nonzero(occ)
    # border counts as occupied: the virtual ring of cells just outside the map
    ring = [(r, c) for r in range(-1, 26) for c in (-1, 30)] + [
        (r, c) for c in range(-1, 31) for r in (-1, 25)
    ]
    obs = np.array(list(zip(orr, occ_c, strict=True)) + ring, dtype=float)
    brute = np.sqrt(((rr[..., None] - obs[:, 0]) ** 2 + (cc[..., None] - obs[:, 1]) ** 2).min(axis=-1)) * 0.1
    np.testing.assert_allclose(d, brute, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(0, 4), st.floats(0, 3), st.floats(0.01, 1.5), st.floats(0.01, 1.5)),
        min_size=1,
        max_size=5,
    )
)
def test_rasterized_rectangles_cover_the_rectangles(rects):
    boxes = [(x, y, x + w, y + h) for x, y, w, h in rects]
    g = rasterize_rects(boxes, 0.1, (0.0, 0.0, 6.0, 5.0))
    # every point inside a rectangle (and inside the map) falls in an occupied cell
    rng = np.random.default_rng(1)
    for x0, y0, x1, y1 in boxes:
        pts = np.column_stack([rng.uniform(x0, x1, 50), rng.uniform(y0, y1, 50)])
        pts = pts[(pts[:, 0] < 6.0) & (pts[:, 1] < 5.0)]
        rc = g.world_to_cell(pts)
        assert g.prob[rc[:, 0], rc[:, 1]].min() == 1.0
    # and merging the occupied cells back into rectangles covers exactly those cells
    occ = g.occupied()
    cover = np.zeros_like(occ)
    for r0, c0, r1, c1 in merge_cells_to_rects(occ):
        assert not cover[r0:r1, c0:c1].any()  # no overlaps
        cover[r0:r1, c0:c1] = True
    np.testing.assert_array_equal(cover, occ)


def test_resample_keeps_every_obstacle_when_coarser():
    prob = np.zeros((40, 40), np.float32)
    prob[7, 13] = 1.0  # a single fine cell
    g = OccupancyGrid(prob, 0.05)
    coarse = resample(g, 0.2)
    assert coarse.shape == (10, 10)
    assert coarse.prob.sum() == 1.0 and coarse.prob[1, 3] == 1.0  # fine (7, 13) at 0.05 m lies in (1, 3)
    x, y = g.cell_to_world(np.array([7, 13]))
    assert not coarse.is_free(x, y)


def test_grid_rejects_bad_values():
    with pytest.raises(BadInput):
        OccupancyGrid(np.zeros((0, 3)), 0.1)
    with pytest.raises(BadInput):
        OccupancyGrid(np.full((2, 2), 1.5), 0.1)
    with pytest.raises(BadInput):
        OccupancyGrid(np.zeros((2, 2)), 0.0)
