"""The baseline planner: 8-connected A* on the grid inflated by the robot's circumradius plus a margin, then
line-of-sight pruning of the cell path into waypoints.

Registry: planner ``grid_astar`` -> :func:`make_grid_astar`. Every waypoint and every point between two
waypoints looks up a clearance (distance field, m) of at least ``circumradius + margin``; within
``start_tolerance + 2 cells`` of the start and the goal the requirement drops by ``start_tolerance`` so a
robot that stands slightly too close to a wall can still leave (see docs/planning.md).
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry import Pose2
from ..grid import OccupancyGrid
from ..interfaces import (
    ComponentContext,
    GoalBlocked,
    NoPathFound,
    Path,
    PathNode,
    RobotGeometry,
    StartBlocked,
)
from ..registry import parse_params, require
from .fields import (
    ClearanceLookup,
    headings_of,
    passable_mask,
    polyline_length,
    prune_line_of_sight,
    sample_spacing,
    segments_clear,
)


@dataclass(frozen=True)
class GridAstarParams:
    """margin: clearance (m) added to the robot's circumradius. start_tolerance: how much less clearance (m)
    the start and goal may have. budget_factor: expansion budget as a multiple of the number of cells.
    los_window: how many cells ahead line-of-sight pruning looks from each waypoint."""

    margin: float = 0.1
    start_tolerance: float = 0.1
    budget_factor: float = 1.0
    los_window: int = 400

    def __post_init__(self) -> None:
        require(self.margin >= 0.0, "margin", "must be >= 0")
        require(self.start_tolerance >= 0.0, "start_tolerance", "must be >= 0")
        require(self.budget_factor > 0.0, "budget_factor", "must be positive")
        require(self.los_window >= 1, "los_window", "must be >= 1")


def make_grid_astar(params: Mapping[str, Any], ctx: ComponentContext) -> GridAstar:
    """Registry factory."""
    return GridAstar(parse_params(GridAstarParams, params), ctx.robot)


def astar_cells(
    passable: np.ndarray, start: tuple[int, int], goal: tuple[int, int], budget: int
) -> tuple[list[int], int]:
    """8-connected A* with the octile heuristic and a closed set.

    passable: (H, W) bool. start, goal: (row, col). Returns (cell path as flat indices into the (H+2, W+2)
    padded grid, expansions); raises NoPathFound when the open set empties or ``budget`` runs out.
    """
    h, w = passable.shape
    wp = w + 2
    free = np.pad(passable, 1, constant_values=False).ravel().tolist()
    moves = [(dr * wp + dc, math.hypot(dr, dc)) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]
    s = (start[0] + 1) * wp + start[1] + 1
    g_idx = (goal[0] + 1) * wp + goal[1] + 1
    gr, gc = divmod(g_idx, wp)
    sqrt2m2 = math.sqrt(2.0) - 2.0

    def octile(i: int) -> float:
        r, c = divmod(i, wp)
        dr, dc = abs(r - gr), abs(c - gc)
        return dr + dc + sqrt2m2 * min(dr, dc)

    cost = {s: 0.0}
    parent = {s: -1}
    closed = bytearray(len(free))
    heap = [(octile(s), 0.0, s)]
    expansions = 0
    while heap:
        _, gcur, cur = heapq.heappop(heap)
        if closed[cur]:
            continue
        if cur == g_idx:
            path = [cur]
            while parent[path[-1]] >= 0:
                path.append(parent[path[-1]])
            return path[::-1], expansions
        closed[cur] = 1
        expansions += 1
        if expansions > budget:
            raise NoPathFound(f"grid_astar: expansion budget of {budget} exhausted", expansions=expansions)
        for off, step in moves:
            nb = cur + off
            if not free[nb] or closed[nb]:
                continue
            ng = gcur + step
            if ng < cost.get(nb, math.inf):
                cost[nb] = ng
                parent[nb] = cur
                heapq.heappush(heap, (ng + octile(nb), -ng, nb))
    raise NoPathFound(
        "grid_astar: the goal is not reachable at the required clearance", expansions=expansions
    )


class GridAstar:
    """8-connected grid A* on the inflated map with line-of-sight pruning (a baseline)."""

    name = "grid_astar"

    def __init__(self, params: GridAstarParams, robot: RobotGeometry) -> None:
        self.params = params
        self.robot = robot
        self.radius = robot.circumradius + params.margin

    def plan(self, grid: OccupancyGrid, start: Pose2, goal: Pose2) -> Path:
        t0 = time.process_time()
        p = self.params
        field = grid.distance_field()
        lookup = ClearanceLookup.of(grid)
        relaxed = self.radius - p.start_tolerance
        s_rc, g_rc = grid.world_to_cell(np.array([[start.x, start.y], [goal.x, goal.y]]))
        if not grid.in_bounds(s_rc) or field[s_rc[0], s_rc[1]] < relaxed:
            raise StartBlocked(
                f"grid_astar: start ({start.x:.2f}, {start.y:.2f}) is closer than {relaxed:.3f} m to an obstacle"
            )
        if not grid.in_bounds(g_rc) or field[g_rc[0], g_rc[1]] < relaxed:
            raise GoalBlocked(
                f"grid_astar: goal ({goal.x:.2f}, {goal.y:.2f}) is closer than {relaxed:.3f} m to an obstacle"
            )
        relax_cells = p.start_tolerance / grid.resolution + 2.0
        passable = passable_mask(
            field, self.radius, relaxed=relaxed, anchors_rc=np.stack([s_rc, g_rc]), radius_cells=relax_cells
        )
        budget = int(p.budget_factor * grid.height * grid.width)
        cells, expansions = astar_cells(
            passable, (int(s_rc[0]), int(s_rc[1])), (int(g_rc[0]), int(g_rc[1])), budget
        )
        wp = grid.width + 2
        rc = np.stack(np.divmod(np.asarray(cells, dtype=np.int64), wp), axis=-1) - 1
        xy = grid.cell_to_world(rc if len(rc) > 1 else np.repeat(rc, 2, axis=0))
        xy[0] = (start.x, start.y)
        xy[-1] = (goal.x, goal.y)
        anchors = xy[[0, -1]]
        relax_m = relax_cells * grid.resolution
        spacing = sample_spacing(grid)

        def clear(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            return segments_clear(
                lookup, a, b, spacing, self.radius, relaxed=relaxed, anchors=anchors, relax_radius=relax_m
            )

        pts = prune_line_of_sight(xy, clear, p.los_window)
        heads = headings_of(pts, start.theta)
        speed = self.robot.max_speed
        nodes = tuple(
            PathNode(float(x), float(y), float(h), 1.0, speed) for (x, y), h in zip(pts, heads, strict=True)
        )
        return Path(
            nodes=nodes,
            length=polyline_length(pts),
            planner=self.name,
            precision=1.0,
            clearance_radius=self.radius,
            expansions=expansions,
            plan_time=time.process_time() - t0,
            info={"cells": len(cells), "budget": budget},
        )
