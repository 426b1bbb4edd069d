"""The paper's lattice A* (section 3, DESIGN.md 1.2-1.3): nodes (x, y, heading); children on two concentric
circles around the parent within +/- theta_m of its heading; one search per precision factor P; the path with
the smallest length (eq. 5) wins; then node inflation (Table 1, corrected) sets P_n and the speed P_n S_max.

Registry: planner ``lattice`` -> :func:`make_lattice`. Physical safety (docs/planning.md, gridnav_bullet/clearance.py):
a search at P requires a clearance lookup of max(P R, inradius + margin) along every segment (the body drives
straight, heading along the segment), and at a node max(P R, what the body sweeps for the turn there): the
footprint when the turn is within pass_turn (the controller drives on), the twist circle beyond. Where the
lattice's discrete headings cannot thread a passage that the rule allows, a fine-grid search under the same
rule gives the path (``info["search"] == "grid"``), so a plan fails only where no route keeps the rule.

Two costs: ``paper`` (eqs. 2-4 literally, Table 3 gains) and ``default`` (non-negative steps and an
admissible obstacle-aware heuristic, see :func:`default_step_cost`).
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from ..clearance import EPS, PASS_TURN, ClearanceRule
from ..geometry import Pose2, wrap_angle
from ..grid import OccupancyGrid
from ..interfaces import (
    ComponentContext,
    GoalBlocked,
    NoPathFound,
    Path,
    PathNode,
    PlanningError,
    RobotGeometry,
    StartBlocked,
)
from ..params import parse_params, require
from .cells import astar_cells, cell_heuristic, narrow_cost, prune_with_turns, widest_route
from .children import ChildTable, Fan, PaddedField, padding_for
from .fields import (
    ClearanceLookup,
    GoalDistance,
    block_max,
    coarse_free,
    headings_of,
    passable_mask,
    polyline_length,
    prune_line_of_sight,
    relaxed_requirement,
    sample_spacing,
    segment_fractions,
    segments_clear,
)
from .inflation import inflate_precisions, tunnel_precisions


@dataclass(frozen=True)
class LatticeParams:
    """robot_size: R (m); None (the default) = the robot's size (interfaces.RobotGeometry.size, 0.5 m for
    the shipped robot), the same R as the tunnel controller's. theta_m: largest heading change per step (deg). precisions: one search per P.
    cost: ``default`` or ``paper``. k_d, k_r, k_o, k_h: the gains of eqs. 2-3 (Table 3). step_cost: fixed
    cost per node (m) of the default cost (a stop and a twist). radii: the two circles' radii in units of R.
    angle_step: spacing of the children's headings at P = 1 (deg), times P at other P. margin: clearance (m)
    added to the body and one cell everywhere (clearance.ClearanceRule), besides the uncertainty term.
    pass_turn: the largest turn (rad) at a node that needs only the swept footprint, not the twist circle
    (E_theta, the tunnel controller's heading_tolerance). start_tolerance: how much less clearance (m) start
    and goal may have. inflation_step: Table 1's increment. s_max: top speed (m/s), default the robot's
    max_speed. full_speed_precision: a node's speed is s_max min(1, P_n / full_speed_precision) (1 = the
    paper's P_n s_max; 0.5: a node whose tunnel keeps P_n R >= 0.25 m of slack beyond the body and the
    localization margin is driven at full speed). budget_base, budget_per_m: one search may expand budget_base + budget_per_m x (the lower bound
    of the path length from the start, m) nodes, and never more than the lattice has states on the free
    cells (:func:`state_budget`): sized by the route, not the map. time_limit: CPU seconds of one plan, a
    guard (the searches stop at half of it, the fallback at all of it; a plan stopped by it is not
    reproducible across machines, one stopped by the budget is). grid_fallback: when no lattice search finds
    a path, plan on the fine grid under the same rule. closed_xy (m), closed_heading (deg): the closed set's discretization of
    (x, y, heading). heuristic_cell: coarse cell (m) of the goal-distance field.
    shortcut: drop nodes that the line of sight between their neighbours makes redundant.
    inflation: ``body`` (default): P_n R is the tunnel's slack for the robot's centre, so P_n R plus the
    body's half width plus tunnel_margin (m, for localization error) must be free along the segment ending
    at the node (inflation.tunnel_precisions); ``paper``: Table 1 as printed (corrected), a free circle of
    radius P_n R around the node (inflation.inflate_precisions), which lets the body reach the obstacle.
    start_floor: the start needs at most the body's half width plus this (m), however large the relaxed
    node clearance (see start_requirement).
    std_factor: with the localizer's position std s (m) known (set_uncertainty, called by the runner before
    each plan), margin grows by min(std_factor * s, max_std_margin) and tunnel_margin is at least that (0 = off).
    max_segment: segments longer than this (m) are split by collinear nodes after the shortcut, so P_n (and
    the speed and tunnel width) follow the clearance along the way; the controller drives through a node it
    already faces without stopping. A blocked start is moved out of the margin by the navigator's
    ``start_snap`` recovery (:meth:`LatticePlanner.snapped_start`, :mod:`gridnav_bullet.recovery`)."""

    robot_size: float | None = None
    theta_m: float = 45.0
    precisions: tuple[float, ...] = (1.0, 0.5)
    cost: Literal["default", "paper"] = "default"
    k_d: float = 1.0
    k_r: float = 0.05
    k_o: float = 1.0
    k_h: float = 0.1
    step_cost: float = 0.05
    radii: tuple[float, float] = (1.0, 2.0)
    angle_step: float = 15.0
    margin: float = 0.0
    pass_turn: float = PASS_TURN
    start_tolerance: float = 0.1
    inflation_step: float = 0.25
    s_max: float | None = None
    full_speed_precision: float = 1.0
    budget_base: int = 500
    budget_per_m: float = 10.0
    time_limit: float = 2.0
    grid_fallback: bool = True
    closed_xy: float = 0.1
    closed_heading: float = 22.5
    heuristic_cell: float = 0.2
    shortcut: bool = True
    heuristic_weight: float = 1.5
    inflation: Literal["body", "paper"] = "body"
    start_floor: float = 0.05
    max_segment: float = 1.0
    tunnel_margin: float = 0.0
    std_factor: float = 2.0
    max_std_margin: float = 0.25

    def __post_init__(self) -> None:
        require(self.robot_size is None or self.robot_size > 0.0, "robot_size", "must be positive")
        require(0.0 < self.theta_m <= 180.0, "theta_m", "must be within (0, 180] degrees")
        require(len(self.precisions) > 0, "precisions", "needs at least one value")
        for i, p in enumerate(self.precisions):
            require(0.0 < p <= 1.0, f"precisions[{i}]", f"must be within (0, 1], got {p}")
        for name in (
            "k_d",
            "k_r",
            "k_o",
            "k_h",
            "step_cost",
            "margin",
            "start_tolerance",
            "tunnel_margin",
            "std_factor",
        ):
            require(getattr(self, name) >= 0.0, name, "must be >= 0")
        require(0.0 < self.radii[0] < self.radii[1], "radii", "needs 0 < inner < outer")
        require(0.0 < self.angle_step <= self.theta_m, "angle_step", "must be within (0, theta_m]")
        require(0.0 < self.inflation_step <= 1.0, "inflation_step", "must be within (0, 1]")
        require(self.s_max is None or self.s_max > 0.0, "s_max", "must be positive")
        require(self.time_limit > 0.0, "time_limit", "must be positive (s)")
        require(self.budget_base >= 1, "budget_base", "must be >= 1")
        require(0.0 < self.full_speed_precision <= 1.0, "full_speed_precision", "must be within (0, 1]")
        require(self.budget_per_m >= 0.0, "budget_per_m", "must be >= 0")
        require(0.0 <= self.pass_turn < math.pi / 2, "pass_turn", "must be within [0, pi/2) (rad)")
        require(self.closed_xy > 0.0, "closed_xy", "must be positive")
        require(0.0 < self.closed_heading <= 360.0, "closed_heading", "must be within (0, 360]")
        require(self.heuristic_cell > 0.0, "heuristic_cell", "must be positive")
        require(self.heuristic_weight >= 1.0, "heuristic_weight", "must be >= 1")
        require(self.max_segment > 0.0, "max_segment", "must be positive (m)")


def make_lattice(params: Mapping[str, Any], ctx: ComponentContext) -> LatticePlanner:
    """Registry factory."""
    return LatticePlanner(parse_params(LatticeParams, params), ctx.robot)


@dataclass(frozen=True)
class SearchSpec:
    """What one search at precision P needs: clearance requirements (m, distance-field lookups; node_clearance
    is the twist circle's, segment_clearance the straight drive's, rule the rest), the goal radius (m) and the
    children's offsets relative to the parent: headings (K,) rad and radii (K,) m."""

    precision: float
    rule: ClearanceRule
    node_clearance: float
    segment_clearance: float
    goal_radius: float
    angle_spacing: float
    delta: np.ndarray
    radius: np.ndarray


