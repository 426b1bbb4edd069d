"""The clearance rule: how far from obstacles the robot's centre must stay, for every planner and controller.

One object, built from the robot's geometry, answers three questions (docs/planning.md, "Clearance"):

- a segment the body drives straight along (heading along the segment) needs the body's half width;
- a node the body passes with a heading change within ``pass_turn`` (E_theta: the controller drives on without
  twisting) needs the footprint it sweeps while its heading is off by that much, a sin(t) + b cos(t) for the
  half extents (a, b) and the turn t;
- a node where the body twists in place needs the swept circle, the circumradius. A robot that turns while
  driving (pure pursuit, ``in_place_turn`` larger than pi / 4) sweeps a sin(t) + b cos(t) up to t = pi / 4,
  where that reaches the circumradius.

To each of them the rule adds the same margin: ``allowance`` (m, one grid cell: the planners set it to the
map's resolution) plus ``margin`` (m) plus min(``std_factor`` sigma, ``max_std_margin``) for the estimate's
position std sigma (m). The values are distance-field lookups (cell centre to the nearest occupied cell
centre, m; planning/fields.py): a point's lookup exceeds its true clearance from axis-aligned cell walls by at
most one cell, which the allowance takes back. So with margin 0 and sigma 0, on 0.05 m cells, a 0.6 m gap
(a lookup of 0.30 m at its centre) holds the 0.5 m body: 0.25 m half width + 0.05 m allowance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .interfaces import RobotGeometry
from .params import require

#: E_theta (rad): the largest heading change at a node that the paper's controller passes without twisting
PASS_TURN = 0.1

#: tolerance (m) of the rule's comparisons: lookups are multiples of the resolution, sums of floats are not
EPS = 1e-9


def std_widened(base: float, std_factor: float, position_std: float, cap: float) -> float:
    """min(base + std_factor sigma, cap) (m): a tolerance that grows with the estimate's position std sigma
    (m), capped (the controllers' "this scan point is a known wall" tolerance)."""
    return min(base + std_factor * max(position_std, 0.0), cap)


@dataclass(frozen=True)
class ClearanceRule:
    """half_length, half_width: the body's half extents a, b (m). margin (m): added everywhere, with
    allowance (m, the map's resolution: see the module's docstring).
    std_factor, max_std_margin (m): the uncertainty term min(std_factor sigma, max_std_margin). pass_turn (rad):
    the largest heading change at a node that the body passes without twisting (E_theta). in_place_turn (rad):
    beyond this turn the robot twists in place (the tunnel controller: pass_turn; pure pursuit: its
    rotate_angle); below it, it turns while driving and sweeps a sin(t) + b cos(t)."""

    half_length: float
    half_width: float
    margin: float
    std_factor: float = 0.0
    max_std_margin: float = 0.25
    pass_turn: float = PASS_TURN
    in_place_turn: float | None = None  # None: the same as pass_turn
    allowance: float = 0.0

    def __post_init__(self) -> None:
        require(self.half_length > 0.0 and self.half_width > 0.0, "half_extent", "must be positive (m)")
        require(self.margin >= 0.0, "margin", "must be >= 0 (m)")
        require(self.allowance >= 0.0, "allowance", "must be >= 0 (m)")
        require(self.std_factor >= 0.0, "std_factor", "must be >= 0")
        require(self.max_std_margin >= 0.0, "max_std_margin", "must be >= 0 (m)")
        require(0.0 <= self.pass_turn < math.pi / 2, "pass_turn", "must be within [0, pi/2) (rad)")

    @staticmethod
    def of(robot: RobotGeometry, margin: float, **kw: float) -> ClearanceRule:
        """The rule for ``robot``'s body (its half extents) with ``margin`` (m) and the other fields."""
        return ClearanceRule(robot.half_extent[0], robot.half_extent[1], margin, **kw)

    # --- the body ---------------------------------------------------------------------------------------
    @property
    def circumradius(self) -> float:
        """Radius (m) of the circle the body sweeps when it twists in place."""
        return math.hypot(self.half_length, self.half_width)

    @property
    def inradius(self) -> float:
        """The body's half width (m): what a straight drive needs on each side."""
        return min(self.half_length, self.half_width)

    def swept_half_width(self, turn: np.ndarray | float) -> np.ndarray:
        """Half width (m) of the footprint swept when the heading is off the segment by up to |turn| (rad):
        a sin(t) + b cos(t) with t = min(|turn|, pi / 4) (at pi / 4 it reaches the circumradius, for a square;
        for any rectangle the maximum over t is the circumradius)."""
        t = np.minimum(np.abs(np.asarray(turn, dtype=float)), math.atan2(self.half_length, self.half_width))
        return self.half_length * np.sin(t) + self.half_width * np.cos(t)

    # --- the margin -------------------------------------------------------------------------------------
    def total_margin(self, position_std: float = 0.0) -> float:
        """allowance + margin + min(std_factor sigma, max_std_margin) (m) for the position std sigma (m)."""
        return (
            self.allowance + self.margin + min(self.std_factor * max(position_std, 0.0), self.max_std_margin)
        )

    # --- the requirements (distance-field lookups, m) ---------------------------------------------------
    def segment(self, position_std: float = 0.0) -> float:
        """What every sample of a straight segment needs."""
        return self.inradius + self.total_margin(position_std)

    def twist(self, position_std: float = 0.0) -> float:
        """What a node where the body twists in place needs."""
        return self.circumradius + self.total_margin(position_std)

    def node(self, turn: np.ndarray | float, position_std: float = 0.0) -> np.ndarray:
        """(...,) what a node with heading change ``turn`` (rad, any shape) needs: the swept footprint up to
        ``pass_turn`` (and, for a robot that turns while driving, up to ``in_place_turn``), the twist circle
        beyond."""
        turn = np.abs(np.asarray(turn, dtype=float))
        limit = self.pass_turn if self.in_place_turn is None else max(self.pass_turn, self.in_place_turn)
        body = np.where(turn <= limit + EPS, self.swept_half_width(turn), self.circumradius)
        return body + self.total_margin(position_std)

    def on_grid(self, resolution: float) -> ClearanceRule:
        """This rule with the allowance of a grid of ``resolution`` m cells."""
        return replace(self, allowance=resolution)

    def allows(self, clearance: np.ndarray | float, required: np.ndarray | float) -> np.ndarray:
        """(...,) bool: a lookup ``clearance`` meets ``required`` (both m), to the rule's tolerance."""
        return np.asarray(clearance) >= np.asarray(required) - EPS
