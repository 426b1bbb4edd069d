"""The lattice A* kernel on its own (planning/lattice_search.py): a search built from its typed inputs alone
finds a valid path or says which way it failed, and the kernel does not load the planner's policy."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from gridnav_bullet.clearance import ClearanceRule
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid, rasterize_rects
from gridnav_bullet.interfaces import RobotGeometry
from gridnav_bullet.planning.children import PaddedField, padding_for
from gridnav_bullet.planning.fields import ClearanceLookup, GoalDistance, sample_spacing, segment_fractions
from gridnav_bullet.planning.lattice_search import (
    LatticeConfig,
    LatticeSearch,
    SearchFields,
    SearchQuery,
    SearchResult,
    SearchSpec,
)

ROBOT = RobotGeometry()
CONFIG = LatticeConfig(
    robot_size=ROBOT.size,
    theta_m=45.0,
    radii=(1.0, 2.0),
    angle_step=15.0,
    cost="default",
    k_d=1.0,
    k_r=0.05,
    k_o=1.0,
    k_h=0.1,
    step_cost=0.05,
    heuristic_weight=1.5,
    start_tolerance=0.1,
    closed_xy=0.1,
    closed_heading=22.5,
    shortcut=True,
)


def wall_map() -> OccupancyGrid:
    """8 x 6 m, a wall across x = 4 m with a 1.4 m gap at its top: start and goal on either side."""
    return rasterize_rects([(3.9, 0.0, 4.1, 4.4)], 0.05, (0.0, 0.0, 8.0, 6.0))


def search(grid: OccupancyGrid, start: Pose2, goal: Pose2, budget: int = 100_000) -> SearchResult:
    spec = SearchSpec.at(CONFIG, ClearanceRule.of(ROBOT, 0.0).on_grid(grid.resolution), 1.0)
    reach = float(spec.radius.max())
    lookup = ClearanceLookup.of(grid, border=padding_for(reach, grid.resolution))
    bound = GoalDistance.build(grid, (goal.x, goal.y), spec.segment_clearance, 0.2)
    fields = SearchFields(lookup, PaddedField.of(lookup, reach), bound)
    query = SearchQuery(
        start, goal, budget, twist_floor=ROBOT.circumradius + math.sqrt(2.0) * grid.resolution
    )
    return LatticeSearch(CONFIG, spec, fields, query).run()


def test_a_search_from_its_typed_inputs_keeps_the_segment_clearance() -> None:
    grid = wall_map()
    start, goal = Pose2(1.5, 1.5, 0.0), Pose2(6.5, 1.5)
    result = search(grid, start, goal)
    assert result.failure is None and result.reason == "" and result.expansions > 0
    assert result.xy is not None
    np.testing.assert_allclose(result.xy[0], (1.5, 1.5))
    np.testing.assert_allclose(result.xy[-1], (6.5, 1.5))
    assert result.xy[:, 1].max() > 4.4  # through the gap, not the wall
    lookup = ClearanceLookup.of(grid)
    need = ClearanceRule.of(ROBOT, 0.0).on_grid(grid.resolution).segment() - CONFIG.start_tolerance
    for a, b in zip(result.xy[:-1], result.xy[1:], strict=True):
        t = segment_fractions(math.dist(a, b), sample_spacing(grid))
        assert lookup(a + t[:, None] * (b - a)).min() >= need


@pytest.mark.parametrize(
    ("start", "goal", "budget", "kind", "reason", "expansions"),
    [
        (Pose2(4.0, 1.0), Pose2(6.5, 1.5), 1000, "start_blocked", "start too close to an obstacle", 0),
        (Pose2(1.5, 1.5), Pose2(4.0, 1.0), 1000, "goal_blocked", "goal too close to an obstacle", 0),
        (Pose2(1.5, 1.5), Pose2(6.5, 1.5), 3, "budget", "budget of 3 expansions spent", 4),
    ],
)
def test_a_failed_search_says_how(
    start: Pose2, goal: Pose2, budget: int, kind: str, reason: str, expansions: int
) -> None:
    result = search(wall_map(), start, goal, budget)
    assert result.xy is None and result.failure is not None
    assert (result.failure.kind, result.reason, result.expansions) == (kind, reason, expansions)


def test_the_goal_walled_off_is_not_connected() -> None:
    grid = rasterize_rects([(3.9, 0.0, 4.1, 6.0)], 0.05, (0.0, 0.0, 8.0, 6.0))
    result = search(grid, Pose2(1.5, 1.5), Pose2(6.5, 1.5))
    assert result.failure is not None and result.failure.kind == "not_connected"


def test_the_kernel_does_not_load_the_policy() -> None:
    code = (
        "import sys, gridnav_bullet.planning.lattice_search; "
        "print('gridnav_bullet.planning.lattice' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