@dataclass(frozen=True)
class SearchResult:
    """One search's outcome: (N, 2) node positions from start to goal (None on failure) and its work."""

    precision: float
    xy: np.ndarray | None
    expansions: int
    seconds: float
    reason: str = ""


def search_spec(p: LatticeParams, robot: RobotGeometry, precision: float, resolution: float) -> SearchSpec:
    """The lattice at one precision: circles of radii R x radii, headings every P angle_step within
    +/- theta_m (so a smaller P gives more candidates, as the paper says); the clearance rule of the margin
    ``p.margin`` on a grid of ``resolution`` m cells."""
    pr = precision * p.robot_size
    rule = ClearanceRule.of(robot, p.margin, pass_turn=p.pass_turn).on_grid(resolution)
    n_side = max(1, int(math.ceil(p.theta_m / (precision * p.angle_step) - 1e-9)))
    delta = np.deg2rad(np.linspace(-p.theta_m, p.theta_m, 2 * n_side + 1))
    radii = p.robot_size * np.asarray(p.radii, dtype=float)
    dd, rr = np.meshgrid(delta, radii)
    return SearchSpec(
        precision=precision,
        rule=rule,
        node_clearance=max(pr, rule.twist()),
        segment_clearance=max(pr, rule.segment()),
        goal_radius=pr,
        angle_spacing=math.radians(p.theta_m) / n_side,
        delta=dd.ravel(),
        radius=rr.ravel(),
    )


def default_step_cost(
    p: LatticeParams, dist: np.ndarray, turn: np.ndarray, clearance: np.ndarray
) -> np.ndarray:
    """Default cost of the steps parent -> child (m-equivalent, every term >= 0):
    k_d D + k_r R |dtheta| / theta_m + step_cost + k_o D max(0, 1 - O(c) / R).

    Long steps win through the fixed step cost, little rotation through the second term, clearance through
    the last (a step ending close to an obstacle costs up to (1 + k_o) times its length). Every step costs at
    least k_d D, so k_d times a lower bound of the remaining path length is an admissible heuristic."""
    return default_motion_cost(p, dist, turn) + default_clearance_cost(p, dist, clearance)


def default_motion_cost(p: LatticeParams, dist: np.ndarray, turn: np.ndarray) -> np.ndarray:
    """The part of :func:`default_step_cost` fixed by the step's geometry (D m, dtheta rad)."""
    return p.k_d * dist + p.k_r * p.robot_size * np.abs(turn) / math.radians(p.theta_m) + p.step_cost


