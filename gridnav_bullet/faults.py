"""The scheduled faults: one table of handlers keyed by fault type, each a start and an end.

A handler acts on the simulator session (:class:`gridnav_bullet.sim.session.SimSession`: its lidar, robot and
the faults it applies itself, ``odometry_bias`` and ``push_force``). The scene's event types are the spawn
types and this table's keys (``scene.EVENT_TYPES``), so a new fault is one entry here. This module imports
nothing of the simulator: scenes validate their events without pybullet.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .geometry import Pose2

if TYPE_CHECKING:
    from .scene import EventSpec
    from .sim.session import SimSession

#: the event types that put a box into the world (the rest are faults, :data:`FAULTS`)
SPAWNS = ("spawn_obstacle", "moving_obstacle")


def _nothing(session: SimSession, spec: EventSpec) -> None:
    return None


@dataclass(frozen=True)
class FaultHandler:
    """What a fault type does when it starts and when its duration ends."""

    start: Callable[[SimSession, EventSpec], None]
    end: Callable[[SimSession, EventSpec], None] = _nothing


def _start_wheel_slip(s: SimSession, spec: EventSpec) -> None:
    if s.wheel_friction is None:
        s.wheel_friction = s.robot.wheel_friction()
    s.robot.set_wheel_friction(spec.value)


def _end_wheel_slip(s: SimSession, spec: EventSpec) -> None:
    if s.wheel_friction is not None:
        s.robot.set_wheel_friction(s.wheel_friction)


def _start_kidnap(s: SimSession, spec: EventSpec) -> None:
    assert spec.pose is not None  # EventSpec requires it
    s.robot.teleport(Pose2(*spec.pose))


def _start_push(s: SimSession, spec: EventSpec) -> None:
    s.push_force = (spec.value, 0.0) if spec.velocity is None else tuple(spec.velocity)  # type: ignore[assignment]


def _set(
    name: str, value: Callable[[SimSession, EventSpec], object]
) -> Callable[[SimSession, EventSpec], None]:
    def handler(s: SimSession, spec: EventSpec) -> None:
        setattr(s, name, value(s, spec))

    return handler


#: fault type -> its handler (docs/faults.md describes each); the order is the one error messages list
FAULTS: dict[str, FaultHandler] = {
    "lidar_blackout": FaultHandler(
        lambda s, e: s.lidar.set_fault(blackout=True), lambda s, e: s.lidar.set_fault(blackout=False)
    ),
    "beam_dropout": FaultHandler(
        lambda s, e: s.lidar.set_fault(dropout=e.value),
        lambda s, e: s.lidar.set_fault(dropout=s.lidar_params.dropout),
    ),
    "spurious_returns": FaultHandler(
        lambda s, e: s.lidar.set_fault(spurious=e.value), lambda s, e: s.lidar.set_fault(spurious=0.0)
    ),
    "wheel_slip": FaultHandler(_start_wheel_slip, _end_wheel_slip),
    "odometry_bias": FaultHandler(
        _set("odometry_bias", lambda s, e: e.value), _set("odometry_bias", lambda s, e: 0.0)
    ),
    "kidnap": FaultHandler(_start_kidnap),
    "push": FaultHandler(_start_push, _set("push_force", lambda s, e: None)),
}
