"""Planner ``visibility``: the straight line to the goal where the map allows it, else the shortest
8-connected route over the cells the body fits in, pulled taut to the corners it can see.

Every point of the path keeps ``radius = circumradius + margin (+ std_factor * position std)`` metres from
the nearest occupied cell (the distance between cell centres, so one cell is added for the discretization),
so the robot may turn in place anywhere on it. Every node's precision is that clearance over the robot's
size R, so the tunnel a tunnel controller builds around a segment (circles of radius precision * R) stays
within it. A start (or goal) with less clearance than that but within
``start_tolerance`` of a cell with enough is joined to the nearest such cell; farther in, the plan fails
with :class:`~gridnav_bullet.interfaces.StartBlocked` (:class:`~gridnav_bullet.interfaces.GoalBlocked`),
and with :class:`~gridnav_bullet.interfaces.NoPathFound` when no route of free cells joins them.

The route search is Dijkstra's algorithm over the free cells (scipy.sparse.csgraph); the taut path keeps,
from each of its corners, the farthest cell of the route that a straight segment reaches without leaving
the free cells.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid
from gridnav_bullet.interfaces import (
    ComponentContext,
    GoalBlocked,
    NoPathFound,
    Path,
    PathNode,
    StartBlocked,
)
from gridnav_bullet.params import parse_params, require

#: the 8 neighbours of a cell (row, col) and the length of the step to each, in cells
_STEPS = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2.0)), (1, -1, math.sqrt(2.0)))


@dataclass(frozen=True)
class VisibilityParams:
    """margin: clearance (m) beyond the body's circumradius along the whole path. std_factor: the
    localizer's position std (m) times this widens the margin (interfaces.UncertaintyAware; 0 = off).
    start_tolerance: how far (m) the start or goal may lie inside the clearance and still be joined to the
    nearest free cell. occupied: a cell with p >= this is an obstacle. speed: the nodes' speed (m/s; capped
    by the robot's max_speed)."""

    margin: float = 0.02
    std_factor: float = 0.0
    start_tolerance: float = 0.3
    occupied: float = 0.5
    speed: float = 0.5

    def __post_init__(self) -> None:
        require(self.margin >= 0.0, "margin", "must be >= 0 (m)")
        require(self.std_factor >= 0.0, "std_factor", "must be >= 0")
        require(self.start_tolerance >= 0.0, "start_tolerance", "must be >= 0 (m)")
        require(0.0 < self.occupied <= 1.0, "occupied", "must be in (0, 1]")
        require(self.speed > 0.0, "speed", "must be positive (m/s)")


class VisibilityPlanner:
    """An :class:`~gridnav_bullet.interfaces.Planner` and :class:`~gridnav_bullet.interfaces.UncertaintyAware`."""

    def __init__(self, params: VisibilityParams, ctx: ComponentContext) -> None:
        self.params = params
        self.base_radius = ctx.robot.circumradius + params.margin  # m
        self.size = ctx.robot.size  # m: R, the tunnel radius at precision 1
        self.speed = min(params.speed, ctx.robot.max_speed)
        self.position_std = 0.0

    def set_uncertainty(self, position_std: float, heading_std: float) -> None:
        """interfaces.UncertaintyAware: the next plans keep std_factor * position_std (m) more clearance."""
        self.position_std = max(float(position_std), 0.0)

    @property
    def radius(self) -> float:
        """The clearance (m) every point of the next path keeps from the nearest obstacle."""
        return self.base_radius + self.params.std_factor * self.position_std

    def plan(self, grid: OccupancyGrid, start: Pose2, goal: Pose2) -> Path:
        t0 = time.process_time()
        clearance = grid.distance_field(self.params.occupied)
        free = clearance >= self.radius + grid.resolution
        s_cell, s_snapped = self._anchor(grid, free, start, StartBlocked, "start")
        g_cell, g_snapped = self._anchor(grid, free, goal, GoalBlocked, "goal")
        if _visible(free, np.array(s_cell), np.array([g_cell]))[0]:
            route, expansions = np.array([s_cell, g_cell]), 0
        else:
            route, expansions = _route(free, s_cell, g_cell)
            route = _taut(free, route)
        # a start or goal on a free cell is used as it is (the cell margin covers the half cell it is off
        # the centre); one joined to a free cell goes there first (or last)
        inner = grid.cell_to_world(route[(0 if s_snapped else 1) : (len(route) if g_snapped else -1)])
        xy = np.vstack([[start.x, start.y], inner.reshape(-1, 2), [goal.x, goal.y]])
        # a tunnel controller's circles (radius precision * R) stay within the clearance the path keeps
        precision = min(1.0, self.radius / self.size)
        nodes = [PathNode(float(xy[0, 0]), float(xy[0, 1]), start.theta, precision, self.speed)]
        for (x0, y0), (x1, y1) in zip(xy[:-1], xy[1:], strict=True):
            heading = math.atan2(y1 - y0, x1 - x0) if (x1, y1) != (x0, y0) else nodes[-1].heading
            nodes.append(PathNode(float(x1), float(y1), heading, precision, self.speed))
        return Path(
            tuple(nodes),
            float(np.sum(np.hypot(*np.diff(xy, axis=0).T))),
            planner="visibility",
            precision=precision,
            clearance_radius=self.radius,
            expansions=expansions,
            plan_time=time.process_time() - t0,
        )

    def _anchor(
        self, grid: OccupancyGrid, free: np.ndarray, pose: Pose2, error: type, what: str
    ) -> tuple[tuple[int, int], bool]:
        """The free cell (row, col) that ``pose`` starts (or ends) on, and whether it was joined to it: its
        own cell, else the nearest free cell within start_tolerance."""
        rc = grid.world_to_cell(np.array([pose.x, pose.y]))
        if not bool(grid.in_bounds(rc)):
            raise error(f"the {what} ({pose.x:.2f}, {pose.y:.2f}) is off the map")
        r, c = int(rc[0]), int(rc[1])
        if free[r, c]:
            return (r, c), False
        reach = int(math.floor(self.params.start_tolerance / grid.resolution))
        r0, c0 = max(r - reach, 0), max(c - reach, 0)
        rows, cols = np.nonzero(free[r0 : r + reach + 1, c0 : c + reach + 1])
        d2 = (rows + r0 - r) ** 2 + (cols + c0 - c) ** 2
        if not (d2 <= reach * reach).any():
            raise error(
                f"the {what} ({pose.x:.2f}, {pose.y:.2f}) has less than {self.radius:.2f} m of clearance "
                f"and no cell with it lies within {self.params.start_tolerance:g} m"
            )
        k = int(np.argmin(d2))
        return (int(rows[k] + r0), int(cols[k] + c0)), True


