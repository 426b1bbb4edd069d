"""The simulator session: faults are one table of start/end handlers, one entry per fault type."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from gridnav_bullet.scene import EVENT_TYPES, SPAWNS, EventSpec, load_scene
from gridnav_bullet.sim.faults import FAULTS
from gridnav_bullet.sim.session import SimSession


@pytest.fixture
def session() -> Iterator[SimSession]:
    s = SimSession(load_scene("scene1"), 0)
    try:
        yield s
    finally:
        s.close()


def test_every_event_type_is_a_spawn_or_has_a_fault_handler() -> None:
    assert set(SPAWNS) <= set(EVENT_TYPES)
    assert set(FAULTS) == set(EVENT_TYPES) - set(SPAWNS)


def test_session_faults_start_and_end(session: SimSession) -> None:
    own_dropout = session.lidar_params.dropout
    for spec, started, ended in (
        (
            EventSpec("odometry_bias", at_time=0.0, value=0.2),
            lambda: session.odometry_bias == 0.2,
            lambda: session.odometry_bias == 0.0,
        ),
        (
            EventSpec("push", at_time=0.0, value=30.0),
            lambda: session.push_force == (30.0, 0.0),
            lambda: session.push_force is None,
        ),
        (
            EventSpec("beam_dropout", at_time=0.0, value=0.7),
            lambda: session.lidar.faults.dropout == 0.7,
            lambda: session.lidar.faults.dropout == own_dropout,
        ),
        (
            EventSpec("lidar_blackout", at_time=0.0),
            lambda: session.lidar.faults.blackout,
            lambda: not session.lidar.faults.blackout,
        ),
    ):
        session.start_fault(spec, 0.0)
        assert started(), spec.type
        session.end_fault(spec, 1.0)
        assert ended(), spec.type


def test_wheel_slip_restores_the_wheels_own_friction(session: SimSession) -> None:
    own = session.robot.wheel_friction()
    slip = EventSpec("wheel_slip", at_time=0.0, value=0.05)
    session.start_fault(slip, 0.0)
    session.start_fault(slip, 0.5)  # a second slip must not save the slipping friction as the wheels' own
    assert session.robot.wheel_friction() == pytest.approx(0.05)
    session.end_fault(slip, 1.0)
    assert session.robot.wheel_friction() == pytest.approx(own)


def test_an_odometry_bias_turns_the_reported_heading_and_the_drift_stays(session: SimSession) -> None:
    first = session.odometry(0.0)
    session.start_fault(EventSpec("odometry_bias", at_time=0.0, value=0.5), 0.0)
    biased = session.odometry(session.control_period)
    session.end_fault(EventSpec("odometry_bias", at_time=0.0, value=0.5), 0.0)
    after = session.odometry(2 * session.control_period)
    assert biased.pose.theta - first.pose.theta == pytest.approx(0.5 * session.control_period, abs=1e-6)
    assert biased.omega == pytest.approx(first.omega + 0.5, abs=1e-6)
    assert after.pose.theta == pytest.approx(biased.pose.theta, abs=1e-6)  # the robot stood still
