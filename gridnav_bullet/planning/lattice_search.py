"""The lattice A* kernel (section 3 of the paper, DESIGN.md 1.2): one search at one precision factor P.

The search runs over nodes (x, y, heading) whose children lie on two concentric circles around the parent
within +/- theta_m of its heading, from a start to a goal, on the grid fields it is given; out come the node
positions or a typed failure, and the expansions spent.

What lives here and what does not, in the manner of OMPL (a planner's search kept apart from the state
validity checker and from the code that decides what to plan and what to do with the result):

- the search itself: :class:`LatticeSearch`, its children (children.ChildTable), its costs (eqs. 2-4 and the
  default cost), its closed set, its goal test and its line-of-sight shortcut of the node chain;
- the validity rule it asks is ``gridnav_bullet.clearance.ClearanceRule``, carried by :class:`SearchSpec` as
  distance-field requirements (m): the search tests lookups against them, it does not decide them;
- the policy is in planning/lattice.py: which precisions to search, the margins and their fallback, the
  fine-grid fallback, start snapping, the expansion budget, node inflation and the output Path. This module
  imports nothing from it: :class:`LatticeConfig` holds the parameters a search reads.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Generator
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..clearance import EPS, ClearanceRule
from ..geometry import Pose2, wrap_angle
from .children import ChildTable, Fan, PaddedField
from .far_expansion import KEY_SPAN, FarExpansion, Node, Rows, run_searches
from .fields import (
    SAMPLE_SPACING_CELLS,
    ClearanceLookup,
    GoalDistance,
    farthest_clear,
    prune_line_of_sight,
    relaxed_requirement,
    segment_fractions,
    segments_clear,
)
from .start_twist import StartTwist

#: directions (rad) sampled around a start to test its connection to the goal
RING = np.linspace(-math.pi, math.pi, 16, endpoint=False)


@dataclass(frozen=True)
class LatticeConfig:
    """The lattice parameters one search reads (the policy's LatticeParams documents each): robot_size R
    (m); theta_m, angle_step (deg); radii (units of R); the cost (``default`` or ``paper``) and its gains
    k_d, k_r, k_o, k_h, step_cost (m) and heuristic_weight; start_tolerance (m, how much less clearance the
    surroundings of start and goal may have); the closed set's closed_xy (m) and closed_heading (deg);
    shortcut (drop the nodes the line of sight between their neighbours makes redundant)."""

    robot_size: float
    theta_m: float
    radii: tuple[float, float]
    angle_step: float
    cost: Literal["default", "paper"]
    k_d: float
    k_r: float
    k_o: float
    k_h: float
    step_cost: float
    heuristic_weight: float
    start_tolerance: float
    closed_xy: float
    closed_heading: float
    shortcut: bool


def default_step_cost(
    c: LatticeConfig, dist: np.ndarray, turn: np.ndarray, clearance: np.ndarray
) -> np.ndarray:
    """Default cost of the steps parent -> child (m-equivalent, every term >= 0):
    k_d D + k_r R |dtheta| / theta_m + step_cost + k_o D max(0, 1 - O(c) / R).

    Long steps win through the fixed step cost, little rotation through the second term, clearance through
    the last (a step ending close to an obstacle costs up to (1 + k_o) times its length). Every step costs at
    least k_d D, so k_d times a lower bound of the remaining path length is an admissible heuristic."""
    return default_motion_cost(c, dist, turn) + default_clearance_cost(c, dist, clearance)


def default_motion_cost(c: LatticeConfig, dist: np.ndarray, turn: np.ndarray) -> np.ndarray:
    """The part of :func:`default_step_cost` fixed by the step's geometry (D m, dtheta rad)."""
    return c.k_d * dist + c.k_r * c.robot_size * np.abs(turn) / math.radians(c.theta_m) + c.step_cost


def default_clearance_cost(c: LatticeConfig, dist: np.ndarray, clearance: np.ndarray) -> np.ndarray:
    """The clearance part of :func:`default_step_cost`: k_o D max(0, 1 - O(c) / R)."""
    return c.k_o * dist * np.maximum(0.0, 1.0 - clearance / c.robot_size)


def paper_step_cost(
    c: LatticeConfig, dist: np.ndarray, turn: np.ndarray, clearance: np.ndarray
) -> np.ndarray:
    """Eq. 2's increment f(c) - f(p) = -K_d D / R + K_r dtheta / theta_m - K_o O(c) / R (negative terms and
    all, as printed)."""
    return paper_motion_cost(c, dist, turn) + paper_clearance_cost(c, dist, clearance)


def paper_motion_cost(c: LatticeConfig, dist: np.ndarray, turn: np.ndarray) -> np.ndarray:
    """The part of :func:`paper_step_cost` fixed by the step's geometry: -K_d D / R + K_r dtheta / theta_m."""
    return -c.k_d * dist / c.robot_size + c.k_r * np.abs(turn) / math.radians(c.theta_m)


def paper_clearance_cost(c: LatticeConfig, dist: np.ndarray, clearance: np.ndarray) -> np.ndarray:
    """The clearance part of :func:`paper_step_cost`: -K_o O(c) / R."""
    return -c.k_o * clearance / c.robot_size


def relax_radius(start_tolerance: float, resolution: float) -> float:
    """Distance (m) from start and goal within which the requirements drop by start_tolerance (m), on a grid
    of ``resolution`` m cells."""
    return start_tolerance + 2.0 * resolution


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

    @staticmethod
    def at(lattice: LatticeConfig, rule: ClearanceRule, precision: float) -> SearchSpec:
        """The lattice at one precision: circles of radii R x radii, headings every P angle_step within
        +/- theta_m (so a smaller P gives more candidates, as the paper says), the requirements of ``rule``
        (already on the grid: its allowance set) and of P R."""
        pr = precision * lattice.robot_size
        n_side = max(1, int(math.ceil(lattice.theta_m / (precision * lattice.angle_step) - 1e-9)))
        delta = np.deg2rad(np.linspace(-lattice.theta_m, lattice.theta_m, 2 * n_side + 1))
        radii = lattice.robot_size * np.asarray(lattice.radii, dtype=float)
        dd, rr = np.meshgrid(delta, radii)
        return SearchSpec(
            precision=precision,
            rule=rule,
            node_clearance=max(pr, rule.twist()),
            segment_clearance=max(pr, rule.segment()),
            goal_radius=pr,
            angle_spacing=math.radians(lattice.theta_m) / n_side,
            delta=dd.ravel(),
            radius=rr.ravel(),
        )


@dataclass(frozen=True, eq=False)
class SearchFields:
    """The grid fields a search reads: the distance-field lookup (m), the same field padded for the
    children's samples (children.PaddedField) and the goal-distance lower bound (m) that guides it."""

    lookup: ClearanceLookup
    padded: PaddedField
    lower_bound: GoalDistance


@dataclass(frozen=True)
class SearchQuery:
    """Where one search goes and what it may spend: start and goal poses (map frame, m, rad; the start's
    heading is the lattice's heading index 0), the expansion budget, the clearance (m) the start itself needs
    (None: the relaxed node clearance), twist_floor (m, the least clearance of a lattice node near start or
    goal, where the body must still twist) and the process_time (s) after which the search stops."""

    start: Pose2
    goal: Pose2
    budget: int
    start_need: float | None = None
    twist_floor: float = 0.0
    deadline: float = math.inf
    start_twist: StartTwist | None = None


#: why a search found no path
FailureKind = Literal["start_blocked", "goal_blocked", "not_connected", "budget", "time_limit", "exhausted"]


@dataclass(frozen=True)
class SearchFailure:
    """A search's failure: its kind and the message that plans and errors quote."""

    kind: FailureKind
    reason: str


@dataclass(frozen=True)
class SearchResult:
    """One search's outcome: (N, 2) node positions (m) from start to goal, or None with the failure; the
    expansions it made and its CPU time (s)."""

    precision: float
    xy: np.ndarray | None
    expansions: int
    seconds: float
    failure: SearchFailure | None = None

    @property
    def reason(self) -> str:
        """The failure's message ("" for a path)."""
        return "" if self.failure is None else self.failure.reason


class LatticeSearch:
    """One A* search over the lattice at one precision factor (build it, then :meth:`run`).

    Nodes are tuples in one list (x, y m; heading index k; heading rad; g; parent; closed-set key) and the
    heap holds (priority, node index).
    A node's heading is start heading + k * angle_spacing; the children's offsets are computed once per k
    (:class:`~.children.ChildTable`)."""

    def __init__(
        self, lattice: LatticeConfig, spec: SearchSpec, fields: SearchFields, query: SearchQuery
    ) -> None:
        self.p = lattice
        self.spec = spec
        self.lookup = fields.lookup
        self.lower_bound = fields.lower_bound
        self.resolution = fields.lookup.resolution
        self.start = np.array([query.start.x, query.start.y])
        self.start_heading = query.start.theta
        self.goal = np.array([query.goal.x, query.goal.y])
        self.budget = query.budget
        self.deadline = query.deadline
        self.anchors = np.stack([self.start, self.goal])
        self.relaxed_node = spec.node_clearance - lattice.start_tolerance
        self.relaxed_segment = spec.segment_clearance - lattice.start_tolerance
        # a lattice node the search picks near start or goal (not the goal itself, which the user chose) must
        # still let the body twist: twist_floor is the body's circumradius plus the nearest-cell lookup's error
        twist_floor = query.twist_floor
        self.relaxed_lattice_node = max(self.relaxed_node, twist_floor)
        self.start_need = self.relaxed_node if query.start_need is None else query.start_need
        self.relax_radius = relax_radius(lattice.start_tolerance, self.resolution)
        self.spacing = SAMPLE_SPACING_CELLS * self.resolution  # fields.sample_spacing of the lookup's grid
        self.max_step = float(spec.radius.max())
        self.goal_fractions = segment_fractions(self.max_step, self.spacing)
        self.padded = fields.padded
        radii = np.unique(spec.radius)
        self.table = ChildTable.build(np.unique(spec.delta), radii, spec.angle_spacing, self.spacing)
        # the start may turn to any heading (the robot twists in place before its first step)
        full = np.arange(-math.pi, math.pi - 1e-9, spec.angle_spacing)
        self.start_table = ChildTable.build(full, radii, spec.angle_spacing, self.spacing)
        self.start_twist = query.start_twist
        self.start_blocked = (
            None
            if query.start_twist is None
            else query.start_twist.blocked(self.start_table.turn, spec.rule.pass_turn)
        )
        n_headings = round(2.0 * math.pi / spec.angle_spacing)
        periodic = abs(n_headings * spec.angle_spacing - 2.0 * math.pi) < 1e-9
        self.n_headings = n_headings if periodic else 0
        self.fans: dict[int, Fan] = {}
        self.paper = lattice.cost == "paper"
        # default cost: every step costs at least (k_d + step_cost / max_step) times its length
        self.weighted_h = lattice.heuristic_weight * (lattice.k_d + lattice.step_cost / self.max_step)
        # what the parent needs for each child's turn there (its footprint or its twist circle)
        self.parent_need = np.maximum(spec.goal_radius, spec.rule.node(self.table.turn))
        self.parent_need_relaxed = np.where(
            np.abs(self.table.turn) > spec.rule.pass_turn,
            np.maximum(spec.node_clearance - lattice.start_tolerance, twist_floor),
            self.parent_need - lattice.start_tolerance,
        )
        self.motion = self.motion_cost(self.table.dist, self.table.turn)
        self.start_motion = self.motion_cost(self.start_table.dist, self.start_table.turn)
        self.q_heading = math.radians(lattice.closed_heading)
        self.n_sectors = max(1, round(2 * math.pi / self.q_heading))
        self.far = (
            None
            if self.paper
            else FarExpansion(
                table=self.table,
                fan=self.fan,
                n_headings=self.n_headings,
                padded=self.padded,
                segment_clearance=spec.segment_clearance,
                parent_need=self.parent_need,
                parent_need_relaxed=self.parent_need_relaxed,
                motion=self.motion,
                k_o=lattice.k_o,
                robot_size=lattice.robot_size,
                bound=self.lower_bound,
                goal_radius=spec.goal_radius,
                weighted_h=self.weighted_h,
                closed_xy=lattice.closed_xy,
                q_heading=self.q_heading,
                n_sectors=self.n_sectors,
                anchors=self.anchors,
                relax_radius=self.relax_radius,
                beyond=self.max_step + self.relax_radius,
            )
        )

    # --- the steps of the search ------------------------------------------------------------------------
    def heading(self, k: int) -> float:
        """Heading (rad) of heading index k."""
        return float(wrap_angle(self.start_heading + k * self.spec.angle_spacing))

    def fan(self, k: int) -> Fan:
        """The children's offsets at heading index k (memoized: a search visits few headings)."""
        fan = self.fans.get(k)
        if fan is None:
            fan = self.fans[k] = self.table.fan(self.heading(k), self.resolution)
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
        fan = self.start_table.fan(self.heading(k), self.resolution) if first else self.fan(k)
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
        if first and self.start_blocked is not None:
            ok &= ~self.start_blocked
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
        seg_ok = vals >= self.spec.segment_clearance
        maybe = ~seg_ok & (vals >= self.relaxed_segment)  # where nearness to an anchor decides
        if maybe.any():
            seg_ok[maybe] = self.near_anchor(pts[maybe])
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
        twist = self.start_twist
        if first and twist is not None and twist.blocked(np.array([turn]), self.spec.rule.pass_turn)[0]:
            return None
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

    def failure(self, t0: float, kind: FailureKind, reason: str, expansions: int = 0) -> SearchResult:
        seconds = time.process_time() - t0
        return SearchResult(self.spec.precision, None, expansions, seconds, SearchFailure(kind, reason))

    def keys(self, pos: np.ndarray, heading: np.ndarray) -> list[int]:
        """Closed-set keys of nodes (M, 2) m, (M,) rad: the (x, y) closed_xy square and the closed_heading
        sector (round half to even, as Python's round), packed into one int each."""
        kxy = np.rint(pos / self.p.closed_xy).astype(np.int64)
        sector = np.rint(heading / self.q_heading).astype(np.int64) % self.n_sectors
        return ((kxy[:, 0] * KEY_SPAN + kxy[:, 1]) * self.n_sectors + sector).tolist()

    def run(self) -> SearchResult:
        """A* from the start until a node within the goal radius is popped (then :meth:`finish`), the
        budget is spent or the open list is empty."""
        return run_searches([self])[0]

    def steps(self) -> Generator[Node, Rows | None, SearchResult]:
        """The A* of :meth:`run`, one far node at a time: it yields each node that the batched far
        expansion takes (far_expansion.FarExpansion: not the start, farther from the goal than the outer
        circle plus relax_radius, the default cost) as (x, y, heading index, heading, g) and takes back its
        children's rows (None: the general path expands it); returns the result."""
        t0 = time.process_time()
        spec = self.spec
        if self.lookup(self.start[None])[0] < self.start_need:
            return self.failure(t0, "start_blocked", "start too close to an obstacle")
        if self.lookup(self.goal[None])[0] < self.relaxed_node:
            return self.failure(t0, "goal_blocked", "goal too close to an obstacle")
        # a start squeezed next to an obstacle may lie outside the bound's free cells: its surroundings count
        ring = self.start + self.relax_radius * np.stack([np.cos(RING), np.sin(RING)], axis=-1)
        if not np.isfinite(self.lower_bound(np.vstack([self.start[None], ring]))).any():
            return self.failure(t0, "not_connected", "goal not connected")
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
                return self.failure(t0, "budget", f"budget of {self.budget} expansions spent", expansions)
            if expansions & 63 == 0 and time.process_time() > self.deadline:
                reason = f"time limit reached after {expansions} expansions"
                return self.failure(t0, "time_limit", reason, expansions)
            far = self.far
            if far is not None and i != 0 and math.hypot(gx - x, gy - y) > far.beyond:
                rows = yield (x, y, k, h, g_parent)
                if rows is not None:
                    for (cx, cy, ch, cg, cp), (ckey, ck) in zip(*rows, strict=True):
                        if cp < math.inf and ckey not in closed:  # +inf: the bound cannot reach the goal
                            heapq.heappush(heap, (cp, len(nodes)))
                            nodes.append((cx, cy, ck, ch, cg, i, ckey))
                    continue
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
        return self.failure(t0, "exhausted", "search space exhausted", expansions)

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
            valid = self.ends_ok(xy)  # each chain node as the end of a shortcut, once

            def farthest(i: int, js: np.ndarray) -> int:
                return self.farthest_shortcut(xy[i], xy[js], valid[js])

            xy = prune_line_of_sight(xy, farthest, window=len(xy))
        return xy

    def shortcut_clearance(self) -> float:
        """The clearance (m) a shortcut keeps along its whole length: the node clearance (at least the
        segment's), so shortcuts do not cut corners at the bare segment minimum; where none keeps it, the
        lattice's own steps stay."""
        return max(self.spec.segment_clearance, self.spec.node_clearance)

    def farthest_shortcut(self, a: np.ndarray, b: np.ndarray, valid: np.ndarray | None = None) -> int:
        """The index of the last b[k] (b: (K, 2) m) that a shortcut from a may reach, -1 when none: the
        segment keeps :meth:`shortcut_clearance` (relaxed near start and goal) and b[k] is a valid node
        (fields.farthest_clear, the verdicts of :meth:`segments_ok` at that clearance). valid: the (K,)
        :meth:`ends_ok` of b, when the caller has it. From the start, b[k] must also lie at a bearing the start
        may twist to (StartTwist)."""
        required = self.shortcut_clearance()
        candidates = self.ends_ok(b) if valid is None else valid.copy()
        if self.start_twist is not None and np.array_equal(a, self.start):
            d = np.atleast_2d(b) - a
            turns = wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - self.start_heading)
            candidates &= ~self.start_twist.blocked(turns, self.spec.rule.pass_turn)
        return farthest_clear(
            self.lookup,
            a,
            b,
            self.spacing,
            required,
            relaxed=self.relaxed_segment - self.spec.segment_clearance + required,
            anchors=self.anchors,
            relax_radius=self.relax_radius,
            candidates=candidates,
        )

    def ends_ok(self, b: np.ndarray) -> np.ndarray:
        """(K,) bool: the points b (K, 2) are valid nodes (the relaxed node clearance near start and goal)."""
        pts = np.atleast_2d(b)
        need = relaxed_requirement(
            pts, self.spec.node_clearance, self.relaxed_node, self.anchors, self.relax_radius
        )
        return self.lookup(pts) >= need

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
        return seg & self.ends_ok(b)
