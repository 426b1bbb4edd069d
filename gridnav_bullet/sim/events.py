"""Scheduled scene events: new obstacles and faults, triggered by time or by the robot's true position.

The runner calls :meth:`EventScheduler.poll` once per control step with the true pose; the scheduler fires
what is due and reverts timed faults when their duration ends. New obstacles go into the WORLD only (the
robot's map learns of them through its lidar). An obstacle is never spawned overlapping the robot: the
spawn waits until the robot has moved clear (an event says so).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ..geometry import Pose2
from ..interfaces import Event
from ..scene.schema import SPAWNS, EventSpec

#: metres added to the robot's circumradius when checking that a new obstacle does not overlap it
SPAWN_CLEARANCE = 0.05


@dataclass
class _Pending:
    spec: EventSpec
    index: int
    fired: bool = False
    ends_at: float | None = None
    deferred: bool = False


@dataclass
class EventScheduler:
    """Fires the scene's events. The callbacks are the simulator session's hooks (sim/session.py)."""

    specs: tuple[EventSpec, ...]
    spawn: Callable[[EventSpec, float], int]
    start_fault: Callable[[EventSpec, float], None]
    end_fault: Callable[[EventSpec, float], None]
    pending: list[_Pending] = field(init=False)
    spawned: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.pending = [_Pending(s, i) for i, s in enumerate(self.specs)]

    def poll(self, t: float, truth: Pose2) -> list[Event]:
        events: list[Event] = []
        for p in self.pending:
            s = p.spec
            if p.fired:
                if p.ends_at is not None and t >= p.ends_at:
                    self.end_fault(s, t)
                    p.ends_at = None
                    events.append(
                        Event(t, "fault_end", f"{s.type} ended", "info", {"index": p.index, "type": s.type})
                    )
                continue
            due = (s.at_time is not None and t >= s.at_time) or (
                s.when_near is not None and truth.distance_to(s.when_near) <= s.distance
            )
            if not due:
                continue
            if s.type in SPAWNS:
                from .world import ObstacleOverlap

                try:
                    body = self.spawn(s, t)
                except ObstacleOverlap:
                    if not p.deferred:
                        p.deferred = True
                        events.append(
                            Event(
                                t,
                                "spawn_deferred",
                                f"{s.name or s.type} would overlap the robot; waiting until it is clear",
                                "warning",
                                {"index": p.index},
                            )
                        )
                    continue
                p.fired = True
                self.spawned.append(body)
                events.append(
                    Event(
                        t,
                        "obstacle_spawned",
                        f"new obstacle {s.name or p.index} appeared",
                        "warning",
                        {
                            "index": p.index,
                            "rect": list(s.rect or ()),
                            "moving": s.type == "moving_obstacle",
                            "velocity": list(s.velocity or ()),
                        },
                    )
                )
            else:
                self.start_fault(s, t)
                p.fired = True
                p.ends_at = t + s.duration if s.duration > 0 else None
                events.append(
                    Event(
                        t,
                        "fault",
                        f"fault {s.type} (value {s.value:g}, duration {s.duration:g} s)",
                        "warning",
                        {"index": p.index, "type": s.type, "value": s.value, "duration": s.duration},
                    )
                )
        return events


def keep_clear_circle(truth: Pose2, radius: float) -> tuple[float, float, float]:
    return (truth.x, truth.y, radius + SPAWN_CLEARANCE)
