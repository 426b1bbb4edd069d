"""The office generator: deterministic from the seed, and every office is valid (reachable for the 0.5 m robot,
doors of realistic widths, start and goal in different rooms), checked on the SCENE's truth map with an
independent connectivity oracle (scipy.sparse.csgraph instead of the generator's ndimage.label)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from gridnav_bullet.errors import BadInput
from gridnav_bullet.scene import scene_from_dict
from gridnav_bullet.scene.field import (
    FieldParams,
    bottleneck,
    clearance_map,
    connected_at,
    field_layout,
    field_scene,
    parse_field_ref,
)
from gridnav_bullet.scene.office import OfficeParams, office, office_layout, parse_office_ref
from gridnav_bullet.scene.refs import load_scene_ref

PARAMS = OfficeParams()


def _components(mask: np.ndarray) -> np.ndarray:
    """(H, W) int component labels of the True cells of mask, 8-connected, via a sparse graph (-1 elsewhere)."""
    h, w = mask.shape
    padded = np.pad(mask, 1)
    index = np.pad(np.arange(h * w).reshape(h, w), 1, constant_values=-1)
    core = (slice(1, h + 1), slice(1, w + 1))
    rows, cols = [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        shifted = (slice(1 + dr, h + 1 + dr), slice(1 + dc, w + 1 + dc))
        both = padded[core] & padded[shifted]
        rows.append(index[core][both])
        cols.append(index[shifted][both])
    r, c = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(r)), (r, c)), shape=(h * w, h * w))
    _, labels = connected_components(graph, directed=False)
    return np.where(mask.ravel(), labels, -1).reshape(h, w)


def _check_valid(seed: int) -> None:
    layout = office_layout(seed)
    scene = scene_from_dict(office(seed), ["stack=baseline"])
    truth = scene.truth_map()
    res = truth.resolution
    dist = truth.distance_field(threshold=0.5)
    # doors: widths in the drawn range, and the wall really has a gap of that width
    assert layout.doors
    for door in layout.doors:
        assert PARAMS.door_width[0] - 1e-3 <= door.width <= PARAMS.door_width[1] + 1e-3
        x0, y0, x1, y1 = door.rect
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
        c = float(truth.clearance_at(centre, threshold=0.5))
        assert door.width / 2 - 1.5 * res <= c <= door.width / 2 + res, (seed, door, c)
    # start and goal: in different rooms, inside them, with the endpoint clearance
    assert layout.start_room != layout.goal_room
    assert layout.room_of(*layout.start[:2]) == layout.start_room
    assert layout.room_of(*layout.goal) == layout.goal_room
    for xy in (layout.start[:2], layout.goal):
        assert float(truth.clearance_at(np.array(xy), threshold=0.5)) >= PARAMS.endpoint_clearance - 1e-9
    # reachable at the validity clearance, by the independent oracle
    labels = _components(dist >= PARAMS.clearance)
    rs, cs = truth.world_to_cell(np.array(layout.start[:2]))
    rg, cg = truth.world_to_cell(np.array(layout.goal))
    assert labels[rs, cs] >= 0 and labels[rs, cs] == labels[rg, cg], seed


def test_oracle_separates_rooms() -> None:
    mask = np.zeros((5, 7), bool)
    mask[:, :3] = True
    mask[:, 4:] = True
    lab = _components(mask)
    assert lab[0, 0] == lab[4, 2] != lab[0, 6] == lab[4, 4] and lab[0, 3] == -1
    mask[2, 3] = True
    assert _components(mask)[0, 0] == _components(mask)[0, 6]


@pytest.mark.parametrize("seed", range(0, 24))
def test_offices_are_valid_over_a_seed_range(seed: int) -> None:
    _check_valid(seed)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(min_value=0, max_value=10**9))
def test_offices_are_valid_for_any_seed(seed: int) -> None:
    _check_valid(seed)


def test_same_seed_same_office_and_seeds_differ() -> None:
    assert office(7) == office(7)
    assert office_layout(7).walls == office_layout(7).walls
    scenes = [office(s) for s in range(8)]
    walls = {tuple(map(tuple, d["world"]["walls"])) for d in scenes}
    assert len(walls) == 8
    assert {d["name"] for d in scenes} == {f"office{s}" for s in range(8)}


def test_both_corridor_counts_occur_and_can_be_forced() -> None:
    counts = {len(office_layout(s).corridors) for s in range(12)}
    assert counts == {1, 2}
    assert all(len(office_layout(s, corridors=2).corridors) == 2 for s in range(3))
    assert all(len(office_layout(s, corridors=1).corridors) == 1 for s in range(3))


def test_unknown_furniture_is_missing_from_the_prior_only() -> None:
    d = office(3, unknown_share=1.0, prior_noise={})
    assert d["world"]["obstacles"] and all(o["known"] is False for o in d["world"]["obstacles"])
    scene = scene_from_dict(d, ["stack=baseline"])
    truth, prior = scene.truth_map(), scene.prior_map()
    extra = (truth.prob > 0.5) & ~(prior.prob > 0.5)
    assert extra.any() and not ((prior.prob > 0.5) & ~(truth.prob > 0.5)).any()


def test_size_parameter_scales_the_floor() -> None:
    d = office(1, size=(26.0, 16.0))
    assert d["world"]["bounds"] == [0.0, 0.0, 26.0, 16.0]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"door_width": (1.5, 0.8)}, "door_width"),
        ({"size": (6.0, 6.0)}, "size"),
        ({"corridors": 3}, "corridors"),
        ({"doors": 2}, "doors"),
        ({"unknown_share": 1.5}, "unknown_share"),
    ],
)
def test_bad_parameters_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(BadInput) as err:
        office(0, **kwargs)
    assert err.value.field == field and err.value.source == "office"


def test_bad_seeds_and_references() -> None:
    with pytest.raises(BadInput, match="seed"):
        office(-1)
    assert parse_office_ref("office:12") == 12 and parse_office_ref("scene1") is None
    with pytest.raises(BadInput, match="office:<seed>"):
        parse_office_ref("office:x")
    scene = load_scene_ref("office:4", ["stack=baseline"])
    assert scene.name == "office4" and scene.body.stack == "baseline"


# --- cluttered fields (field:<seed>) -------------------------------------------------------------------------

FIELD = FieldParams()


def _check_field(seed: int) -> None:
    layout = field_layout(seed)
    scene = scene_from_dict(field_scene(seed), ["stack=baseline"])
    p = FIELD
    cx0, cy0, cx1, cy1 = layout.corridor
    assert p.corridor_width[0] - 1e-3 <= cy1 - cy0 <= p.corridor_width[1] + 1e-3
    # posts: small boxes inside the field part of the corridor, rows whose gaps are drawn 0.6-1.2 m
    assert layout.posts and len(scene.body.world.obstacles) == len(layout.posts)
    for x0, y0, x1, y1 in layout.posts:
        for edge in (x1 - x0, y1 - y0):
            assert p.post_size[0] - 1e-3 <= edge <= p.post_size[1] + 1e-3
        assert cx0 + p.start_depth <= x0 and x1 <= cx1 - p.exit_depth and cy0 < y0 and y1 < cy1
    for gaps in layout.row_gaps:
        assert min(gaps) >= p.gap[0] - 2e-3
        assert all(g <= p.gap[1] + 2e-3 for g in gaps[:-1])  # the last gap runs to the wall
        assert p.gap[0] - 2e-3 <= min(gaps) <= p.gap[1] + 2e-3
    # the start inside the corridor before the field, the goal in the hall beyond the lidar's range
    sx, sy, _ = layout.start
    assert cx0 < sx < cx0 + p.start_depth and cy0 + 0.5 < sy < cy1 - 0.5
    gx, gy = layout.goal
    hx0, hy0, hx1, hy1 = layout.hall
    assert min(gx - hx0, hx1 - gx, gy - hy0, hy1 - gy) > 8.0
    # passable for the body: start and goal connected at the body's inradius + 5 cm on the SCENE's truth
    # map with the grid's distance field and a csgraph flood fill (not the generator's edt + ndimage.label)
    truth = scene.truth_map()
    dist = truth.distance_field(threshold=0.5)
    labels = _components(dist >= 0.30 - truth.resolution)
    (sr, sc), (gr, gc) = truth.world_to_cell(np.array([[sx, sy], [gx, gy]]))
    assert labels[sr, sc] >= 0 and labels[sr, sc] == labels[gr, gc], seed
    assert 0.30 - truth.resolution <= layout.bottleneck <= 0.5 * p.gap[1] + truth.resolution


@pytest.mark.parametrize("seed", range(12))
def test_fields_are_valid_over_a_seed_range(seed: int) -> None:
    _check_field(seed)


def test_field_oracle_tells_a_passable_gap_from_a_narrow_one() -> None:
    bounds = (0.0, 0.0, 6.0, 4.0)
    for gap, passable in ((0.55, False), (0.75, True)):
        # a wall across x = 3 with one gap of ``gap`` m, start west of it, goal east
        walls = [(2.9, 0.0, 3.1, 2.0 - gap / 2), (2.9, 2.0 + gap / 2, 3.1, 4.0)]
        clearance, grid = clearance_map(walls, bounds, 0.05)
        a, b = (tuple(int(v) for v in grid.world_to_cell(np.array(xy))) for xy in ((1.0, 2.0), (5.0, 2.0)))
        assert connected_at(clearance, 0.30, a, b) is passable
        assert bottleneck(clearance, a, b, 0.05) == pytest.approx(gap / 2 - 0.05, abs=0.05)


def test_same_seed_same_field_and_seeds_differ() -> None:
    assert field_scene(5) == field_scene(5)
    assert field_scene(5)["world"] != field_scene(6)["world"]
    widths = {round(field_layout(s).corridor[3] - field_layout(s).corridor[1], 1) for s in range(10)}
    assert len(widths) > 3


def test_field_references_and_bad_parameters() -> None:
    assert parse_field_ref("field:12") == 12 and parse_field_ref("office:1") is None
    with pytest.raises(BadInput, match="field:<seed>"):
        parse_field_ref("field:x")
    scene = load_scene_ref("field:4", ["stack=paper"])
    assert scene.name == "field4" and scene.body.stack == "paper" and scene.body.time_limit > 60
    with pytest.raises(BadInput) as err:
        field_scene(0, gap=[1.2, 0.6])
    assert err.value.field == "gap" and err.value.source == "field"
    with pytest.raises(BadInput, match="seed"):
        field_layout(-1)
