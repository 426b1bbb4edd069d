"""The scheduled faults: one table of handlers keyed by fault type, each a start and an end.

A handler acts on the simulator session (:class:`FaultTarget`, which
:class:`gridnav_bullet.sim.session.SimSession` is: its lidar, robot and the faults it applies itself,
``odometry_bias`` and ``push_force``). The scene's event types are the spawn types and the fault names
(:data:`gridnav_bullet.scene.schema.FAULT_TYPES`, validated without the simulator); this table has one handler
for each, in that order, so a new fault is a name there and an entry here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from ..geometry import Pose2
from ..scene.schema import FAULT_TYPES, EventSpec


class FaultTarget(Protocol):
    """What a fault handler acts on: the session's lidar and robot, the lidar's configured parameters and the
    fault state the session applies itself each step (the simulator session has these)."""

    lidar: Any
    robot: Any
    lidar_params: Any
    wheel_friction: float | None
    odometry_bias: float
    push_force: tuple[float, float] | None


def _nothing(session: FaultTarget, spec: EventSpec) -> None:
    return None


@dataclass(frozen=True)
class FaultHandler:
    """What a fault type does when it starts and when its duration ends."""

    start: Callable[[FaultTarget, EventSpec], None]
    end: Callable[[FaultTarget, EventSpec], None] = _nothing


def _start_wheel_slip(s: FaultTarget, spec: EventSpec) -> None:
    if s.wheel_friction is None:
        s.wheel_friction = s.robot.wheel_friction()
    s.robot.set_wheel_friction(spec.value)


def _end_wheel_slip(s: FaultTarget, spec: EventSpec) -> None:
    if s.wheel_friction is not None:
        s.robot.set_wheel_friction(s.wheel_friction)


def _start_kidnap(s: FaultTarget, spec: EventSpec) -> None:
    assert spec.pose is not None  # EventSpec requires it
    s.robot.teleport(Pose2(*spec.pose))


def _start_push(s: FaultTarget, spec: EventSpec) -> None:
    s.push_force = (spec.value, 0.0) if spec.velocity is None else tuple(spec.velocity)  # type: ignore[assignment]


def _set(
    name: str, value: Callable[[FaultTarget, EventSpec], object]
) -> Callable[[FaultTarget, EventSpec], None]:
    def handler(s: FaultTarget, spec: EventSpec) -> None:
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

if tuple(FAULTS) != FAULT_TYPES:  # pragma: no cover - a programming error, caught by any import
    raise RuntimeError(
        f"sim/faults.py: FAULTS {tuple(FAULTS)} must list scene.schema.FAULT_TYPES {FAULT_TYPES}"
    )
