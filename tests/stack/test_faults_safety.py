"""The safety monitor on synthetic scans (no simulator): the stop zone, blind and lost stops, holds, give-ups."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.safety import DT, ESTIMATE, FORWARD, GEOM, LOST, monitor, ring_scan, run_monitor, with_object
from hypothesis import given, settings
from hypothesis import strategies as st

from gridnav_bullet.body import SWEEP_SLACK, StopZone, stop_zone, stopping_distance
from gridnav_bullet.errors import BadInput
from gridnav_bullet.interfaces import Command, Scan
from gridnav_bullet.stack.safety import SafetyParams, parse_safety


def test_open_room_passes_the_command_through() -> None:
    m = monitor()
    verdicts = run_monitor(m, 0.0, 3.0, ring_scan)
    assert all(v.command == FORWARD and not v.overridden and not v.events for _, v in verdicts)


def test_stopping_distance_is_latency_plus_braking() -> None:
    assert stopping_distance(0.5, 0.15, 1.0) == pytest.approx(0.5 * 0.15 + 0.125)
    assert stopping_distance(-0.5, 0.15, 1.0) == stopping_distance(0.5, 0.15, 1.0)


@settings(max_examples=200, deadline=None)
@given(
    x=st.floats(-2.0, 2.0),
    y=st.floats(-2.0, 2.0),
    v=st.floats(-0.6, 0.6),
    w=st.floats(-2.0, 2.0),
)
def test_stop_zone_matches_a_pointwise_oracle(x: float, y: float, v: float, w: float) -> None:
    p = SafetyParams()
    reach = stopping_distance(v, p.latency, 1.0)
    zone = stop_zone(GEOM, p.margin, v, w, reach, p.twist_speed)
    hl, hw = GEOM.half_extent
    front = hl + p.margin + (reach if v > 0 else 0.0)
    back = hl + p.margin + (reach if v < 0 else 0.0)
    in_rect = -back <= x <= front and abs(y) <= hw + p.margin
    twisting = abs(v) < p.twist_speed and w != 0.0
    in_disc = twisting and math.hypot(x, y) <= GEOM.circumradius + p.margin
    counted = zone.count(np.array([[x, y]]))
    if in_rect or in_disc:
        assert counted == 1
    elif w == 0.0 or twisting or v == 0.0:
        assert counted == 0  # a curve adds the body along its arc: see the next test


def test_an_obstacle_inside_the_zone_stops_at_once_whatever_the_map() -> None:
    m = monitor()
    run_monitor(m, 0.0, 1.0, ring_scan)  # up to speed
    v = m.check(1.0, with_object(ring_scan(1.0), 0.0, 0.45), ESTIMATE, FORWARD)
    assert v.command == Command.stop() and v.overridden
    assert [e.kind for e in v.events] == ["safety_stop"] and v.events[0].data["hazard"] == "obstacle"


def test_an_obstacle_beside_the_zone_does_not_stop() -> None:
    m = monitor()
    run_monitor(m, 0.0, 1.0, ring_scan)
    v = m.check(1.0, with_object(ring_scan(1.0), math.pi / 2, 0.40), ESTIMATE, FORWARD)  # 0.1 m off the side
    assert v.command == FORWARD


def test_single_false_returns_do_not_stop() -> None:
    m = monitor()
    v = m.check(0.0, with_object(ring_scan(0.0), 0.0, 0.3, width=1), ESTIMATE, FORWARD)
    assert v.command == FORWARD


def test_a_passing_obstacle_is_waited_for_then_the_run_resumes() -> None:
    m = monitor()
    run_monitor(m, 0.0, 1.0, ring_scan)
    inside = run_monitor(m, 1.0, 3.0, lambda t: with_object(ring_scan(t), 0.0, 0.4))
    assert all(v.command == Command.stop() for _, v in inside)
    assert sum(len(v.events) for _, v in inside) == 1  # one stop event, however long it holds
    after = run_monitor(m, 3.0, 4.0, ring_scan)
    resumed = [t for t, v in after if v.command == FORWARD]
    assert resumed and resumed[0] == pytest.approx(3.0 + SafetyParams().resume_delay)
    kinds = [e.kind for _, v in after for e in v.events]
    assert kinds == ["safety_resume"]


def test_an_obstacle_that_stays_ends_the_run_stuck_after_its_bound() -> None:
    m = monitor(obstacle_give_up=2.0)
    verdicts = run_monitor(m, 0.0, 3.0, lambda t: with_object(ring_scan(t), 0.0, 0.4))
    ends = [(t, v.end) for t, v in verdicts if v.end is not None]
    assert ends and ends[0][0] == pytest.approx(2.05) and ends[0][1][0] == "stuck"


@pytest.mark.parametrize("blind", ["none", "all_nan", "sparse"])
def test_no_usable_scan_stops_within_the_timeout_and_gives_up(blind: str) -> None:
    p = SafetyParams(blind_timeout=0.25, blind_give_up=2.0)
    m = monitor(blind_timeout=p.blind_timeout, blind_give_up=p.blind_give_up)
    run_monitor(m, 0.0, 1.0, ring_scan)

    def bad(t: float) -> Scan | None:
        if blind == "none":
            return None
        s = ring_scan(t)
        r = np.full_like(s.ranges, np.nan)  # no reading: a blackout
        if blind == "sparse":
            r[::10] = 3.0  # 15% of the beams read (a dropout of 85%): below min_valid_share
            r[5::20] = np.inf
        return Scan(t, s.angles, r, s.range_min, s.range_max)

    verdicts = run_monitor(m, 1.0, 4.0, bad)
    stops = [t for t, v in verdicts if v.command == Command.stop()]
    assert stops[0] <= 1.0 + p.blind_timeout + DT + 1e-9
    assert [e.kind for _, v in verdicts for e in v.events][0] == "sensor_timeout"
    end = next(t for t, v in verdicts if v.end is not None)
    assert end == pytest.approx(stops[0] + p.blind_give_up + DT, abs=DT + 1e-9)


@pytest.mark.parametrize("returns", [0, 10])
def test_open_space_beyond_the_lidars_range_is_not_blind(returns: int) -> None:
    """A hall larger than range_max: every beam (or all but a few) has no return within range. That is
    free space, not a sensor fault: the robot drives on, and a post among the few returns still stops it."""
    m = monitor()

    def open_hall(t: float) -> Scan:
        s = ring_scan(t)
        r = np.full_like(s.ranges, np.inf)
        r[:returns] = 3.0
        return Scan(t, s.angles, r, s.range_min, s.range_max)

    verdicts = run_monitor(m, 0.0, 3.0, open_hall)
    assert all(v.command == FORWARD and not v.events and v.end is None for _, v in verdicts)
    post = run_monitor(m, 3.0, 3.5, lambda t: with_object(open_hall(t), 0.0, 0.4))
    assert post[0][1].command == Command.stop()
    assert post[0][1].events[0].data["hazard"] == "obstacle"


def test_a_lost_localizer_stops_at_once_and_recovery_resumes() -> None:
    m = monitor()
    run_monitor(m, 0.0, 1.0, ring_scan)
    lost = run_monitor(m, 1.0, 2.0, ring_scan, estimate=LOST)
    assert all(v.command == Command.stop() for _, v in lost)
    assert lost[0][1].events[0].data["hazard"] == "lost"
    found = run_monitor(m, 2.0, 3.0, ring_scan)
    assert found[-1][1].command == FORWARD


def test_a_twist_in_place_guards_the_swept_disc() -> None:
    m = monitor()
    twist = Command(0.0, 1.0)
    corner = with_object(ring_scan(0.0), math.pi / 4 + 0.3, 0.37)  # outside the square, inside the sweep
    assert m.check(0.0, corner, ESTIMATE, twist).command == Command.stop()
    assert monitor().check(0.0, corner, ESTIMATE, FORWARD).command == FORWARD


def test_disabled_monitor_is_a_pass_through() -> None:
    m = monitor(enabled=False)
    v = m.check(0.0, with_object(ring_scan(0.0), 0.0, 0.3), LOST, FORWARD)
    assert v.command == FORWARD and v.end is None


@pytest.mark.parametrize(
    "section, field",
    [
        ({"margin": -0.1}, "safety.margin"),
        ({"min_points": 0}, "safety.min_points"),
        ({"min_valid_share": 1.5}, "safety.min_valid_share"),
        ({"blind_give_up": 0.1}, "safety.blind_give_up"),
        ({"lost_give_up": float("nan")}, "safety.lost_give_up"),
        ({"stop_margin": 0.1}, "safety.stop_margin"),
        ({"margin": "wide"}, "safety.margin"),
        ({"backup_speed": 0.0}, "safety.backup_speed"),
        ({"backup_distance": -0.2}, "safety.backup_distance"),
        ({"backup_after": -1.0}, "safety.backup_after"),
        ({"max_backups": -1}, "safety.max_backups"),
    ],
)
def test_bad_safety_sections_name_the_field(section: dict, field: str) -> None:
    with pytest.raises(BadInput) as exc:
        parse_safety(section)
    assert exc.value.field == field


# --- backing up out of an obstacle stop ----------------------------------------------------------------------
BACK = Command(-0.1, 0.0)


def wall_ahead(t: float) -> Scan:
    return with_object(ring_scan(t), 0.0, 0.4)


def commands(verdicts) -> list[tuple[float, Command]]:
    return [(t, v.command) for t, v in verdicts]


def test_a_stop_that_holds_backs_up_once_the_strip_behind_is_clear() -> None:
    m = monitor()
    verdicts = run_monitor(m, 0.0, 8.0, wall_ahead)
    backing = [t for t, c in commands(verdicts) if c == BACK]
    # 5 s of stop, then 0.25 m at 0.1 m/s, then stopped again in front of the same wall
    assert backing[0] == pytest.approx(5.0) and backing[-1] == pytest.approx(7.45)
    assert len(backing) == 50
    assert all(v.overridden for _, v in verdicts)
    assert all(c == Command.stop() for t, c in commands(verdicts) if t < 5.0 - 1e-9 or t > 7.5 - 1e-9)
    (event,) = [e for _, v in verdicts for e in v.events if e.kind == "safety_backup"]
    assert event.stamp == pytest.approx(5.0) and event.data["backup"] == 1


@pytest.mark.parametrize("back_out", [True, False])
def test_a_plan_that_refuses_every_way_out_backs_out_at_once_when_asked(back_out: bool) -> None:
    """The robust stack's back_out_when_refused: told during the stop (at 3 s, a replan's plan refused
    every first twist) the monitor backs up at the next step rather than at 5 s; without it, and when the
    monitor is told while driving, nothing changes."""
    m = monitor(back_out_when_refused=back_out)
    m.refused_way_out()  # while driving: no effect
    verdicts = run_monitor(m, 0.0, 3.0, wall_ahead)
    m.refused_way_out()
    verdicts += run_monitor(m, 3.0, 8.0, wall_ahead)
    backing = [t for t, c in commands(verdicts) if c == BACK]
    assert backing[0] == pytest.approx(3.0 if back_out else 5.0)
    assert all(c == Command.stop() for t, c in commands(verdicts) if t < backing[0] - 1e-9)


def test_no_backup_into_something_behind() -> None:
    m = monitor()
    behind = lambda t: with_object(wall_ahead(t), math.pi - 1e-3, 0.55)  # noqa: E731
    verdicts = run_monitor(m, 0.0, 12.0, behind)
    assert not [c for _, c in commands(verdicts) if c.v < 0.0]


def test_a_backup_stops_at_once_when_the_strip_fills() -> None:
    m = monitor()
    appears = lambda t: with_object(wall_ahead(t), math.pi - 1e-3, 0.30) if t >= 6.0 else wall_ahead(t)  # noqa: E731
    verdicts = run_monitor(m, 0.0, 8.0, appears)
    backing = [t for t, c in commands(verdicts) if c == BACK]
    assert backing and backing[0] == pytest.approx(5.0) and backing[-1] < 6.0 + 1e-9


def test_backups_are_bounded_and_can_be_turned_off() -> None:
    one = run_monitor(monitor(max_backups=1, obstacle_give_up=40.0), 0.0, 30.0, wall_ahead)
    assert sum(e.kind == "safety_backup" for _, v in one for e in v.events) == 1
    never = run_monitor(monitor(backup_after=0.0), 0.0, 19.0, wall_ahead)
    assert not [c for _, c in commands(never) if c.v < 0.0]


def test_no_backup_while_lost() -> None:
    verdicts = run_monitor(monitor(), 0.0, 8.0, wall_ahead, estimate=LOST)
    assert not [c for _, c in commands(verdicts) if c.v < 0.0]


def _inside_body_along_the_stop(x: float, y: float, v: float, w: float, margin: float, reach: float) -> bool:
    """Whether the point (base_link at the start) is inside the body grown by ``margin`` at some pose of the
    stopping manoeuvre: ``reach`` m of arc at the commanded curvature w / v, finely sampled."""
    hl, hw = GEOM.half_extent
    kappa = w / v
    for s in np.linspace(0.0, math.copysign(reach, v), 61):
        th = kappa * s
        if abs(kappa) > 1e-9:
            px, py = math.sin(th) / kappa, (1.0 - math.cos(th)) / kappa
        else:
            px, py = s, 0.0
        c, sn = math.cos(th), math.sin(th)
        lx, ly = c * (x - px) + sn * (y - py), -sn * (x - px) + c * (y - py)
        if abs(lx) <= hl + margin and abs(ly) <= hw + margin:
            return True
    return False


@settings(max_examples=300, deadline=None)
@given(
    x=st.floats(-1.0, 1.0),
    y=st.floats(-1.0, 1.0),
    v=st.floats(0.05, 0.6) | st.floats(-0.6, -0.05),
    w=st.floats(-2.5, 2.5),
)
def test_the_zone_holds_every_point_the_body_sweeps_while_stopping_on_a_curve(x, y, v, w) -> None:
    p = SafetyParams()
    reach = stopping_distance(v, p.latency, 1.0)
    zone = stop_zone(GEOM, p.margin, v, w, reach, p.twist_speed)
    counted = zone.count(np.array([[x, y]]))
    if _inside_body_along_the_stop(x, y, v, w, p.margin, reach):
        assert counted == 1
    # and no more than that: the straight zone, or the body along the arc grown by the sampling slack
    straight = StopZone(zone.x_min, zone.x_max, zone.half_y, zone.disc).count(np.array([[x, y]]))
    if counted and not straight:
        assert _inside_body_along_the_stop(x, y, v, w, p.margin + SWEEP_SLACK + 1e-9, reach)


def test_a_post_beside_the_body_in_a_gap_it_fits_through_does_not_stop_it() -> None:
    """Driving straight between two posts 0.6 m apart (the 0.5 m body with 5 cm on each side): no stop.
    A post 1 cm from the body's side, or the same post ahead, does stop it."""

    def posts(t: float, side: float) -> Scan:
        s = ring_scan(t)
        ranges = s.ranges.copy()
        for y in (side, -(0.3 + 0.05)):  # a post each side of the body, 0.1 m deep along x
            xs = np.linspace(-0.05, 0.05, 11)
            bearing = np.arctan2(y, xs)
            for b, r in zip(bearing, np.hypot(xs, y), strict=True):
                ranges[int(np.argmin(np.abs(s.angles - b)))] = r
        return Scan(t, s.angles, ranges, s.range_min, s.range_max)

    passing = run_monitor(monitor(), 0.0, 1.0, lambda t: posts(t, 0.25 + 0.05))
    assert all(v.command == FORWARD for _, v in passing)
    grazing = run_monitor(monitor(), 0.0, 1.0, lambda t: posts(t, 0.25 + 0.01))
    assert grazing[0][1].command == Command.stop()
    ahead = run_monitor(monitor(), 0.0, 1.0, lambda t: with_object(ring_scan(t), 0.0, 0.25 + 0.04))
    assert ahead[0][1].command == Command.stop()
    # 2-3 cm outside the body's width, just ahead of its front corner: the full margin holds there
    corner = with_object(ring_scan(0.0), math.atan2(-0.275, 0.33), math.hypot(0.33, 0.275), width=3)
    assert monitor().check(0.0, corner, ESTIMATE, FORWARD).command == Command.stop()