def default_clearance_cost(p: LatticeParams, dist: np.ndarray, clearance: np.ndarray) -> np.ndarray:
    """The clearance part of :func:`default_step_cost`: k_o D max(0, 1 - O(c) / R)."""
    return p.k_o * dist * np.maximum(0.0, 1.0 - clearance / p.robot_size)


def paper_step_cost(
    p: LatticeParams, dist: np.ndarray, turn: np.ndarray, clearance: np.ndarray
) -> np.ndarray:
    """Eq. 2's increment f(c) - f(p) = -K_d D / R + K_r dtheta / theta_m - K_o O(c) / R (negative terms and
    all, as printed)."""
    return paper_motion_cost(p, dist, turn) + paper_clearance_cost(p, dist, clearance)


def paper_motion_cost(p: LatticeParams, dist: np.ndarray, turn: np.ndarray) -> np.ndarray:
    """The part of :func:`paper_step_cost` fixed by the step's geometry: -K_d D / R + K_r dtheta / theta_m."""
    return -p.k_d * dist / p.robot_size + p.k_r * np.abs(turn) / math.radians(p.theta_m)


def paper_clearance_cost(p: LatticeParams, dist: np.ndarray, clearance: np.ndarray) -> np.ndarray:
    """The clearance part of :func:`paper_step_cost`: -K_o O(c) / R."""
    return -p.k_o * clearance / p.robot_size


#: span of the packed closed-set key's y part (cells of closed_xy): |y| / closed_xy must stay below half of it
KEY_SPAN = 1 << 32

#: directions (rad) sampled around a start to test its connection to the goal
RING = np.linspace(-math.pi, math.pi, 16, endpoint=False)


def start_requirement(p: LatticeParams, robot: RobotGeometry, relaxed: float) -> float:
    """The clearance (m) the start itself needs: the relaxed node clearance, but never more than the
    body's half width plus start_floor: a robot that stopped close to an obstacle (an obstacle stop, a safety
    stop) must be able to plan its way out; the first step still has to reach a valid node."""
    return min(relaxed, robot.inradius + p.start_floor)


def snap_start(lookup: ClearanceLookup, xy: np.ndarray, need: float, radius: float) -> np.ndarray | None:
    """The point nearest ``xy`` (m) within ``radius`` (m) whose clearance is at least ``need`` (m), on the
    lookup's cell lattice centred on ``xy``; None when there is none."""
    res = lookup.resolution
    n = int(math.floor(radius / res))
    if n < 1:
        return None
    k = np.arange(-n, n + 1, dtype=float) * res
    offsets = np.stack(np.meshgrid(k, k, indexing="ij"), axis=-1).reshape(-1, 2)
    dist = np.hypot(offsets[:, 0], offsets[:, 1])
    keep = (dist <= radius) & (lookup(xy[None] + offsets) >= need)
    if not keep.any():
        return None
    order = np.lexsort((offsets[:, 1], offsets[:, 0], dist))  # nearest first, ties in a fixed order
    first = order[keep[order]][0]
    return xy + offsets[first]


def state_budget(grid: OccupancyGrid, p: LatticeParams, spec: SearchSpec) -> int:
    """Expansions one search may make: the number of closed-set states (closed_xy squares x closed_heading
    sectors) over the cells that keep the search's segment clearance, the whole lattice on the free space.
    A search that spends it has visited every state; what stops it earlier is the plan's time_limit."""
    free = int(np.count_nonzero(grid.distance_field() >= spec.segment_clearance - p.start_tolerance))
    squares = free * (grid.resolution / p.closed_xy) ** 2
    return max(1, int(math.ceil(squares * round(360.0 / p.closed_heading))))


def search_budget(
    grid: OccupancyGrid, p: LatticeParams, spec: SearchSpec, bound: GoalDistance, start: np.ndarray
) -> int:
    """budget_base + budget_per_m x the lower bound of the path length from ``start`` (m; its surroundings
    within relax_radius when the start itself is off the bound's free cells), capped by :func:`state_budget`."""
    ring = start + relax_radius(p, grid) * np.stack([np.cos(RING), np.sin(RING)], axis=-1)
    length = float(np.min(bound(np.vstack([start[None], ring]))))
    if not math.isfinite(length):
        return 1
    return min(state_budget(grid, p, spec), p.budget_base + int(p.budget_per_m * length))


def relax_radius(p: LatticeParams, grid: OccupancyGrid) -> float:
    """Distance (m) from start and goal within which the requirements drop by start_tolerance."""
    return p.start_tolerance + 2.0 * grid.resolution


