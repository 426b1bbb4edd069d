"""The clearance rule (gridnav_bullet/clearance.py) and what it lets both planners do: gaps the body fits
through, clutter, a huge map with one long narrow route, and a no_path that says what the route needs and
what the map offers. Checked against oracles: the swept footprint by rotating the rectangle's corners, the
passable gap by the distance field at the gap's centre, the body by tests/helpers/planning.body_collisions."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from helpers.planning import assert_valid, make_planner

from gridnav_bullet.analysis.gap_maps import gap_map, gap_query, long_narrow_route, post_field
from gridnav_bullet.clearance import ClearanceRule
from gridnav_bullet.interfaces import NoPathFound
from gridnav_bullet.scene import STACKS

PAPER = {k: v for k, v in STACKS["paper"]["planner"].items() if k != "type"}


def paper_planner(position_std: float = 0.0):
    planner = make_planner("lattice", **PAPER)
    planner.set_uncertainty(position_std, 0.0)
    return planner


# --- the rule -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("extent", [(0.25, 0.25), (0.3, 0.2), (0.2, 0.35)])
def test_swept_half_width_matches_rotating_the_corners(extent) -> None:
    rule = ClearanceRule(*extent, margin=0.0)
    a, b = extent
    corners = np.array([[a, b], [a, -b], [-a, b], [-a, -b]])
    for turn in np.linspace(0.0, 1.2, 13):
        # oracle: the largest lateral offset (y) of any corner over the headings 0..turn
        ths = np.linspace(0.0, turn, 200)
        lateral = max(float(np.max(np.abs(corners @ np.array([math.sin(t), math.cos(t)])))) for t in ths)
        assert rule.swept_half_width(turn) == pytest.approx(min(lateral, rule.circumradius), abs=1e-3)


def test_node_needs_the_footprint_up_to_pass_turn_and_the_circle_beyond() -> None:
    rule = ClearanceRule(0.25, 0.25, margin=0.02, std_factor=2.0, max_std_margin=0.1, pass_turn=0.1).on_grid(
        0.05
    )
    m = 0.05 + 0.02 + 0.08  # allowance + margin + 2 sigma
    assert rule.segment(0.04) == pytest.approx(0.25 + m)
    assert rule.node(0.0, 0.04) == pytest.approx(0.25 + m)
    assert rule.node(0.1, 0.04) == pytest.approx(0.25 * (math.sin(0.1) + math.cos(0.1)) + m)
    assert rule.node(0.3, 0.04) == pytest.approx(math.hypot(0.25, 0.25) + m)
    assert rule.twist(1.0) == pytest.approx(math.hypot(0.25, 0.25) + 0.05 + 0.02 + 0.1)  # capped
    turning = ClearanceRule(0.25, 0.25, margin=0.0, in_place_turn=math.pi / 4)
    assert turning.node(0.3) == pytest.approx(0.25 * (math.sin(0.3) + math.cos(0.3)))


# --- gaps -----------------------------------------------------------------------------------------------
def centre_lookup(gap: float) -> float:
    grid = gap_map(gap)
    return float(grid.distance_field()[:, grid.width // 2 - 1 : grid.width // 2 + 1].max())


def test_the_gap_maps_are_what_they_say() -> None:
    # oracle for the maps themselves: the widest lookup in the gap's column is half the gap (0.05 m cells)
    assert centre_lookup(0.6) == pytest.approx(0.30)
    assert centre_lookup(0.75) == pytest.approx(0.40)  # 15 cells: the centre cell is 8 cells from each side


def test_the_paper_stack_passes_a_gap_the_body_fits_through_with_the_truth() -> None:
    grid, (start, goal) = gap_map(0.6), gap_query()
    path = paper_planner(0.0).plan(grid, start, goal)
    assert "fallback" not in path.info
    assert_valid(grid, path, start, goal)
    # no twist in the gap: every node within 0.35 m of the wall's plane goes straight on
    xy = path.xy()
    d = np.diff(xy, axis=0)
    heads = np.arctan2(d[:, 1], d[:, 0])
    for k in range(1, len(xy) - 1):
        if abs(xy[k, 0] - 4.0) < 0.35:
            assert abs(math.remainder(heads[k] - heads[k - 1], math.tau)) <= 0.1 + 1e-9


def test_the_paper_stack_passes_a_075_m_gap_at_5_cm_of_std() -> None:
    grid, (start, goal) = gap_map(0.75), gap_query()
    path = paper_planner(0.05).plan(grid, start, goal)
    assert "fallback" not in path.info and path.info["margin"] == pytest.approx(0.1)
    assert_valid(grid, path, start, goal)


def test_the_paper_stack_weaves_through_posts_06_m_apart_with_the_truth() -> None:
    grid, start, goal = post_field(0.6)
    path = paper_planner(0.0).plan(grid, start, goal)
    assert "fallback" not in path.info
    assert_valid(grid, path, start, goal)


@pytest.mark.parametrize("name", ["lattice", "grid_astar"])
def test_both_planners_weave_through_posts_075_m_apart(name: str) -> None:
    grid, start, goal = post_field(0.75)
    planner = paper_planner(0.05) if name == "lattice" else make_planner(name)
    path = planner.plan(grid, start, goal)
    assert "fallback" not in path.info
    assert_valid(grid, path, start, goal)


def test_a_wider_std_closes_the_gap_without_fallback() -> None:
    # 2 sigma = 0.2 m: the segment needs 0.25 + 0.05 + 0.2 = 0.5 m > the 0.4 m the gap offers
    planner = paper_planner(0.1)
    path = planner.plan(gap_map(0.75), *gap_query())
    assert "NoPathFound" in path.info["fallback"]


def test_the_baseline_follows_the_body_too() -> None:
    # 0.7 m: 0.35 m at the centre = half width + one cell + its 0.05 m margin (the circumcircle needs 0.95 m)
    grid, (start, goal) = gap_map(0.7), gap_query()
    path = make_planner("grid_astar").plan(grid, start, goal)
    assert_valid(grid, path, start, goal)
    with pytest.raises(NoPathFound):
        make_planner("grid_astar").plan(gap_map(0.6), start, goal)


@pytest.mark.parametrize("name", ["lattice", "grid_astar"])
def test_no_path_names_what_the_route_needs_and_what_the_map_offers(name: str) -> None:
    grid, (start, goal) = gap_map(0.5), gap_query()
    with pytest.raises(NoPathFound) as info:
        make_planner(name).plan(grid, start, goal)
    m = re.search(
        r"needs a clearance of ([\d.]+) m, the widest one offers ([\d.]+) m at \(([\d.]+), ([\d.]+)\)",
        str(info.value),
    )
    assert m, str(info.value)
    need, offer, x, y = map(float, m.groups())
    assert need == pytest.approx(0.30 if name == "lattice" else 0.35)
    assert offer == pytest.approx(0.25)  # half the 0.5 m gap
    assert abs(x - 4.0) <= 0.1 and abs(y - 2.0) <= 0.3  # in the gap


def test_a_1000_x_1700_cell_map_with_one_long_narrow_route() -> None:
    grid, start, goal = long_narrow_route(0.75)
    assert grid.shape == (1000, 1700)
    path = paper_planner(0.0).plan(grid, start, goal)
    assert_valid(grid, path, start, goal)
    assert path.length > 2 * 80.0  # along the corridor and back: the only route
