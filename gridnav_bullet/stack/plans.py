"""New plans: their events, what held safety stops teach them, and the check that no replan repeats the plan
a stop met.

Each new path gets a ``plan`` or ``replan`` event (and ``plan_margin_fallback`` when the planner fell back to
its configured margins).

A safety stop that holds (the ``safety_replan`` recovery turns it into a replan) leaves its lesson here: the
scan points inside the stop zone, placed in the map by the estimate then, and the plan that drove into them.
Before each plan the navigator hands the points and the stop zone's margin to a planner that takes them
(interfaces.StopAware: the lattice then begins no plan with a twist that sweeps the body over them). After
each replan from a held stop it compares the new plan with the one that met the stop: the same route from
the same place would meet the same stop, and the event ``same_plan_after_stop`` says so (the scenario
matrix counts such a run as failed, gridnav_bullet/testing/matrix.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry import Pose2
from ..interfaces import Event, Path

#: the points kept (the newest), m of a start that is "the same place", m between nodes that are "the same"
MAX_POINTS = 2000
SAME_START = 0.1
SAME_NODE = 0.05


@dataclass
class StopMemory:
    """The held stops of one run. margin (m): the stop zone's growth of the body (safety.margin)."""

    margin: float
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # map frame, m
    _plan: Path | None = field(default=None, init=False)  # the plan in force
    _stop: tuple[Pose2, Path] | None = field(default=None, init=False)  # where the last held stop was

    def held(self, base_points: np.ndarray, pose: Pose2) -> None:
        """A held stop at the estimate ``pose``: its (K, 2) base_link points (m) are learnt."""
        self.points = np.vstack([self.points, pose.apply(base_points)])[-MAX_POINTS:]
        self._stop = None if self._plan is None else (pose, self._plan)

    def why_stuck(self) -> str:
        """What the plan in force says about the way out of a held stop ("" when nothing): appended to a
        safety give-up's reason."""
        refused = "" if self._plan is None else str(self._plan.info.get("first_twist_refused", ""))
        return f"; the last plan: {refused}" if refused else ""

    def planned(self, t: float, path: Path, start: Pose2) -> list[Event]:
        """A new plan from ``start``: the event ``same_plan_after_stop`` when it is the first plan after a held
        stop, starts where the stop held and follows the stopped plan's route (each of its next nodes within
        SAME_NODE of one of the stopped plan's nodes)."""
        self._plan, stop = path, self._stop
        self._stop = None
        if stop is None or len(path.nodes) < 2:
            return []
        pose, before = stop
        if math.hypot(start.x - pose.x, start.y - pose.y) > SAME_START:
            return []
        new = np.array([(q.x, q.y) for q in path.nodes[1:4]])
        old = np.array([(q.x, q.y) for q in before.nodes])
        gaps = np.min(np.hypot(*(new[:, None, :] - old[None, :, :]).transpose(2, 0, 1)), axis=1)
        if not np.all(gaps <= SAME_NODE):
            return []
        return [
            Event(
                t,
                "same_plan_after_stop",
                f"the replan after the safety stop held at ({pose.x:.2f}, {pose.y:.2f}) follows the same route "
                f"(next node ({new[0, 0]:.2f}, {new[0, 1]:.2f})): it meets the same stop",
                "error",
                {"x": pose.x, "y": pose.y, "points": len(self.points)},
            )
        ]


def plan_events(t: float, path: Path, first: bool) -> list[Event]:
    """The ``plan``/``replan`` event of a new path, and ``plan_margin_fallback`` when the planner fell back."""
    events = [
        Event(
            t,
            "plan" if first else "replan",
            f"{'planned' if first else 'replanned'} {len(path.nodes)} nodes, {path.length:.2f} m",
            "info",
            {
                "nodes": len(path.nodes),
                "length": path.length,
                "expansions": path.expansions,
                "precision": path.precision,
            },
        )
    ]
    refused = path.info.get("first_twist_refused")
    if refused:
        events.append(Event(t, "first_twist_refused", f"the plan's first twist: {refused}", "warning", {}))
    fallback = path.info.get("fallback")
    if fallback:
        events.append(
            Event(
                t,
                "plan_margin_fallback",
                "no path at the localizer's margin; planned at the configured one",
                "warning",
                {"reason": str(fallback)},
            )
        )
    return events
