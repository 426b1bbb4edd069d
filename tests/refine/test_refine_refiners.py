"""The three refiners through the registry: the MapRefiner contract, cleaning, parameters, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from gridnav_bullet import registry
from gridnav_bullet.errors import BadInput
from gridnav_bullet.grid import OccupancyGrid, rasterize_rects
from gridnav_bullet.interfaces import ComponentContext, MapRefiner, RobotGeometry
from gridnav_bullet.refine.hopfield import HopfieldParams, HopfieldRefiner

RES = 0.05


def ctx(half_extent=(0.25, 0.25)) -> ComponentContext:
    return ComponentContext(rng=np.random.default_rng(0), robot=RobotGeometry(half_extent=half_extent))


def room() -> OccupancyGrid:
    """A 4 m x 3 m room with 1-3 cell walls, a partition and a table, p in (0, 1)."""
    rects = [
        (0, 0, 4, 0.05),
        (0, 2.9, 4, 3),
        (0, 0, 0.15, 3),
        (3.9, 0, 4, 3),
        (2.0, 0, 2.1, 2.0),
        (0.6, 0.6, 1.3, 1.1),
    ]
    truth = rasterize_rects(rects, RES, (0, 0, 4, 3))
    rng = np.random.default_rng(5)
    prob = np.where(truth.prob > 0.5, rng.uniform(0.3, 1, truth.shape), rng.uniform(0, 0.05, truth.shape))
    return truth.with_prob(prob.astype(np.float32))


@pytest.mark.parametrize("name", registry.names("refiner"))
def test_every_refiner_returns_a_binary_map_of_the_same_geometry(name):
    refiner = registry.create("refiner", {"type": name}, ctx())
    assert isinstance(refiner, MapRefiner)
    grid = room()
    out = refiner.refine(grid)
    assert out.shape == grid.shape and out.resolution == grid.resolution and out.origin == grid.origin
    assert set(np.unique(out.prob).tolist()) <= {0.0, 1.0}


def test_threshold_is_the_papers_rule():
    grid = OccupancyGrid(np.array([[0.0, 0.0999, 0.1, 0.5, 1.0]], np.float32), RES)
    out = registry.create("refiner", {"type": "threshold"}, ctx()).refine(grid)
    assert out.prob.tolist() == [[0.0, 0.0, 1.0, 1.0, 1.0]]
    loose = registry.create("refiner", {"type": "threshold", "threshold": 0.6}, ctx()).refine(grid)
    assert loose.prob.tolist() == [[0.0, 0.0, 0.0, 0.0, 1.0]]


def test_unknown_is_occupied_as_in_the_paper():
    grid = OccupancyGrid(np.full((20, 20), 0.5, np.float32), RES)
    assert np.all(HopfieldRefiner().refine(grid).prob == 1.0)


def test_block_size_derives_from_robot_size_and_resolution():
    big = OccupancyGrid(np.zeros((60, 60), np.float32), RES)
    assert HopfieldRefiner().block_size(big) == 10
    assert HopfieldRefiner().block_size(OccupancyGrid(np.zeros((60, 60), np.float32), 0.03)) == 17
    wide = registry.create("refiner", {"type": "hopfield"}, ctx((0.4, 0.25)))
    assert wide.block_size(big) == 16
    fixed = registry.create("refiner", {"type": "hopfield", "block_size": 6}, ctx())
    assert fixed.block_size(big) == 6 and fixed.refine_detailed(big).block_size == 6


def test_isolated_speckles_are_removed_and_holes_inside_obstacles_filled():
    prob = np.zeros((80, 80), np.float32)
    rng = np.random.default_rng(2)
    cells = rng.choice(np.arange(5, 75, 5), size=(60, 2))  # >= 5 cells apart: isolated at 0.15 m
    block = np.zeros_like(prob, dtype=bool)
    block[30:55, 20:50] = True
    near_block = np.zeros_like(block)
    near_block[26:59, 16:54] = True
    cells = cells[~near_block[cells[:, 0], cells[:, 1]]]  # isolated: not touching the obstacle
    prob[cells[:, 0], cells[:, 1]] = 1.0
    prob[block] = 1.0
    holes = block & (rng.random(prob.shape) < 0.1)
    holes[30, :] = holes[54, :] = holes[:, 20] = holes[:, 49] = False  # holes inside, not on the rim
    prob[holes] = 0.0
    grid = OccupancyGrid(prob, RES)
    out = HopfieldRefiner(HopfieldParams(speckle_isolation=0.1)).refine(grid).prob > 0.5
    threshold = registry.create("refiner", {"type": "threshold"}, ctx()).refine(grid).prob > 0.5
    speckle = (prob > 0.5) & ~block
    assert speckle.any() and not out[speckle].any()  # every isolated speckle gone
    assert out[block].all()  # every hole inside the obstacle filled
    assert threshold[speckle].all() and not threshold[holes].any()


def test_literal_mode_is_the_block_patterns_alone():
    grid = room()
    literal = HopfieldRefiner(HopfieldParams(mode="literal")).refine_detailed(grid)
    assert np.array_equal(literal.refined, literal.hopfield)
    blocks = literal.refined.reshape(6, 10, 8, 10).transpose(0, 2, 1, 3).reshape(48, 100)
    assert np.all(np.isin(blocks.sum(axis=1), [0, 50, 100]))  # whole, half or empty blocks only


def test_disabling_the_cleaning_steps_leaves_hopfield_or_threshold():
    grid = room()
    cross = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]])
    sides = ndimage.convolve(grid.occupied().astype(int), cross, mode="constant")  # occupied edge-neighbours
    for block_sides in (1, 2):
        params = HopfieldParams(speckle_cells=0, hole_area=0.0, gap_width=0.0, block_sides=block_sides)
        r = HopfieldRefiner(params).refine_detailed(grid)
        assert not r.removed.any() and not r.filled.any()
        # the Hopfield blocks add only the free cells with thresholded obstacles on block_sides edges
        allowed = sides >= block_sides
        assert np.array_equal(r.refined, r.thresholded | (r.hopfield & allowed))
        assert (r.hopfield & ~r.thresholded & ~allowed).any()  # ... and the room has others


@pytest.mark.parametrize(
    ("kind", "params", "field"),
    [
        ("hopfield", {"block_size": 1}, "block_size"),
        ("hopfield", {"block_size": 0}, "block_size"),
        ("hopfield", {"threshold": 1.5}, "threshold"),
        ("hopfield", {"speckle_cells": 2}, "speckle_cells"),
        ("hopfield", {"speckle_cells": -1}, "speckle_cells"),
        ("hopfield", {"block_sides": 0}, "block_sides"),
        ("hopfield", {"block_sides": 5}, "block_sides"),
        ("hopfield", {"hole_area": -0.1}, "hole_area"),
        ("hopfield", {"gap_width": -0.1}, "gap_width"),
        ("hopfield", {"speckle_isolation": -0.1}, "speckle_isolation"),
        ("hopfield", {"mode": "fast"}, "mode"),
        ("hopfield", {"block_sise": 10}, "block_sise"),
        ("threshold", {"threshold": 0.0}, "threshold"),
        ("morphology", {"opening": 0}, "opening"),
        ("morphology", {"order": "sideways"}, "order"),
    ],
)
def test_bad_parameters_name_the_field(kind, params, field):
    with pytest.raises(BadInput) as err:
        registry.create("refiner", {"type": kind, **params}, ctx(), source="scene.yaml")
    assert err.value.field == f"refiner.{field}" and err.value.source == "scene.yaml"


def test_block_larger_than_the_map_is_bad_input():
    small = OccupancyGrid(np.zeros((8, 30), np.float32), RES)
    with pytest.raises(BadInput, match="larger than the 30 x 8 map") as err:
        HopfieldRefiner().refine(small)
    assert err.value.field == "block_size"
    with pytest.raises(BadInput, match="larger than"):
        HopfieldRefiner(HopfieldParams(block_size=40)).refine(
            OccupancyGrid(np.zeros((50, 30), np.float32), RES)
        )
    coarse = OccupancyGrid(np.zeros((30, 30), np.float32), 0.5)
    with pytest.raises(BadInput, match="below 2 cells"):
        HopfieldRefiner().refine(coarse)


@pytest.mark.parametrize("name", registry.names("refiner"))
def test_probabilities_outside_the_unit_interval_are_bad_input(name):
    grid = OccupancyGrid(np.zeros((30, 30), np.float32), RES)
    grid.prob[3, 3] = 1.5  # edited in place after the grid checked it
    with pytest.raises(BadInput, match="within \\[0, 1\\]") as err:
        registry.create("refiner", {"type": name}, ctx()).refine(grid)
    assert err.value.field == "prob"
    grid.prob[3, 3] = np.nan
    with pytest.raises(BadInput):
        registry.create("refiner", {"type": name}, ctx()).refine(grid)


def test_a_map_with_no_cells_is_bad_input():
    with pytest.raises(BadInput):
        OccupancyGrid(np.zeros((0, 5), np.float32), RES)


def test_morphology_cleans_speckles_and_holes_like_the_textbook():
    prob = np.zeros((40, 40), np.float32)
    prob[5, 5] = 1.0
    prob[20:35, 20:35] = 1.0
    prob[27, 27] = 0.0
    out = registry.create("refiner", {"type": "morphology"}, ctx()).refine(OccupancyGrid(prob, RES)).prob
    assert out[5, 5] == 0.0 and out[27, 27] == 1.0 and out[20:35, 20:35].all()
