"""The baseline planner: 8-connected A* on the cells where the robot's body can drive, pruned into waypoints.

The search is guided by an obstacle-aware lower bound of the remaining length (fields.GoalDistance); the
line-of-sight pruning of the cell path keeps the clearance rule (gridnav_bullet/clearance.py) between the
waypoints.

Registry: planner ``grid_astar`` -> :func:`make_grid_astar`. A pure-pursuit robot turns while driving, so
every point of a segment needs the body's half width plus the margin, and every waypoint the half width of
the footprint it sweeps for its turn there (the circumradius from 45 degrees on, where it may turn in place);
where the twist clearance connects start and goal the route keeps it everywhere (pure pursuit cuts corners);
elsewhere cells below the twist circle cost more, so routes keep to the middle of passages, and the pruning
keeps the twist clearance along a segment wherever some segment from that waypoint can. Within
``start_tolerance + 2 cells`` of the start and the goal the requirements drop by ``start_tolerance`` so a
robot that stands slightly too close to a wall can still leave (see docs/planning.md).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage

from ..clearance import ClearanceRule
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
from ..params import parse_params, require
from .cells import astar_cells, cell_heuristic, narrow_cost, prune_with_turns, widest_route
from .fields import (
    ClearanceLookup,
    GoalDistance,
    headings_of,
    passable_mask,
    polyline_length,
    relaxed_requirement,
    sample_spacing,
    segments_clear,
)

#: coarse cell (m) of the obstacle-aware lower bound that guides the search (fields.GoalDistance)
HEURISTIC_CELL = 0.2


@dataclass(frozen=True)
class GridAstarParams:
    """margin: clearance (m) added to the body and one cell everywhere (clearance.ClearanceRule; pure pursuit
    cuts corners, so more than the lattice's). std_factor, max_std_margin (m): the rule's uncertainty term (0 = the
    baseline ignores the localizer's std). start_tolerance: how much less clearance (m) the start and goal
    may have. start_floor: a start squeezed by a stop needs at most the body's half width plus this (m), as
    in the lattice. budget_factor: expansion budget as a multiple of the number of cells. time_limit: CPU seconds a
    plan may take. narrow_weight: extra cost factor of a cell at the segment clearance (1 + narrow_weight),
    falling to 1 at the twist clearance. los_window: how many cells ahead line-of-sight pruning looks from
    each waypoint."""

    margin: float = 0.05
    std_factor: float = 0.0
    max_std_margin: float = 0.25
    start_tolerance: float = 0.1
    start_floor: float = 0.05
    budget_factor: float = 1.0
    time_limit: float = 2.0
    narrow_weight: float = 1.0
    los_window: int = 400

    def __post_init__(self) -> None:
        require(self.margin >= 0.0, "margin", "must be >= 0")
        require(self.start_tolerance >= 0.0, "start_tolerance", "must be >= 0")
        require(self.start_floor >= 0.0, "start_floor", "must be >= 0")
        require(self.budget_factor > 0.0, "budget_factor", "must be positive")
        require(self.time_limit > 0.0, "time_limit", "must be positive (s)")
        require(self.narrow_weight >= 0.0, "narrow_weight", "must be >= 0")
        require(self.std_factor >= 0.0, "std_factor", "must be >= 0")
        require(self.los_window >= 1, "los_window", "must be >= 1")


def make_grid_astar(params: Mapping[str, Any], ctx: ComponentContext) -> GridAstar:
    """Registry factory."""
    return GridAstar(parse_params(GridAstarParams, params), ctx.robot)


def joined(passable: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """Cells a and b ((row, col)) lie in one 8-connected component of ``passable`` (H, W) bool."""
    labels, _ = ndimage.label(passable, structure=np.ones((3, 3), dtype=bool))
    return bool(labels[a[0], a[1]] and labels[a[0], a[1]] == labels[b[0], b[1]])


@dataclass(frozen=True)
class _Query:
    """One plan request: the grid, the ends, the segment and twist clearances (m), and the start
    tolerance (m) by which the clearances are relaxed near the ends."""

    grid: OccupancyGrid
    start: Pose2
    goal: Pose2
    segment: float
    twist: float
    tolerance: float

    @property
    def relaxed(self) -> float:
        return self.twist - self.tolerance

    @property
    def relax_cells(self) -> float:
        return self.tolerance / self.grid.resolution + 2.0


class GridAstar:
    """8-connected grid A* on the cells the body can drive through, with turn-aware line-of-sight pruning
    (a baseline). interfaces.UncertaintyAware: the localizer's position std widens the margin by
    std_factor times it."""

    name = "grid_astar"

    def __init__(self, params: GridAstarParams, robot: RobotGeometry) -> None:
        self.params = params
        self.robot = robot
        # the footprint swept while turning grows to the circumradius at 45 degrees: beyond, the same circle
        self.rule = ClearanceRule.of(
            robot,
            params.margin,
            std_factor=params.std_factor,
            max_std_margin=params.max_std_margin,
            in_place_turn=math.pi / 4,
        )
        self.position_std = 0.0

    def set_uncertainty(self, position_std: float, heading_std: float) -> None:
        """interfaces.UncertaintyAware: the next plans add the rule's uncertainty term for this std (m)."""
        self.position_std = max(position_std, 0.0)

    def plan(self, grid: OccupancyGrid, start: Pose2, goal: Pose2) -> Path:
        t0 = time.process_time()
        p, rule, std = self.params, self.rule.on_grid(grid.resolution), self.position_std
        q = _Query(grid, start, goal, rule.segment(std), rule.twist(std), p.start_tolerance)
        field = grid.distance_field()
        # a start squeezed by a stop (closer than a twist needs) only needs the body's half width plus
        # start_floor: the route leaves it at that clearance (the lattice's start_floor does the same)
        start_floor = min(q.relaxed, self.robot.inradius + p.start_floor)
        s_rc, g_rc = self._check_ends(q, field, start_floor)
        passable, need, roomy_route = self._passable(q, field, s_rc, g_rc, start_floor)
        budget = int(p.budget_factor * grid.height * grid.width)
        bound = GoalDistance.build(
            grid,
            (goal.x, goal.y),
            need,
            HEURISTIC_CELL,
            relaxed=need - p.start_tolerance,
            anchors=np.array([[start.x, start.y], [goal.x, goal.y]]),
            relax_radius=q.relax_cells * grid.resolution,
        )
        route = astar_cells(
            passable,
            (int(s_rc[0]), int(s_rc[1])),
            (int(g_rc[0]), int(g_rc[1])),
            budget,
            cost=None if roomy_route else narrow_cost(field, q.segment, q.twist, p.narrow_weight),
            heuristic=cell_heuristic(grid, bound),
            deadline=t0 + p.time_limit,
            name=self.name,
            failure=lambda: self.no_path_reason(grid, start, goal, q.segment),
        )
        if route.cells is None:
            raise NoPathFound(
                f"grid_astar: no path within the time limit of {p.time_limit:g} s of CPU",
                expansions=route.expansions,
            )
        pts = self._prune(q, route.cells, rule, std)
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
            clearance_radius=q.segment,
            expansions=route.expansions,
            plan_time=time.process_time() - t0,
            info={
                "cells": len(route.cells),
                "budget": budget,
                "node_clearance": q.twist,
                "margin": rule.total_margin(std),
                "time_limit": p.time_limit,
                "route_clearance": need,
            },
        )

    def _check_ends(self, q: _Query, field: np.ndarray, start_floor: float) -> tuple[np.ndarray, np.ndarray]:
        """The start's and the goal's cells; StartBlocked / GoalBlocked where they lack the clearance."""
        start, goal = q.start, q.goal
        s_rc, g_rc = q.grid.world_to_cell(np.array([[start.x, start.y], [goal.x, goal.y]]))
        if not q.grid.in_bounds(s_rc) or field[s_rc[0], s_rc[1]] < start_floor:
            raise StartBlocked(
                f"grid_astar: start ({start.x:.2f}, {start.y:.2f}) is closer than {start_floor:.3f} m to an "
                "obstacle"
            )
        if not q.grid.in_bounds(g_rc) or field[g_rc[0], g_rc[1]] < q.relaxed:
            raise GoalBlocked(
                f"grid_astar: goal ({goal.x:.2f}, {goal.y:.2f}) is closer than {q.relaxed:.3f} m to an obstacle"
            )
        return s_rc, g_rc

    def _passable(
        self, q: _Query, field: np.ndarray, s_rc: np.ndarray, g_rc: np.ndarray, start_floor: float
    ) -> tuple[np.ndarray, float, bool]:
        """The cells the search may use, the clearance it asks for, and whether that is the twist's.

        Where the twist clearance connects start and goal, the route keeps it everywhere (pure pursuit
        cuts corners); elsewhere it takes the segment clearance where it must, at a cost."""
        anchors_rc = np.stack([s_rc, g_rc])
        wide = passable_mask(
            field, q.twist, relaxed=q.relaxed, anchors_rc=anchors_rc, radius_cells=q.relax_cells
        )
        if field[s_rc[0], s_rc[1]] < q.relaxed:  # squeezed start: its neighbourhood at the body's clearance
            wide |= passable_mask(
                field, math.inf, relaxed=start_floor, anchors_rc=s_rc[None], radius_cells=q.relax_cells
            )
        if joined(wide, s_rc, g_rc):
            return wide, q.twist, True
        narrow = passable_mask(
            field,
            q.segment,
            relaxed=q.segment - q.tolerance,
            anchors_rc=anchors_rc,
            radius_cells=q.relax_cells,
        )
        return narrow, q.segment, False

    def _prune(self, q: _Query, cells: np.ndarray, rule: Any, std: float) -> np.ndarray:
        """The route's cells pruned to line-of-sight nodes that keep the segment, node and twist rules."""
        grid = q.grid
        lookup = ClearanceLookup.of(grid)
        xy = grid.cell_to_world(cells if len(cells) > 1 else np.repeat(cells, 2, axis=0))
        xy[0] = (q.start.x, q.start.y)
        xy[-1] = (q.goal.x, q.goal.y)
        anchors = xy[[0, -1]]
        relax_m = q.relax_cells * grid.resolution
        spacing = sample_spacing(grid)

        def clear(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            return segments_clear(
                lookup,
                a,
                b,
                spacing,
                q.segment,
                relaxed=q.segment - q.tolerance,
                anchors=anchors,
                relax_radius=relax_m,
            )

        def roomy(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            return segments_clear(
                lookup, a, b, spacing, q.twist, relaxed=q.relaxed, anchors=anchors, relax_radius=relax_m
            )

        node_lookup = lookup(xy)
        near = relaxed_requirement(xy, 0.0, q.tolerance, anchors, relax_m)  # tolerance near anchors

        def node_clear(i: int, turns: np.ndarray) -> np.ndarray:
            return rule.allows(node_lookup[i], rule.node(turns, std) - near[i])

        return prune_with_turns(xy, clear, node_clear, None, self.params.los_window, wide=roomy)

    def no_path_reason(self, grid: OccupancyGrid, start: Pose2, goal: Pose2, segment: float) -> str:
        """What a route would need and what the widest one offers (cells.widest_route)."""
        keep = self.params.start_tolerance + 2.0 * grid.resolution
        neck = widest_route(grid, np.array([start.x, start.y]), np.array([goal.x, goal.y]), keep)
        return (
            f"grid_astar: no path: a route needs a clearance of {segment:.3f} m, the widest one offers "
            f"{neck.clearance:.3f} m at ({neck.xy[0]:.2f}, {neck.xy[1]:.2f})"
        )