class LatticePlanner:
    """The paper's lattice A* with precision factors and node inflation."""

    name = "lattice"

    def __init__(self, params: LatticeParams, robot: RobotGeometry) -> None:
        if params.robot_size is None:
            params = replace(params, robot_size=robot.size)
        self.base_params = params
        self.params = params
        self.robot = robot
        self.s_max = robot.max_speed if params.s_max is None else params.s_max

    def set_uncertainty(self, position_std: float, heading_std: float) -> None:
        """interfaces.UncertaintyAware: the localizer's current position std (m) adds the rule's uncertainty
        term min(std_factor std, max_std_margin) to the margin and raises tunnel_margin to at least that. The
        paper: the set of valid nodes depends on the localization precision and variance."""
        p = self.base_params
        rule = ClearanceRule.of(
            self.robot, p.margin, std_factor=p.std_factor, max_std_margin=p.max_std_margin
        )
        extra = rule.total_margin(position_std) - p.margin
        self.params = replace(p, margin=p.margin + extra, tunnel_margin=max(p.tunnel_margin, extra))

    # --- the plan: one search per P, the shortest wins, then inflation ----------------------------------
    def plan(self, grid: OccupancyGrid, start: Pose2, goal: Pose2) -> Path:
        """The path at the margins the localizer's uncertainty asks for; when those leave no path (a door
        narrower than the body plus twice a large std, a start or goal squeezed by them), the path at the
        configured margins, with ``info["fallback"]`` saying why. The tunnel controller and the safety layer
        still guard the robot; refusing to move would strand it wherever the filter has not yet converged."""
        return self.plan_with_fallback(grid, start, goal)

    def snapped_start(self, grid: OccupancyGrid, start: Pose2, radius: float) -> Pose2 | None:
        """interfaces.StartSnapper: the nearest start within ``radius`` (m) of ``start`` that has the
        clearance the uncertainty's margins ask for, else the configured margins'; None when there is none
        (or radius <= 0). A robot cannot stand inside an obstacle's margin: the estimate is off."""
        if radius <= 0.0:
            return None
        lookup = ClearanceLookup.of(grid)
        xy = np.array([start.x, start.y])
        for p in (self.params, self.base_params):
            specs = [search_spec(p, self.robot, pr, grid.resolution) for pr in p.precisions]
            loosest = min(s.node_clearance for s in specs) - p.start_tolerance
            found = snap_start(lookup, xy, start_requirement(p, self.robot, loosest) + EPS, radius)
            if found is not None:
                return Pose2(float(found[0]), float(found[1]), start.theta)
        return None

    def plan_with_fallback(self, grid: OccupancyGrid, start: Pose2, goal: Pose2) -> Path:
        """The path at the uncertainty's margins, else at the configured ones (see :meth:`plan`)."""
        t0 = time.process_time()
        try:
            return self.plan_at_margins(grid, start, goal, self.params)
        except PlanningError as exc:
            if self.params == self.base_params:
                raise
            widened_error = exc
        path = self.plan_at_margins(grid, start, goal, self.base_params)
        note = f"margin {self.params.margin:.3f} m: {type(widened_error).__name__}: {widened_error}"
        return replace(path, plan_time=time.process_time() - t0, info={**path.info, "fallback": note})

    def plan_at_margins(self, grid: OccupancyGrid, start: Pose2, goal: Pose2, p: LatticeParams) -> Path:
        """One plan with the parameters ``p`` (margins included): the start and goal checks, one search per
        P, the shortest path (eq. 5), node inflation."""
        t0 = time.process_time()
        specs = tuple(search_spec(p, self.robot, pr, grid.resolution) for pr in p.precisions)
        reach = max(float(s.radius.max()) for s in specs)
        lookup = ClearanceLookup.of(grid, border=padding_for(reach, grid.resolution))
        s_xy, g_xy = np.array([start.x, start.y]), np.array([goal.x, goal.y])
        loosest = min(s.node_clearance for s in specs) - p.start_tolerance
        c_start, c_goal = lookup(np.stack([s_xy, g_xy]))
        start_need = start_requirement(p, self.robot, loosest)
        if c_start < start_need:
            raise StartBlocked(
                f"lattice: start ({start.x:.2f}, {start.y:.2f}) has clearance {c_start:.3f} m < {start_need:.3f} m"
            )
        if c_goal < loosest:
            raise GoalBlocked(
                f"lattice: goal ({goal.x:.2f}, {goal.y:.2f}) has clearance {c_goal:.3f} m < {loosest:.3f} m"
            )
        lower_bounds = self.goal_distances(grid, start, goal, p, specs)
        near = np.vstack(
            [s_xy[None], s_xy + relax_radius(p, grid) * np.stack([np.cos(RING), np.sin(RING)], -1)]
        )
        if not any(np.isfinite(lb(near)).any() for lb in lower_bounds.values()):
            raise NoPathFound(self.no_path_reason(grid, start, goal, p, specs))
        deadline = t0 + 0.5 * p.time_limit
        padded = PaddedField.of(lookup, reach)
        searches = [
            LatticeSearch(
                p,
                spec,
                grid,
                lookup,
                lower_bounds[spec.segment_clearance],
                start,
                goal,
                search_budget(grid, p, spec, lower_bounds[spec.segment_clearance], s_xy),
                start_need=start_requirement(p, self.robot, spec.node_clearance - p.start_tolerance),
                twist_floor=self.robot.circumradius + math.sqrt(2.0) * grid.resolution,
                padded=padded,
                deadline=deadline,
            )
            for spec in specs
        ]
        results = [search.run() for search in searches]
        found = [r for r in results if r.xy is not None]
        search = "lattice"
        if not found:
            reasons = "; ".join(f"P={r.precision:g}: {r.reason}" for r in results)
            spec = min(specs, key=lambda s: s.segment_clearance)
            bound = lower_bounds[spec.segment_clearance]
            fallback = self.grid_search(grid, start, goal, p, spec, bound, t0 + p.time_limit)
            results.append(fallback)
            if fallback.xy is None:
                expansions = sum(r.expansions for r in results)
                raise NoPathFound(f"{fallback.reason} (lattice: {reasons})", expansions=expansions)
            found, search = [fallback], "grid"
        expansions = sum(r.expansions for r in results)
        best = min(found, key=lambda r: polyline_length(r.xy))
        spec = next(s for s in specs if s.precision == best.precision)
        path = self.to_path(grid, p, best, spec, start, results, expansions, time.process_time() - t0)
        return replace(path, info={**path.info, "search": search, "time_limit": p.time_limit})

    def grid_search(
        self,
        grid: OccupancyGrid,
        start: Pose2,
        goal: Pose2,
        p: LatticeParams,
        spec: SearchSpec,
        bound: GoalDistance,
        deadline: float,
    ) -> SearchResult:
        """The complete fallback: 8-connected A* on the fine cells that keep the search's segment clearance
        (cells.astar_cells, guided by the search's goal-distance bound, narrow cells costing more so the
        route keeps to the middle of passages), its cell path pruned into nodes that keep the rule
        (cells.prune_with_turns: segments keep the segment clearance, each node the clearance of its turn).
        The result's precision is the search's."""
        t0 = time.process_time()
        if not p.grid_fallback:
            return SearchResult(spec.precision, None, 0, 0.0, "lattice: no path (grid fallback off)")
        field = grid.distance_field()
        s_rc, g_rc = grid.world_to_cell(np.array([[start.x, start.y], [goal.x, goal.y]]))
        seg, twist = spec.segment_clearance, spec.node_clearance
        radius = relax_radius(p, grid)
        passable = passable_mask(
            field,
            seg,
            relaxed=seg - p.start_tolerance,
            anchors_rc=np.stack([s_rc, g_rc]),
            radius_cells=radius / grid.resolution,
        )
        heuristic = cell_heuristic(grid, bound)
        try:
            route = astar_cells(
                passable,
                (int(s_rc[0]), int(s_rc[1])),
                (int(g_rc[0]), int(g_rc[1])),
                grid.height * grid.width,
                cost=narrow_cost(field, seg, twist, 1.0),
                heuristic=heuristic,
                deadline=deadline,
                name=self.name,
                failure=lambda: self.no_path_reason(grid, start, goal, p, (spec,)),
            )
        except NoPathFound as exc:
            return SearchResult(spec.precision, None, exc.expansions, time.process_time() - t0, str(exc))
        if route.cells is None:
            reason = f"lattice: no path within the time limit of {p.time_limit:g} s of CPU"
            return SearchResult(spec.precision, None, route.expansions, time.process_time() - t0, reason)
        xy = grid.cell_to_world(route.cells if len(route.cells) > 1 else np.repeat(route.cells, 2, axis=0))
        xy[0], xy[-1] = (start.x, start.y), (goal.x, goal.y)
        anchors = xy[[0, -1]]
        lookup = ClearanceLookup.of(grid)
        spacing = sample_spacing(grid)
        node_lookup = lookup(xy)
        near = relaxed_requirement(xy, 0.0, p.start_tolerance, anchors, radius)

        def clear(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            return segments_clear(
                lookup,
                a,
                b,
                spacing,
                seg,
                relaxed=seg - p.start_tolerance,
                anchors=anchors,
                relax_radius=radius,
            )

        def node_clear(i: int, turns: np.ndarray) -> np.ndarray:
            need = np.maximum(spec.goal_radius, spec.rule.node(turns)) - near[i]
            return spec.rule.allows(node_lookup[i], need)

        pts = prune_with_turns(xy, clear, node_clear, None, 400)
        return SearchResult(spec.precision, pts, route.expansions, time.process_time() - t0)

    def no_path_reason(
        self, grid: OccupancyGrid, start: Pose2, goal: Pose2, p: LatticeParams, specs: tuple[SearchSpec, ...]
    ) -> str:
        """The message of a plan that no route allows: the clearance the loosest search needs along a segment
        and what the widest route offers, where (cells.widest_route)."""
        need = min(s.segment_clearance for s in specs)
        neck = widest_route(
            grid, np.array([start.x, start.y]), np.array([goal.x, goal.y]), relax_radius(p, grid)
        )
        return (
            f"lattice: no path: a route needs a clearance of {need:.3f} m, the widest one offers "
            f"{neck.clearance:.3f} m at ({neck.xy[0]:.2f}, {neck.xy[1]:.2f})"
        )

    def goal_distances(
        self, grid: OccupancyGrid, start: Pose2, goal: Pose2, p: LatticeParams, specs: tuple[SearchSpec, ...]
    ) -> dict[float, GoalDistance]:
        """One goal-distance lower bound per distinct segment clearance of the searches: one Dijkstra at the
        smallest clearance, restricted for each clearance c to the coarse cells that its own free set connects
        to the goal (a lower bound for it too, and +inf where it cannot pass). The restriction's free set is
        exact: a coarse cell is free when one of its fine cells looks up >= c (the Dijkstra's, one cell looser,
        joined rooms through doors no sample can pass, and a search then spent its budget to find out)."""
        anchors = np.array([[start.x, start.y], [goal.x, goal.y]])
        factor = max(1, int(round(p.heuristic_cell / grid.resolution)))
        relax = {
            "anchors": anchors,
            "relax_radius": relax_radius(p, grid),
            "block": block_max(grid.distance_field(), factor),
        }
        clearances = sorted({s.segment_clearance for s in specs})
        loosest = GoalDistance.build(
            grid,
            (goal.x, goal.y),
            clearances[0],
            p.heuristic_cell,
            relaxed=clearances[0] - p.start_tolerance,
            **relax,
        )
        out = {}
        res = grid.resolution  # coarse_free keeps cells one resolution below its clearance: add it back
        for c in clearances:
            free, _ = coarse_free(
                grid,
                (goal.x, goal.y),
                c + res,
                p.heuristic_cell,
                relaxed=c - p.start_tolerance + res,
                **relax,
            )
            out[c] = loosest.restricted(free, eight=True)
        return out

    def to_path(
        self,
        grid: OccupancyGrid,
        p: LatticeParams,
        best: SearchResult,
        spec: SearchSpec,
        start: Pose2,
        results: list[SearchResult],
        expansions: int,
        seconds: float,
    ) -> Path:
        xy = densify(best.xy, p.max_segment, grid, spec.node_clearance)
        if p.inflation == "paper":
            pn = inflate_precisions(grid, xy, p.robot_size, p.inflation_step)
        else:
            offset = self.robot.inradius + p.tunnel_margin
            pn = tunnel_precisions(grid, xy, p.robot_size, p.inflation_step, offset, 0.5 * grid.resolution)
        heads = headings_of(xy, start.theta)
        nodes = tuple(
            PathNode(
                float(x),
                float(y),
                float(h),
                float(q),
                float(self.s_max * min(1.0, q / p.full_speed_precision)),
            )
            for (x, y), h, q in zip(xy, heads, pn, strict=True)
        )
        per_p = {
            (f"{r.precision:g}" if i < len(p.precisions) else "grid"): {
                "success": r.xy is not None,
                "length": polyline_length(r.xy) if r.xy is not None else None,
                "expansions": r.expansions,
                "seconds": r.seconds,
                "reason": r.reason,
            }
            for i, r in enumerate(results)
        }
        return Path(
            nodes=nodes,
            length=polyline_length(xy),
            planner=self.name,
            precision=spec.precision,
            clearance_radius=spec.segment_clearance,
            expansions=expansions,
            plan_time=seconds,
            info={
                "cost": p.cost,
                "margin": p.margin,
                "goal_radius": spec.goal_radius,
                "node_clearance": spec.node_clearance,
                "per_precision": per_p,
            },
        )


def densify(xy: np.ndarray, max_segment: float, grid: OccupancyGrid, node_clearance: float) -> np.ndarray:
    """(M, 2) the polyline ``xy`` (N, 2) with collinear nodes inserted so segments are about max_segment (m)
    long. An inserted node is kept only where a node may stand (clearance >= node_clearance, m): the
    controller may have to twist there when the estimate's heading has drifted."""
    out = [xy[:1]]
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / max_segment - 1e-9)))
        inner = a + np.arange(1, n)[:, None] / n * (b - a)
        if len(inner):
            out.append(inner[grid.clearance_at(inner) >= node_clearance])
        out.append(b[None, :])
    return np.concatenate(out)