def test_a_turn_grows_the_sides_of_the_zone_by_the_corners_sweep() -> None:
    """The zone's half width: the body's + side_margin driving straight, + what the corners move sideways
    during the latency on a turn (the base's turn rate lags the command), at most the full margin."""
    p = SafetyParams()
    hw = GEOM.half_extent[1]

    def half_width(command: Command) -> float:
        m = monitor()
        v = m.check(0.0, with_object(ring_scan(0.0), 0.0, 0.3), ESTIMATE, command)
        assert v.command == Command.stop()
        return v.events[0].data["zone"][4]  # beside the flanks

    assert half_width(FORWARD) == pytest.approx(hw + p.side_margin)
    gentle = p.side_margin + 0.2 * GEOM.circumradius * p.latency
    # on a curve the swept rectangles (and so the flank) carry SWEEP_SLACK
    assert half_width(Command(0.5, 0.2)) == pytest.approx(hw + gentle + SWEEP_SLACK)
    assert half_width(Command(0.5, -1.5)) == pytest.approx(hw + p.margin + SWEEP_SLACK)


def test_the_map_may_be_updated_only_from_a_usable_scan() -> None:
    m = monitor()
    run_monitor(m, 0.0, 1.0, ring_scan)
    assert m.scan_usable(0.95)

    def dropped(t: float) -> Scan:
        s = ring_scan(t)
        r = np.full_like(s.ranges, np.nan)
        r[::10] = 3.0  # a 90 % dropout
        return Scan(t, s.angles, r, s.range_min, s.range_max)

    run_monitor(m, 1.0, 2.0, dropped)
    assert not m.scan_usable(1.95)
    run_monitor(m, 2.0, 2.2, ring_scan)
    assert m.scan_usable(2.15)