def _route(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> tuple[np.ndarray, int]:
    """(N, 2) the cells (row, col) of the shortest 8-connected route of free cells from ``start`` to
    ``goal``, and the number of cells the search reached. NoPathFound when no route joins them."""
    h, w = free.shape
    index = np.full(free.shape, -1, dtype=np.int64)
    index[free] = np.arange(int(free.sum()))
    rows, cols, weights = [], [], []
    for dr, dc, cost in _STEPS:  # every edge between two free neighbours, once
        here = (slice(max(-dr, 0), h - max(dr, 0)), slice(max(-dc, 0), w - max(dc, 0)))
        there = (slice(max(dr, 0), h - max(-dr, 0)), slice(max(dc, 0), w - max(-dc, 0)))
        both = free[here] & free[there]
        rows.append(index[here][both])
        cols.append(index[there][both])
        weights.append(np.full(int(both.sum()), cost))
    n = int(free.sum())
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    g = int(index[goal])
    dist, pred = dijkstra(graph.tocsr(), directed=False, indices=g, return_predecessors=True)
    reached = int(np.isfinite(dist).sum())
    here_i = int(index[start])
    if not np.isfinite(dist[here_i]):
        raise NoPathFound(
            f"no route of cells with the clearance joins the start to the goal (the goal's region has "
            f"{reached} cells)",
            expansions=reached,
        )
    chain = [here_i]
    while chain[-1] != g:
        chain.append(int(pred[chain[-1]]))
    return np.argwhere(free)[chain], reached  # argwhere is row-major, as index numbers the cells


def _visible(free: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(J,) bool: whether the segment from the centre of cell ``a`` (row, col) to that of each cell of
    ``b`` (J, 2) passes free cells only (sampled every half cell)."""
    samples = 2 * int(np.abs(b - a).max(initial=0)) + 1
    t = np.linspace(0.0, 1.0, samples + 1)
    r = np.rint(a[0] + t[None, :] * (b[:, 0] - a[0])[:, None]).astype(np.intp)
    c = np.rint(a[1] + t[None, :] * (b[:, 1] - a[1])[:, None]).astype(np.intp)
    return free[r, c].all(axis=1)


def _farthest_visible(free: np.ndarray, route: np.ndarray, i: int) -> int:
    """The largest j > i such that route[i] sees route[j] (the next cell, a neighbour, when none farther)."""
    seen = np.flatnonzero(_visible(free, route[i], route[i + 1 :]))
    return i + 1 + int(seen[-1]) if len(seen) else i + 1


def _taut(free: np.ndarray, route: np.ndarray) -> np.ndarray:
    """The route's corners: from route[0], the farthest later cell it sees, and from there on."""
    keep = [0]
    while keep[-1] < len(route) - 1:
        keep.append(_farthest_visible(free, route, keep[-1]))
    return route[keep]


def make_visibility(params: Mapping[str, Any], ctx: ComponentContext) -> VisibilityPlanner:
    """Factory of planner ``visibility`` (entry point in the group ``gridnav_bullet.planner``)."""
    return VisibilityPlanner(parse_params(VisibilityParams, params), ctx)


make_visibility.params = VisibilityParams  # type: ignore[attr-defined]  # the registry checks keys against it