class LatticeSearch:
    """One A* search over the lattice at one precision factor.

    Nodes are tuples in one list (x, y m; heading index k; heading rad; g; parent; closed-set key) and the
    heap holds (priority, node index).
    A node's heading is start heading + k * angle_spacing; the children's offsets are computed once per k
    (:class:`~.children.ChildTable`)."""

    def __init__(
        self,
        params: LatticeParams,
        spec: SearchSpec,
        grid: OccupancyGrid,
        lookup: ClearanceLookup,
        lower_bound: GoalDistance,
        start: Pose2,
        goal: Pose2,
        budget: int,
        *,
        start_need: float | None = None,
        padded: PaddedField | None = None,
        twist_floor: float = 0.0,
        deadline: float = math.inf,
    ) -> None:
        self.p = params
        self.spec = spec
        self.grid = grid
        self.lookup = lookup
        self.lower_bound = lower_bound
        self.start = np.array([start.x, start.y])
        self.start_heading = start.theta
        self.goal = np.array([goal.x, goal.y])
        self.budget = budget
        self.deadline = deadline
        self.anchors = np.stack([self.start, self.goal])
        self.relaxed_node = spec.node_clearance - params.start_tolerance
        self.relaxed_segment = spec.segment_clearance - params.start_tolerance
        # a lattice node the search picks near start or goal (not the goal itself, which the user chose) must
        # still let the body twist: twist_floor is the body's circumradius plus the nearest-cell lookup's error
        self.relaxed_lattice_node = max(self.relaxed_node, twist_floor)
        self.start_need = self.relaxed_node if start_need is None else start_need
        self.relax_radius = relax_radius(params, grid)
        self.spacing = sample_spacing(grid)
        self.max_step = float(spec.radius.max())
        self.goal_fractions = segment_fractions(self.max_step, self.spacing)
        self.padded = PaddedField.of(lookup, self.max_step) if padded is None else padded
        radii = np.unique(spec.radius)
        self.table = ChildTable.build(np.unique(spec.delta), radii, spec.angle_spacing, self.spacing)
        # the start may turn to any heading (the robot twists in place before its first step)
        full = np.arange(-math.pi, math.pi - 1e-9, spec.angle_spacing)
        self.start_table = ChildTable.build(full, radii, spec.angle_spacing, self.spacing)
        n_headings = round(2.0 * math.pi / spec.angle_spacing)
        periodic = abs(n_headings * spec.angle_spacing - 2.0 * math.pi) < 1e-9
        self.n_headings = n_headings if periodic else 0
        self.fans: dict[int, Fan] = {}
        self.paper = params.cost == "paper"
        # default cost: every step costs at least (k_d + step_cost / max_step) times its length
        self.weighted_h = params.heuristic_weight * (params.k_d + params.step_cost / self.max_step)
        # what the parent needs for each child's turn there (its footprint or its twist circle)
        self.parent_need = np.maximum(spec.goal_radius, spec.rule.node(self.table.turn))
        self.parent_need_relaxed = np.where(
            np.abs(self.table.turn) > params.pass_turn,
            np.maximum(spec.node_clearance - params.start_tolerance, twist_floor),
            self.parent_need - params.start_tolerance,
        )
        self.motion = self.motion_cost(self.table.dist, self.table.turn)
        self.start_motion = self.motion_cost(self.start_table.dist, self.start_table.turn)
        self.q_heading = math.radians(params.closed_heading)
        self.n_sectors = max(1, round(2 * math.pi / self.q_heading))

    # --- the steps of the search ------------------------------------------------------------------------
    def heading(self, k: int) -> float:
        """Heading (rad) of heading index k."""
        return float(wrap_angle(self.start_heading + k * self.spec.angle_spacing))

    def fan(self, k: int) -> Fan:
        """The children's offsets at heading index k (memoized: a search visits few headings)."""
        fan = self.fans.get(k)
        if fan is None:
            fan = self.fans[k] = self.table.fan(self.heading(k), self.grid.resolution)
        return fan

    def sample_clearances(self, x: float, y: float, fan: Fan) -> np.ndarray:
        """(D, S) clearance lookups (m) of the samples along the fan's directions from (x, y)."""
        cell = self.padded.cell_of(x, y)
        if cell is None:  # a start off the map (only with zero clearance requirements)
            return self.lookup(fan.sample_xy + (x, y))
        return self.padded.at(cell, fan.sample_cells)

    def children(self, x: float, y: float, k: int, first: bool) -> tuple[np.ndarray, ...]:
        """Valid children of node (x, y, heading index k): (M, 2) positions (m), (M,) heading indices
        (-1 for the goal), (M,) turn (rad), (M,) motion cost, (M,) length (m), (M,) child clearance (m).
        Candidates on every circle, plus the goal itself when it is within the outer circle."""
        table = self.start_table if first else self.table
        fan = self.start_table.fan(self.heading(k), self.grid.resolution) if first else self.fan(k)
        vals = self.sample_clearances(x, y, fan)
        d_goal = math.hypot(self.goal[0] - x, self.goal[1] - y)
        if first or d_goal <= self.max_step + self.relax_radius:
            ok = self.relaxed_validity(table, fan.sample_xy + (x, y), vals)
        else:
            ok = table.valid(vals, self.spec.segment_clearance, self.spec.segment_clearance)
        if not first:  # the parent must hold the body for the turn it makes toward each child
            here = vals[0, 0]
            near = self.near_anchor(np.array([x, y]))
            ok &= here >= (self.parent_need_relaxed if near else self.parent_need) - EPS
        idx = np.flatnonzero(ok)
        pos = fan.child_xy[idx] + (x, y)
        heads = k + table.steps[idx]
        if self.n_headings:
            heads %= self.n_headings
        clr = table.at_children(vals, idx)
        motion = self.start_motion[idx] if first else self.motion[idx]
        out = (pos, heads, table.turn[idx], motion, table.dist[idx], clr)
        if 0.0 < d_goal <= self.max_step:
            goal = self.goal_child(x, y, k, d_goal, first)
            if goal is not None:
                out = tuple(np.concatenate([a, b]) for a, b in zip(out, goal, strict=True))
        return out

    def relaxed_validity(self, table: ChildTable, pts: np.ndarray, vals: np.ndarray) -> np.ndarray:
        """(K,) bool validity where, within relax_radius of start or goal, the requirements drop by
        start_tolerance. pts, vals: (D, S, 2) samples (m) and their (D, S) clearances (m)."""
        near = self.near_anchor(pts)
        seg_ok = (vals >= self.spec.segment_clearance) | (near & (vals >= self.relaxed_segment))
        return table.valid_per_sample(seg_ok, seg_ok)

    def near_anchor(self, pts: np.ndarray) -> np.ndarray:
        """(...,) bool: points (..., 2) within relax_radius of the start or the goal."""
        d2 = np.min(np.sum((pts[..., None, :] - self.anchors) ** 2, axis=-1), axis=-1)
        return d2 <= self.relax_radius**2

    def goal_child(
        self, x: float, y: float, k: int, d_goal: float, first: bool = False
    ) -> tuple[np.ndarray, ...] | None:
        """The goal as a child of (x, y, heading index k) when the segment to it is valid (the relaxed
        requirements apply: the goal is an anchor), in the layout of :meth:`children`; else None."""
        pts = (x, y) + self.goal_fractions[:, None] * (self.goal - (x, y))  # (S, 2)
        vals = self.lookup(pts)
        near = self.near_anchor(pts)
        seg_ok = (vals >= self.spec.segment_clearance) | (near & (vals >= self.relaxed_segment))
        end_ok = vals[-1] >= self.spec.node_clearance or (near[-1] and vals[-1] >= self.relaxed_node)
        if not (seg_ok.all() and end_ok):
            return None
        ang = math.atan2(self.goal[1] - y, self.goal[0] - x)
        turn = float(wrap_angle(ang - self.heading(k)))
        if not first:
            need = max(self.spec.goal_radius, float(self.spec.rule.node(turn)))
            relief = self.p.start_tolerance if near[0] else 0.0
            if vals[0] < need - relief - EPS:
                return None
        return (
            self.goal[None].copy(),
            np.array([-1], dtype=np.intp),
            np.array([turn]),
            self.motion_cost(np.array([d_goal]), np.array([turn])),
            np.array([d_goal]),
            vals[-1:],
        )

    def priorities(
        self,
        g_parent: float,
        parent: tuple[float, float],
        pos: np.ndarray,
        motion: np.ndarray,
        dist: np.ndarray,
        clr: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(g, priority) of the children (M, 2) m given their motion cost (M,), lengths (M,) m and clearances
        (M,) m. Paper: eq. 2 for g, eq. 4 = g + eq. 3. Default: g + weighted lower bound of the rest."""
        if self.paper:
            g = g_parent + motion + paper_clearance_cost(self.p, dist, clr)
            d_c = np.hypot(pos[:, 0] - self.goal[0], pos[:, 1] - self.goal[1])
            d_p = math.hypot(parent[0] - self.goal[0], parent[1] - self.goal[1])
            return g, g + self.p.k_h * (d_c - d_p) / self.p.robot_size
        g = g_parent + motion + default_clearance_cost(self.p, dist, clr)
        remaining = np.maximum(0.0, self.lower_bound(pos) - self.spec.goal_radius)
        return g, g + self.weighted_h * remaining

    def motion_cost(self, dist: np.ndarray, turn: np.ndarray) -> np.ndarray:
        """The cost's geometric part of steps of length dist (m) turning by turn (rad)."""
        return (paper_motion_cost if self.paper else default_motion_cost)(self.p, dist, turn)

    def failure(self, t0: float, reason: str, expansions: int = 0) -> SearchResult:
        return SearchResult(self.spec.precision, None, expansions, time.process_time() - t0, reason)

    def keys(self, pos: np.ndarray, heading: np.ndarray) -> list[int]:
        """Closed-set keys of nodes (M, 2) m, (M,) rad: the (x, y) closed_xy square and the closed_heading
        sector (round half to even, as Python's round), packed into one int each."""
        kxy = np.rint(pos / self.p.closed_xy).astype(np.int64)
        sector = np.rint(heading / self.q_heading).astype(np.int64) % self.n_sectors
        return ((kxy[:, 0] * KEY_SPAN + kxy[:, 1]) * self.n_sectors + sector).tolist()

    def run(self) -> SearchResult:
        """A* from the start until a node within the goal radius is popped (then :meth:`finish`), the
        budget is spent or the open list is empty."""
        t0 = time.process_time()
        spec = self.spec
        if self.lookup(self.start[None])[0] < self.start_need:
            return self.failure(t0, "start too close to an obstacle")
        if self.lookup(self.goal[None])[0] < self.relaxed_node:
            return self.failure(t0, "goal too close to an obstacle")
        # a start squeezed next to an obstacle may lie outside the bound's free cells: its surroundings count
        ring = self.start + self.relax_radius * np.stack([np.cos(RING), np.sin(RING)], axis=-1)
        if not np.isfinite(self.lower_bound(np.vstack([self.start[None], ring]))).any():
            return self.failure(t0, "goal not connected")
        # the nodes: (x m, y m, heading index, heading rad, g, parent, closed-set key)
        start_key = self.keys(self.start[None], np.array([self.heading(0)]))[0]
        nodes: list[tuple[float, float, int, float, float, int, int]] = [
            (float(self.start[0]), float(self.start[1]), 0, self.heading(0), 0.0, -1, start_key)
        ]
        heap: list[tuple[float, int]] = [(0.0, 0)]
        closed: set[int] = set()
        expansions = 0
        gx, gy = float(self.goal[0]), float(self.goal[1])
        goal_r2 = spec.goal_radius**2
        while heap:
            _, i = heapq.heappop(heap)
            x, y, k, h, g_parent, _, key = nodes[i]
            if key in closed:
                continue
            if (x - gx) ** 2 + (y - gy) ** 2 <= goal_r2:
                xy = self.finish(i, nodes)
                return SearchResult(spec.precision, xy, expansions, time.process_time() - t0)
            closed.add(key)
            expansions += 1
            if expansions > self.budget:
                return self.failure(t0, f"budget of {self.budget} expansions spent", expansions)
            if expansions & 63 == 0 and time.process_time() > self.deadline:
                return self.failure(t0, f"time limit reached after {expansions} expansions", expansions)
            pos, heads, turn, motion, dist, clr = self.children(x, y, k, i == 0)
            if len(pos) == 0:
                continue
            g, prio = self.priorities(g_parent, (x, y), pos, motion, dist, clr)
            finite = np.isfinite(prio)
            if not finite.all():  # children the lower bound cannot connect to the goal
                pos, heads, turn, g, prio = (a[finite] for a in (pos, heads, turn, g, prio))
            heading = wrap_angle(h + turn)
            for ckey, (cx, cy), ck, ch, cg, cp in zip(
                self.keys(pos, heading),
                pos.tolist(),
                heads.tolist(),
                heading.tolist(),
                g.tolist(),
                prio.tolist(),
                strict=True,
            ):
                if ckey not in closed:
                    heapq.heappush(heap, (cp, len(nodes)))
                    nodes.append((cx, cy, ck, ch, cg, i, ckey))
        return self.failure(t0, "search space exhausted", expansions)

    def finish(self, i: int, nodes: list[tuple]) -> np.ndarray:
        """The node chain start -> i (nodes as in :meth:`run`: x, y first, parent sixth), plus the goal itself
        when the last segment to it is valid, shortcut."""
        chain = [i]
        while nodes[chain[-1]][5] >= 0:
            chain.append(nodes[chain[-1]][5])
        xy = np.array([nodes[j][:2] for j in reversed(chain)])
        if np.hypot(*(xy[-1] - self.goal)) > 1e-9 and self.segments_ok(xy[-1], self.goal[None])[0]:
            xy = np.vstack([xy, self.goal])
        if len(xy) == 1:  # the start lies in the goal region and cannot see the goal itself
            xy = np.vstack([xy, xy])
        if self.p.shortcut and len(xy) > 2:
            xy = prune_line_of_sight(xy, self.shortcut_ok, window=len(xy))
        return xy

    def shortcut_ok(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(K,) bool: a shortcut a -> b[k] keeps the node clearance along its whole length (so it does not
        cut corners at the bare segment minimum; where none does, the lattice's own steps stay)."""
        return self.segments_ok(a, b, required=max(self.spec.segment_clearance, self.spec.node_clearance))

    def segments_ok(self, a: np.ndarray, b: np.ndarray, required: float | None = None) -> np.ndarray:
        """(K,) bool: segments a -> b[k] keep the segment clearance (or ``required``, m) and end at a valid
        node."""
        required = self.spec.segment_clearance if required is None else required
        seg = segments_clear(
            self.lookup,
            a,
            b,
            self.spacing,
            required,
            relaxed=self.relaxed_segment - self.spec.segment_clearance + required,
            anchors=self.anchors,
            relax_radius=self.relax_radius,
        )
        end = self.lookup(np.atleast_2d(b))
        d2 = np.min(np.sum((np.atleast_2d(b)[:, None, :] - self.anchors) ** 2, axis=-1), axis=-1)
        need = np.where(d2 <= self.relax_radius**2, self.relaxed_node, self.spec.node_clearance)
        return seg & (end >= need)
