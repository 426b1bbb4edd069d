"""The outdated prior map (free-standing furniture moved or missing) and the ``localizer.preset`` key."""

from __future__ import annotations

import numpy as np
import pytest

from gridnav_bullet.errors import BadInput
from gridnav_bullet.grid import OccupancyGrid
from gridnav_bullet.scene import LOCALIZER_PRESETS, load_scene, scene_from_dict
from gridnav_bullet.scene.prior import PriorNoise, add_noise, furniture_pieces


def furnished_room() -> OccupancyGrid:
    """4 m x 4 m of 0.1 m cells: walls on the border, a 0.5 x 0.5 m table in the middle, a 0.3 x 0.3 m
    box joined to the west wall (part of the wall), and a single-cell speck (below the minimum area)."""
    prob = np.zeros((40, 40), dtype=np.float32)
    prob[0, :] = prob[-1, :] = prob[:, 0] = prob[:, -1] = 1.0
    prob[18:23, 18:23] = 1.0  # table: 25 cells = 0.25 m^2
    prob[5:8, 1:4] = 1.0  # box on the west wall
    prob[30, 30] = 1.0  # speck: 0.01 m^2
    return OccupancyGrid(prob, 0.1)


def test_only_free_standing_pieces_of_the_size_range_are_furniture() -> None:
    occ = furnished_room().occupied()
    pieces = furniture_pieces(occ, min_cells=10, max_cells=400)
    assert len(pieces) == 1
    rows, cols, mask = pieces[0]
    assert (rows.start, rows.stop, cols.start, cols.stop) == (18, 23, 18, 23) and mask.sum() == 25
    assert len(furniture_pieces(occ, min_cells=1, max_cells=400)) == 2  # the speck too


def test_furniture_is_shifted_by_the_given_distance() -> None:
    grid = furnished_room()
    moved = add_noise(grid, PriorNoise(furniture_shift=0.5), np.random.default_rng(0)).occupied()
    before = grid.occupied()
    # the walls, the wall-joined box and the speck stay; the table left its place
    assert (moved[0] & before[0]).all() and moved[5:8, 1:4].all() and moved[30, 30]
    assert not moved[18:23, 18:23].all()
    table = furniture_pieces(moved, 10, 400)
    assert len(table) == 1 and table[0][2].sum() == 25  # the same piece, whole
    r, c = table[0][0].start - 18, table[0][1].start - 18
    assert np.hypot(r, c) * 0.1 == pytest.approx(0.5, abs=0.071)  # 0.5 m, rounded to cells


def test_missing_furniture_is_left_out_and_nothing_else_changes() -> None:
    grid = furnished_room()
    gone = add_noise(grid, PriorNoise(furniture_missing=1.0), np.random.default_rng(0)).occupied()
    expected = grid.occupied().copy()
    expected[18:23, 18:23] = False
    np.testing.assert_array_equal(gone, expected)


def test_no_furniture_keys_no_change_and_deterministic() -> None:
    grid = furnished_room()
    noise = PriorNoise(prob_sigma=0.05)
    a = add_noise(grid, noise, np.random.default_rng(3))
    # an outdated-map noise with a zero share and zero shift is the same noise: no extra draws
    b = add_noise(grid, PriorNoise(prob_sigma=0.05, furniture_missing=0.0), np.random.default_rng(3))
    np.testing.assert_array_equal(a.prob, b.prob)
    moved = PriorNoise(prob_sigma=0.05, furniture_shift=0.4, furniture_missing=0.5)
    c = add_noise(grid, moved, np.random.default_rng(3))
    d = add_noise(grid, moved, np.random.default_rng(3))
    np.testing.assert_array_equal(c.prob, d.prob)


def test_degraded_preset_expands_into_the_scene_sections() -> None:
    plain, degraded = load_scene("scene1"), load_scene("scene1", ["localizer.preset=degraded"])
    preset = LOCALIZER_PRESETS["degraded"]
    loc = degraded.component("localizer")
    assert "preset" not in loc  # the resolved scene (and the log) holds the values
    for key, value in preset["localizer"].items():
        assert loc[key] == value
    assert degraded.data["robot"]["drive"] == preset["robot"]["drive"]
    # the scene file's own prior noise is kept, the preset's furniture keys added
    noise = degraded.data["prior"]["noise"]
    assert noise["prob_sigma"] == plain.data["prior"]["noise"]["prob_sigma"]
    assert noise["furniture_shift"] == preset["prior"]["noise"]["furniture_shift"]
    assert (degraded.prior_map().prob != plain.prior_map().prob).any()
    # the resolved scene rebuilds to the same thing (what gridnav relocalize does with a log)
    again = scene_from_dict(degraded.data)
    assert again.component("localizer") == loc and again.data["prior"] == degraded.data["prior"]


def test_scene_values_win_over_the_preset() -> None:
    s = load_scene("scene1", ["localizer.preset=degraded", "localizer.particles=300"])
    assert s.component("localizer")["particles"] == 300
    assert s.component("localizer")["max_beams"] == LOCALIZER_PRESETS["degraded"]["localizer"]["max_beams"]


@pytest.mark.parametrize(
    ("sets", "message"),
    [
        (["localizer.preset=degradd"], "unknown preset 'degradd'; available: degraded"),
        (["localizer.type=noisy", "localizer.preset=degraded"], "is a particle_filter preset"),
    ],
)
def test_bad_presets_name_the_field(sets: list[str], message: str) -> None:
    with pytest.raises(BadInput) as exc:
        load_scene("scene1", sets)
    assert exc.value.field == "localizer.preset" and message in exc.value.message
