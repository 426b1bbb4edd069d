"""Invariants every registered planner must keep, on rooms-with-doorways maps, the shared ROS maps and random
rectangle maps: the path starts at the start, ends in the goal region, and the real 0.5 m square body passes
every segment and twists at every node without touching an occupied cell."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.planning import (
    ROBOT,
    assert_valid,
    body_collisions,
    body_inflation,
    make_planner,
    rooms_map,
    walled_off_goal_map,
)
from helpers.shared import shared_map_yamls
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid, load_ros_map, rasterize_rects
from gridnav_bullet.interfaces import GoalBlocked, NoPathFound, Path, StartBlocked
from gridnav_bullet.planning.fields import sample_spacing

PLANNERS = ["grid_astar", "lattice"]


# ----------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", PLANNERS)
@pytest.mark.parametrize("door", [0.9, 1.2])
def test_rooms_path_is_valid(name: str, door: float) -> None:
    grid = rooms_map(door)
    start, goal = Pose2(1.5, 1.5, 0.3), Pose2(8.5, 8.3)
    planner = make_planner(name)
    path = planner.plan(grid, start, goal)
    assert_valid(grid, path, start, goal)
    assert path.planner == name


@pytest.mark.parametrize("name", PLANNERS)
def test_straight_line_in_open_space(name: str) -> None:
    grid = rasterize_rects([], 0.05, (0.0, 0.0, 6.0, 4.0))
    start, goal = Pose2(1.0, 1.0), Pose2(5.0, 3.0)
    path = make_planner(name).plan(grid, start, goal)
    assert_valid(grid, path, start, goal)
    assert path.length == pytest.approx(math.hypot(4.0, 2.0), rel=0.02)


@pytest.mark.parametrize("name", PLANNERS)
def test_start_and_goal_blocked(name: str) -> None:
    grid = rooms_map(1.2)
    planner = make_planner(name)
    with pytest.raises(StartBlocked):
        planner.plan(grid, Pose2(5.0, 1.5), Pose2(8.5, 8.5))  # inside the wall
    with pytest.raises(StartBlocked):
        planner.plan(grid, Pose2(0.3, 1.5), Pose2(8.5, 8.5))  # 0.2 m from the outer wall
    with pytest.raises(StartBlocked):
        planner.plan(grid, Pose2(-1.0, 1.5), Pose2(8.5, 8.5))  # off the map
    with pytest.raises(GoalBlocked):
        planner.plan(grid, Pose2(1.5, 1.5), Pose2(8.5, 5.0))
    with pytest.raises(GoalBlocked):
        planner.plan(grid, Pose2(1.5, 1.5), Pose2(20.0, 5.0))


@pytest.mark.parametrize("name", PLANNERS)
def test_start_tolerance_lets_the_robot_leave_a_wall(name: str) -> None:
    grid = rooms_map(1.2)
    # lookup 0.40 m: below the twist clearance (0.404 m lattice, 0.454 m grid_astar), within the 0.1 m tolerance
    start = Pose2(0.1 + 0.37, 1.5)
    path = make_planner(name).plan(grid, start, Pose2(3.5, 3.5))
    assert path.nodes[0].x == pytest.approx(start.x)
    # the strict check holds away from the start (the oracle skips only the start node and first segment)
    rest = Path(path.nodes[1:], length=0.0)
    if len(rest.nodes) > 1:
        assert body_collisions(grid, rest, body_inflation(grid), path.nodes[1].heading) == []
    strict = {"start_tolerance": 0.0, "start_floor": 1.0}
    with pytest.raises(StartBlocked):
        make_planner(name, **strict).plan(grid, start, Pose2(3.5, 3.5))


def test_lattice_plans_out_of_a_squeezed_start() -> None:
    # a robot that stopped 0.32 m from a wall (below every relaxed node clearance) can still leave: the
    # start needs only the half width plus start_floor, the first node needs the full node clearance
    grid = rooms_map(1.2)
    start = Pose2(0.1 + 0.32, 1.5)
    path = make_planner("lattice").plan(grid, start, Pose2(3.5, 3.5))
    lookup = grid.clearance_at(path.xy()[1:2])
    assert lookup[0] >= path.info["node_clearance"] - 0.1 - 2 * grid.resolution
    with pytest.raises(StartBlocked):
        make_planner("lattice").plan(grid, Pose2(0.1 + 0.2, 1.5), Pose2(3.5, 3.5))  # the body touches


def test_grid_astar_plans_out_of_a_squeezed_start() -> None:
    # a robot stopped 0.32 m from a wall (below the 0.354 m relaxed twist clearance: a stop beside a new
    # obstacle) leaves at the body's clearance; away from the start the route keeps the twist clearance
    grid = rooms_map(1.2)
    start = Pose2(0.1 + 0.32, 1.5)
    planner = make_planner("grid_astar")
    path = planner.plan(grid, start, Pose2(3.5, 3.5))
    assert path.nodes[0].x == pytest.approx(start.x)
    far = path.xy()[np.hypot(*(path.xy() - [start.x, start.y]).T) > 0.5]
    assert len(far) and grid.clearance_at(far).min() >= 0.454 - 0.1 - 2 * grid.resolution
    with pytest.raises(StartBlocked):
        planner.plan(grid, Pose2(0.1 + 0.2, 1.5), Pose2(3.5, 3.5))  # the body touches


@pytest.mark.parametrize("name", PLANNERS)
def test_unreachable_goal_fails_quickly(name: str) -> None:
    grid = walled_off_goal_map()
    with pytest.raises(NoPathFound) as info:
        make_planner(name).plan(grid, Pose2(2.0, 2.0), Pose2(8.0, 8.0))
    assert info.value.expansions <= grid.height * grid.width


def test_grid_astar_budget_is_enforced() -> None:
    grid = rooms_map(1.2)
    with pytest.raises(NoPathFound, match="budget"):
        make_planner("grid_astar", budget_factor=0.001).plan(grid, Pose2(1.5, 1.5), Pose2(8.5, 8.5))


@pytest.mark.parametrize("name", PLANNERS)
def test_bad_parameters_name_the_field(name: str) -> None:
    with pytest.raises(BadInput, match="margin"):
        make_planner(name, margin=-0.1)
    with pytest.raises(BadInput, match="unknown parameter"):
        make_planner(name, marign=0.1)


def test_grid_astar_nodes_carry_heading_precision_and_speed() -> None:
    grid = rooms_map(1.2)
    start = Pose2(1.5, 1.5, 2.0)
    path = make_planner("grid_astar").plan(grid, start, Pose2(8.5, 8.5))
    xy = path.xy()
    d = np.diff(xy, axis=0)
    assert path.nodes[0].heading == pytest.approx(2.0)
    np.testing.assert_allclose([n.heading for n in path.nodes[1:]], np.arctan2(d[:, 1], d[:, 0]))
    assert all(n.precision == 1.0 and n.speed == ROBOT.max_speed for n in path.nodes)
    # the body's half width + one cell + the 0.05 m margin; the twist circle where it turns
    assert path.clearance_radius == pytest.approx(ROBOT.inradius + 0.05 + 0.05)
    assert path.info["node_clearance"] == pytest.approx(ROBOT.circumradius + 0.05 + 0.05)


# ----------------------------------------------------------------------------------------------------------
# Shared ROS maps


def connected(grid: OccupancyGrid, clearance: float, a: Pose2, b: Pose2) -> bool:
    """Oracle: a and b lie in the same 8-connected component of the cells with clearance >= ``clearance``."""
    labels, _ = ndimage.label(grid.distance_field() >= clearance, structure=np.ones((3, 3)))
    (ra, ca), (rb, cb) = grid.world_to_cell(np.array([[a.x, a.y], [b.x, b.y]]))
    return bool(labels[ra, ca] and labels[ra, ca] == labels[rb, cb])


def _free_pair(grid: OccupancyGrid, clearance: float, rng: np.random.Generator) -> tuple[Pose2, Pose2]:
    field = grid.distance_field()
    rows, cols = np.nonzero(field >= clearance + 0.15)
    # the two cells of the largest free region farthest apart along x + y, roughly
    pick = rng.choice(len(rows), size=200)
    xy = grid.cell_to_world(np.stack([rows[pick], cols[pick]], axis=-1))
    a, b = xy[np.argmin(xy.sum(axis=1))], xy[np.argmax(xy.sum(axis=1))]
    return Pose2(*a), Pose2(*b)


@pytest.mark.parametrize("name", PLANNERS)
@pytest.mark.parametrize("yaml_path", shared_map_yamls(), ids=lambda p: p.parent.name)
def test_shared_maps(name: str, yaml_path, shared_dir) -> None:
    grid = load_ros_map(yaml_path).binary()
    start, goal = _free_pair(grid, ROBOT.circumradius + 0.1, np.random.default_rng(1))
    try:
        path = make_planner(name).plan(grid, start, goal)
    except NoPathFound:
        # only acceptable when the two points lie in different 8-connected pieces of {clearance >= r + margin}
        assert not connected(grid, ROBOT.circumradius + 0.1, start, goal)
        return
    assert_valid(grid, path, start, goal)


# ----------------------------------------------------------------------------------------------------------
# Random rectangle maps


@st.composite
def random_scene(draw: st.DrawFn) -> tuple[OccupancyGrid, Pose2, Pose2]:
    n = draw(st.integers(0, 12))
    rects = []
    for _ in range(n):
        x, y = draw(st.floats(0, 8)), draw(st.floats(0, 8))
        w, h = draw(st.floats(0.1, 2.5)), draw(st.floats(0.1, 2.5))
        rects.append((x, y, x + w, y + h))
    grid = rasterize_rects(rects, 0.1, (0.0, 0.0, 8.0, 8.0))
    field = grid.distance_field()
    rows, cols = np.nonzero(field >= ROBOT.circumradius + 0.1)
    if len(rows) < 2:
        return grid, Pose2(4, 4), Pose2(4, 4)
    i = draw(st.integers(0, len(rows) - 1))
    j = draw(st.integers(0, len(rows) - 1))
    a, b = grid.cell_to_world(np.array([[rows[i], cols[i]], [rows[j], cols[j]]]))
    return grid, Pose2(*a, draw(st.floats(-3, 3))), Pose2(*b)


def twist_connected(grid: OccupancyGrid, name: str, a: Pose2, b: Pose2) -> bool:
    """Oracle: a and b lie in one 8-connected component of the cells whose clearance lets the body twist
    anywhere (the planner's twist requirement plus a cell): a route of such cells keeps every rule, so a
    complete planner must find one."""
    margin = 0.05 if name == "grid_astar" else 0.0
    return connected(grid, ROBOT.circumradius + grid.resolution + margin + grid.resolution, a, b)


@pytest.mark.parametrize("name", PLANNERS)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene=random_scene())
def test_random_maps_keep_the_invariants(name: str, scene) -> None:
    grid, start, goal = scene
    planner = make_planner(name)
    try:
        path = planner.plan(grid, start, goal)
    except (StartBlocked, GoalBlocked):
        assert min(grid.clearance_at(np.array([[start.x, start.y], [goal.x, goal.y]]))) < (
            ROBOT.circumradius + 0.1
        )
        return
    except NoPathFound:
        assert not twist_connected(grid, name, start, goal), "a path exists and the planner gave up"
        return
    assert_valid(grid, path, start, goal)


def test_sample_spacing_is_half_a_cell() -> None:
    assert sample_spacing(rooms_map()) == pytest.approx(0.025)
