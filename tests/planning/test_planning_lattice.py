"""Lattice-specific properties: node inflation against a slow literal oracle of Table 1 (corrected), speeds,
the per-P searches and their choice by eq. 5, the paper cost, and the obstacle-aware lower bound."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from helpers.planning import ROBOT, assert_valid, make_planner, rooms_map, walled_off_goal_map

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid, rasterize_rects
from gridnav_bullet.interfaces import NoPathFound
from gridnav_bullet.planning.fields import GoalDistance
from gridnav_bullet.planning.inflation import inflate_precisions, precision_candidates


def circle_free_oracle(grid: OccupancyGrid, x: float, y: float, radius: float) -> bool:
    """Literal: no occupied cell square (nor anything beyond the border) meets the closed disk."""
    x0, x1, y0, y1 = grid.extent
    if x - radius <= x0 or x + radius >= x1 or y - radius <= y0 or y + radius >= y1:
        return False
    occ = grid.occupied()
    res = grid.resolution
    for i in range(grid.height):
        for j in range(grid.width):
            if occ[i, j]:
                cx0, cy0 = grid.origin[0] + j * res, grid.origin[1] + i * res
                dx = max(cx0 - x, 0.0, x - (cx0 + res))
                dy = max(cy0 - y, 0.0, y - (cy0 + res))
                if math.hypot(dx, dy) <= radius:
                    return False
    return True


def table1_oracle(grid: OccupancyGrid, x: float, y: float, r: float, step: float) -> float:
    """Table 1 with the candidate tested before P is raised."""
    p = step
    while p < 1.0 - 1e-9 and circle_free_oracle(grid, x, y, min(p + step, 1.0) * r):
        p = min(p + step, 1.0)
    return p


@pytest.mark.parametrize("step", [0.25, 0.5, 0.3])
def test_inflation_matches_the_literal_table1(step: float) -> None:
    grid = rasterize_rects([(1.0, 1.0, 1.5, 3.0), (2.6, 0.0, 2.7, 2.0)], 0.1, (0.0, 0.0, 4.0, 4.0))
    rng = np.random.default_rng(3)
    xy = rng.uniform(0.2, 3.8, size=(40, 2))
    fast = inflate_precisions(grid, xy, 0.5, step)
    slow = [table1_oracle(grid, x, y, 0.5, step) for x, y in xy]
    np.testing.assert_allclose(fast, slow)
    assert len(set(np.round(fast, 6))) > 1  # the sample covers several outcomes


def test_precision_candidates_end_at_one() -> None:
    np.testing.assert_allclose(precision_candidates(0.25), [0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(precision_candidates(0.3), [0.3, 0.6, 0.9, 1.0])
    np.testing.assert_allclose(precision_candidates(1.0), [1.0])


def _square_distance_oracle(grid, pts: np.ndarray) -> np.ndarray:
    """Brute force: distance (m) from each point to the nearest occupied cell square, all cells at once."""
    rc = np.argwhere(grid.occupied())
    c = grid.cell_to_world(rc)
    half = grid.resolution / 2
    dx = np.maximum(np.abs(pts[:, None, 0] - c[None, :, 0]) - half, 0.0)
    dy = np.maximum(np.abs(pts[:, None, 1] - c[None, :, 1]) - half, 0.0)
    return np.hypot(dx, dy).min(axis=1)


def test_body_inflation_gives_the_centre_its_slack_along_each_segment() -> None:
    grid = rooms_map(1.2)
    path = make_planner("lattice", inflation_step=0.25, s_max=0.4).plan(
        grid, Pose2(1.5, 1.5), Pose2(8.5, 8.3)
    )
    xy = path.xy()
    assert np.all(np.hypot(*np.diff(xy, axis=0).T) <= 1.0 + 1e-9), "max_segment splits long segments"
    offset = ROBOT.inradius  # tunnel_margin 0 by default
    for i, node in enumerate(path.nodes):
        a, b = (xy[max(i - 1, 0)], xy[i])
        pts = a + np.linspace(0, 1, 60)[:, None] * (b - a)
        clear = _square_distance_oracle(grid, pts).min()
        p = node.precision
        assert p == 0.25 or p * 0.5 + offset <= clear + 1e-6, (i, p, clear)
        assert p == 1.0 or (p + 0.25) * 0.5 + offset > clear - 0.03, (i, p, clear)  # the largest, to sampling
        assert node.speed == pytest.approx(0.4 * p)
    assert len({n.precision for n in path.nodes}) > 1, "the doorway slows the robot, the rooms do not"


def test_nodes_get_inflated_precision_and_speed() -> None:
    grid = rooms_map(1.0)
    path = make_planner("lattice", inflation_step=0.25, s_max=0.4, inflation="paper").plan(
        grid, Pose2(1.5, 1.5), Pose2(8.5, 8.3)
    )
    # oracle: Table 1 (corrected) by the literal disk test, node by node
    expected = [table1_oracle(grid, n.x, n.y, 0.5, 0.25) for n in path.nodes]
    np.testing.assert_allclose([n.precision for n in path.nodes], expected)
    np.testing.assert_allclose([n.speed for n in path.nodes], [0.4 * n.precision for n in path.nodes])
    assert len(set(expected)) > 1, "the doorways slow the robot, the rooms do not"


def test_shortest_of_the_precisions_is_chosen() -> None:
    grid = rooms_map(1.2)
    path = make_planner("lattice", precisions=[1.0, 0.75, 0.5]).plan(grid, Pose2(1.5, 1.5), Pose2(8.5, 8.3))
    per_p = path.info["per_precision"]
    assert set(per_p) == {"1", "0.75", "0.5"}
    lengths = {p: r["length"] for p, r in per_p.items() if r["success"]}
    assert path.length == pytest.approx(min(lengths.values()))
    assert per_p[f"{path.precision:g}"]["length"] == pytest.approx(path.length)
    assert path.expansions == sum(r["expansions"] for r in per_p.values())
    assert path.clearance_radius == pytest.approx(max(0.5 * path.precision, ROBOT.inradius + grid.resolution))


def test_full_precision_cannot_pass_a_narrow_door_but_a_smaller_one_can() -> None:
    grid = rooms_map(0.9)
    path = make_planner("lattice").plan(grid, Pose2(1.5, 1.5), Pose2(8.5, 8.3))
    per_p = path.info["per_precision"]
    assert not per_p["1"]["success"]
    assert path.precision < 1.0


@pytest.mark.parametrize("cost", ["paper", "default"])
def test_both_costs_run_and_keep_the_invariants(cost: str) -> None:
    grid = rooms_map(1.2)
    start, goal = Pose2(1.5, 1.5), Pose2(8.5, 8.3)
    path = make_planner("lattice", cost=cost).plan(grid, start, goal)
    assert_valid(grid, path, start, goal)
    assert path.info["cost"] == cost


def test_default_cost_is_not_longer_than_the_paper_cost() -> None:
    grid = rooms_map(1.2)
    start, goal = Pose2(1.5, 1.5), Pose2(8.5, 8.3)
    paper = make_planner("lattice", cost="paper").plan(grid, start, goal)
    default = make_planner("lattice").plan(grid, start, goal)
    assert default.length <= paper.length + 1e-9
    assert default.expansions < paper.expansions


def test_goal_distance_is_a_lower_bound_of_the_geodesic() -> None:
    # a wall with one gap: from the left side, the path to the goal must go around through the gap
    grid = rasterize_rects([(4.0, 0.0, 4.2, 7.0)], 0.05, (0.0, 0.0, 8.0, 8.0))
    lb = GoalDistance.build(grid, (6.0, 1.0), 0.35, 0.2)
    got = float(lb(np.array([[2.0, 1.0]]))[0])
    around = math.dist((2.0, 1.0), (4.1, 7.5)) + math.dist((4.1, 7.5), (6.0, 1.0))
    assert math.dist((2.0, 1.0), (6.0, 1.0)) < got <= around
    assert got > 0.9 * around  # and it is informative: obstacle-aware, not the straight line


def test_unreachable_goals_fail_before_any_search() -> None:
    grid = walled_off_goal_map()
    with pytest.raises(NoPathFound, match="widest one offers 0.000 m") as info:
        make_planner("lattice", cost="paper").plan(grid, Pose2(2.0, 2.0), Pose2(8.0, 8.0))
    assert info.value.expansions == 0  # the connectivity check answers before any search


def test_the_paper_cost_stops_at_its_budget() -> None:
    # the literal eqs. 2-4 wander (docs/planning.md): with a small budget and no grid fallback the searches
    # stop after budget_base + budget_per_m x the lower bound, and say so
    grid = rooms_map(1.2)
    planner = make_planner("lattice", cost="paper", budget_base=50, budget_per_m=1.0, grid_fallback=False)
    with pytest.raises(NoPathFound, match="budget of .* expansions spent") as info:
        planner.plan(grid, Pose2(1.5, 1.5), Pose2(8.5, 8.3))
    budgets = [int(b) for b in re.findall(r"budget of (\d+) expansions", str(info.value))]
    assert len(budgets) == 2 and all(50 + 9 <= b <= 50 + 20 for b in budgets)  # lower bound 9.8-14 m
    assert info.value.expansions == sum(b + 1 for b in budgets)


def test_uncertainty_widens_the_margin_where_the_doors_allow_it() -> None:
    planner = make_planner("lattice", std_factor=2.0)
    planner.set_uncertainty(0.12, 0.05)  # 2 sigma = 0.24 m > the configured 0.1 m
    grid, start, goal = rooms_map(1.6), Pose2(1.5, 1.5), Pose2(8.5, 8.3)
    path = planner.plan(grid, start, goal)
    assert path.info["margin"] == pytest.approx(0.24) and "fallback" not in path.info
    assert path.clearance_radius == pytest.approx(max(0.5 * path.precision, ROBOT.inradius + 0.05 + 0.24))
    assert_valid(grid, path, start, goal)


def test_a_door_closed_by_the_widened_margin_falls_back_to_the_configured_one() -> None:
    planner = make_planner("lattice", std_factor=2.0)
    planner.set_uncertainty(0.12, 0.05)
    # 0.45 m half door < 0.25 + 0.05 + 0.24
    grid, start, goal = rooms_map(0.9), Pose2(1.5, 1.5), Pose2(8.5, 8.3)
    path = planner.plan(grid, start, goal)
    assert path.info["margin"] == pytest.approx(0.0)
    assert "margin 0.240 m: NoPathFound" in path.info["fallback"]
    assert_valid(grid, path, start, goal)
    assert planner.params.margin == pytest.approx(0.24)  # the widened margin stays for the next plan


def test_the_fallback_still_fails_where_no_margin_has_a_path() -> None:
    planner = make_planner("lattice", std_factor=2.0)
    planner.set_uncertainty(0.12, 0.05)
    with pytest.raises(NoPathFound):
        planner.plan(walled_off_goal_map(), Pose2(2.0, 2.0), Pose2(8.0, 8.0))


def test_a_lattice_node_near_the_goal_still_lets_the_body_twist() -> None:
    # found by hypothesis (test_planning.test_random_maps_keep_the_invariants): on a 0.1 m grid the relaxed
    # requirement near the goal let a node 0.45 m (by the nearest-cell lookup) from a box corner, where the
    # twisting body touched the box; intermediate nodes now keep circumradius + the lookup's error
    grid = rasterize_rects(
        [(5.2, 0.0, 6.8, 0.6), (2.1, 1.1, 4.3, 1.3), (1.4, 2.0, 2.0, 3.0), (0.0, 2.9, 1.0, 4.0)],
        0.1,
        (0, 0, 8, 8),
    )
    start, goal = Pose2(4.25, 3.15), Pose2(1.55, 1.35)
    assert_valid(grid, make_planner("lattice").plan(grid, start, goal), start, goal)


def test_full_speed_precision_drives_roomy_tunnels_at_full_speed() -> None:
    grid, start, goal = rooms_map(1.0), Pose2(1.5, 1.5), Pose2(8.5, 8.3)
    literal = make_planner("lattice", s_max=0.4).plan(grid, start, goal)
    quick = make_planner("lattice", s_max=0.4, full_speed_precision=0.5).plan(grid, start, goal)
    assert quick.xy().tolist() == literal.xy().tolist()  # the speed rule does not move the path
    for a, b in zip(literal.nodes, quick.nodes, strict=True):
        assert a.speed == pytest.approx(0.4 * a.precision)
        assert b.speed == pytest.approx(0.4 * min(1.0, b.precision / 0.5))
    assert any(n.precision == 0.5 for n in quick.nodes), "a node at P_n = 0.5 shows the difference"
