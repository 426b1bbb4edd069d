"""The safety monitor: the last layer between any controller and the base, the same for both stacks.

The runner calls :meth:`SafetyMonitor.check` once per control step, right after ``controller.step``, with
the step's scan (None when no new scan arrived), the localizer's estimate and the controller's command. The
monitor returns a :class:`Verdict`: the command to apply (the controller's, or a stop), the events of its
reactions, and optionally an end of the run ``("stuck", reason)``. It reacts to three hazards:

``obstacle``
    at least ``min_points`` valid points of the latest usable scan lie inside the stop zone, in base_link,
    whatever the map says: the body rectangle grown by ``margin`` on every side, but only by ``side_margin``
    beside its flanks (a post the body passes straight by is no threat: a gap the body fits through must
    not stop it) and, in the direction of travel, by the stopping distance ``v * latency + v^2 / (2 a)`` at the speed the base has or is asked for
    (a twist in place adds the body at the headings it turns through before it can stop, ``omega latency
    + omega^2 / (2 alpha)``: the body model of :mod:`gridnav_bullet.body`, which the planners' check of a
    plan's first twist shares). Stops at once and holds while points stay
    inside (a moving obstacle is waited for); gives up after ``obstacle_give_up`` s.
``blind``
    no usable scan (none at all, or fewer than ``min_valid_share`` of the beams gave a reading) for more
    than ``blind_timeout`` s: stop (a ``sensor_timeout`` event) and wait; give up after ``blind_give_up`` s.
    A beam with no return within range (``inf``) is a reading: it says "free to range_max" (open space, a
    hall larger than the lidar's range). Only a beam without data (``nan``: a dropout, a blackout) is not;
    see :class:`~gridnav_bullet.interfaces.Scan`. The stop zones are judged on the returns the scan has.
``lost``
    the estimate says ``lost``: stop at once, never drive on it; give up after ``lost_give_up`` s. Not a
    hazard when the stack lists the ``lost_drive`` recovery (:mod:`gridnav_bullet.stack.recovery`): its controller
    drives on its odometry track while lost (the obstacle and blind checks, in base_link, do not use the
    estimate and stay on); the navigator builds the monitor with ``stop_when_lost=False`` then.

Times are simulated seconds; lengths metres; speeds m/s.

Backing up: a robot that stopped with a wall inside its zone may be unable to go on at all (the wall ahead
blocks forward, the disc its corners sweep blocks a twist), and neither controller has a reverse. When an
obstacle stop (and nothing else) has held ``backup_after`` s and the strip behind the body is clear for
``backup_distance`` (by the same scan), the monitor itself backs the robot up that far at ``backup_speed``
(event ``safety_backup``), at most ``max_backups`` times per stop. The directions it tries are its
``backup_moves``, in order: -1 back (the ``backup`` recovery), +1 forward (``escape_forward``: the strip
behind blocked, the one ahead clear); the navigator takes them from the stack's recovery list. Its replans
during the stop (the ``safety_replan`` recovery) then start from the new place.

The monitor is in one :class:`SafetyMode` at a time (``monitor.mode``); :meth:`SafetyMonitor.check` acts by it:

=========  ==========================================  ======================================================
mode       what a step does                            what leaves it, to which mode
=========  ==========================================  ======================================================
DRIVING    passes the controller's command             a hazard: STOPPED (the stop begins)
STOPPED    commands a stop; notes each hazard's first  no hazard: RELEASING (clear since now); an obstacle
           time (one event each)                       stop held ``backup_after`` s with a clear strip:
                                                       BACKING (``safety_backup``)
BACKING    moves straight at ``backup_speed`` (back    its time is up, its strip's braking zone fills, no
           or forward); judges no hazard               usable scan, or lost: STOPPED, and the step is
                                                       judged there (the hold's clock restarts)
RELEASING  commands a stop while no hazard is seen     a hazard: STOPPED; ``resume_delay`` s clear: DRIVING
                                                       (``safety_resume``; the step passes the command)
=========  ==========================================  ======================================================

Giving up is no mode: in STOPPED or RELEASING, a stop held longer than the ``*_give_up`` bound of its hazards
ends the run (``safety_give_up``, :attr:`Verdict.end`); the monitor stays in its mode.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any

import numpy as np

from ..body import STOP_MARGIN, StopZone, stop_zone, stopping_distance, stopping_turn
from ..interfaces import Command, ControlOutput, Estimate, Event, RobotGeometry, Scan
from ..params import parse_params, require
from ..robot_params import DriveParams

HAZARDS = ("obstacle", "blind", "lost")


class SafetyMode(StrEnum):
    """What the safety monitor is doing (the module docstring's table)."""

    DRIVING = "driving"  # no stop: the controller's command passes
    STOPPED = "stopped"  # a hazard holds the robot
    BACKING = "backing"  # a move straight back (or forward) out of an obstacle stop
    RELEASING = "releasing"  # no hazard seen since the clear time; released after resume_delay


@dataclass(frozen=True)
class SafetyParams:
    """The scene's ``safety:`` section.

    enabled: False turns the monitor into a pass-through (for measuring what it prevents).
    margin (m): the body rectangle is grown by this ahead and behind (and on every side at a twist's
    headings). side_margin (m): ... and by this beside the body's flanks while driving straight (a
    0.5 m body then passes a gap of 0.5 + 2 side_margin without a stop; ahead of its front corners the
    full margin holds), growing with the turn rate by how far the corners move sideways during
    ``latency``, up to margin; a curve's swept poses use it too. min_points: valid scan points inside the
    stop zone that make an obstacle (one false short return must not stop the robot; a real surface inside
    the zone is hit by many neighbouring beams). latency (s): the time from an obstacle entering the zone to
    the stop taking effect (one lidar period plus one control period at the default rates).
    min_valid_share: a scan with a smaller share of beams giving a reading (a return, or "no return
    within range", which is free space) is unusable. blind_timeout (s): how long
    the robot may go on without a usable scan. resume_delay (s): how long every hazard must have been absent
    before a stop is released. blind_give_up, lost_give_up, obstacle_give_up (s): how long a stop for that
    hazard may hold before the run ends as ``stuck``. twist_speed (m/s): a command slower than this with a
    nonzero turn rate is a twist in place (its zone: the body at the headings it turns through before it can
    stop, body.stopping_turn). backup_after (s; 0 =
    never), backup_speed (m/s), backup_distance (m), max_backups: backing up (or, with the
    ``escape_forward`` recovery, moving forward) out of an obstacle stop (see the module docstring). careful_backup:
    the strip of a backup (or forward escape) also runs along the body's flanks, grown by side_margin, and
    a single scan point in it refuses or ends the move (a post at the body's corner shows one or two
    returns; backing past it within a centimetre touched it: the ``robust`` stack sets it). near_points
    (0 = off), near (m): fewer points make an obstacle close ahead: near_points points of the stop zone
    within near ahead of the face the body drives toward, while it drives (a table leg's corner 8 cm ahead
    of the front corner is hit by two beams; min_points = 3 let the body touch it: the ``robust`` stack
    sets 2). back_out_when_refused: a plan made during a held obstacle stop whose every first twist is refused
    (``first_twist_refused``) starts the move out at once rather than after backup_after (the ``robust``
    stack sets it).
    """

    enabled: bool = True
    margin: float = STOP_MARGIN
    side_margin: float = 0.02
    min_points: int = 3
    latency: float = 0.15
    min_valid_share: float = 0.2
    blind_timeout: float = 0.25
    resume_delay: float = 0.3
    blind_give_up: float = 10.0
    lost_give_up: float = 10.0
    obstacle_give_up: float = 20.0
    twist_speed: float = 0.05
    backup_after: float = 5.0
    backup_speed: float = 0.1
    backup_distance: float = 0.25
    max_backups: int = 3
    careful_backup: bool = False
    near_points: int = 0
    near: float = 0.1
    back_out_when_refused: bool = False

    def __post_init__(self) -> None:
        require(math.isfinite(self.margin) and self.margin >= 0.0, "margin", "must be >= 0 (m)")
        require(
            math.isfinite(self.side_margin) and self.side_margin >= 0.0, "side_margin", "must be >= 0 (m)"
        )
        require(self.min_points >= 1, "min_points", "must be >= 1")
        require(self.near_points >= 0, "near_points", "must be >= 0 (0 = off)")
        require(math.isfinite(self.near) and self.near >= 0.0, "near", "must be >= 0 (m)")
        require(math.isfinite(self.latency) and self.latency >= 0.0, "latency", "must be >= 0 (s)")
        require(0.0 <= self.min_valid_share <= 1.0, "min_valid_share", "must be within [0, 1]")
        for name in ("blind_timeout", "resume_delay", "twist_speed", "backup_after"):
            value = getattr(self, name)
            require(math.isfinite(value) and value >= 0.0, name, "must be >= 0")
        for name in ("blind_give_up", "lost_give_up", "obstacle_give_up"):
            value = getattr(self, name)
            require(value > 0.0 and not math.isnan(value), name, "must be positive (s)")
        for name in ("backup_speed", "backup_distance"):
            value = getattr(self, name)
            require(math.isfinite(value) and value > 0.0, name, "must be positive")
        require(self.max_backups >= 0, "max_backups", "must be >= 0")
        require(
            self.blind_give_up > self.blind_timeout,
            "blind_give_up",
            "must exceed blind_timeout (the robot stops first, then waits)",
        )


@dataclass(frozen=True)
class Verdict:
    """What the monitor decided for one control step. command: what to apply to the base. overridden: the
    command is the monitor's stop, not the controller's. events: its reactions, for /events. end: (outcome,
    reason) when the run must end now, else None."""

    command: Command
    overridden: bool = False
    events: tuple[Event, ...] = ()
    end: tuple[str, str] | None = None


#: stop zones a monitor keeps (by speed and turn rate) before it starts over
_ZONES_KEPT = 64


def _toward(current: float, target: float, max_change: float) -> float:
    return current + min(max(target - current, -max_change), max_change)


@dataclass
class SafetyMonitor:
    """Watches every control step (see the module docstring). geometry: the robot's body. decel (m/s^2):
    the braking the base is capable of (the drive's max_accel). control_period (s): time between checks.
    backup_moves: the directions a move out of a held obstacle stop tries, in order (-1 back, +1 forward;
    empty: none). stop_when_lost: a lost estimate is a hazard (False with the ``lost_drive`` recovery).
    turn_decel (rad/s^2): the turn rate's braking (the drive's max_alpha): a twist's zone covers the body at
    the headings it turns through before the stop takes effect (body.stopping_turn)."""

    params: SafetyParams
    geometry: RobotGeometry
    decel: float
    control_period: float
    backup_moves: tuple[float, ...] = (-1.0,)
    stop_when_lost: bool = True
    turn_decel: float = DriveParams.max_alpha
    _speed: float = field(default=0.0, init=False)  # the ramp the base follows (m/s), as sim.robot ramps
    _last_usable: float | None = field(default=None, init=False)  # s: stamp of the last usable scan
    _points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), init=False)
    _valid_share: float = field(default=1.0, init=False)  # share of beams with a reading, last scan
    _since: dict[str, float] = field(default_factory=dict, init=False)  # hazard -> first seen in this stop
    _mode: SafetyMode = field(default=SafetyMode.DRIVING, init=False)
    _held_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), init=False)
    # the stop's data, each read only in the modes named
    _stopped_at: float = field(default=0.0, init=False)  # s: the stop began (all but DRIVING)
    _held_since: float = field(default=0.0, init=False)  # s: the stop began or the last move ended (STOPPED)
    _clear_since: float = field(default=0.0, init=False)  # s: no hazard seen since (RELEASING)
    _backup_end: float = field(default=0.0, init=False)  # s: when the current move ends (BACKING)
    _backups: int = field(default=0, init=False)  # moves during the current stop
    _backup_sign: float = field(default=-1.0, init=False)  # -1 backing up, +1 escaping forward (BACKING)
    _back_out_now: bool = field(default=False, init=False)  # the next move out starts without backup_after
    # the stop zones built so far by (speed, omega) (all else in them is fixed), and the last zone count
    _zones: dict[tuple[float, float], StopZone] = field(default_factory=dict, init=False)
    _counted: tuple[StopZone, np.ndarray, int] | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        require(self.decel > 0.0, "decel", "must be positive (m/s^2)")
        require(self.control_period > 0.0, "control_period", "must be positive (s)")
        require(self.turn_decel > 0.0, "turn_decel", "must be positive (rad/s^2)")
        require(all(m in (-1.0, 1.0) for m in self.backup_moves), "backup_moves", "each is -1 or +1")

    @property
    def mode(self) -> SafetyMode:
        """The monitor's mode now (the module docstring's table)."""
        return self._mode

    @property
    def stopped(self) -> bool:
        """True from a stop's start to its release (every mode but DRIVING)."""
        return self._mode is not SafetyMode.DRIVING

    @property
    def held_points(self) -> np.ndarray:
        """(K, 2) base_link points (m) of the scan that made the latest obstacle stop hold: those in its zone."""
        return self._held_points

    def refused_way_out(self) -> None:
        """A plan made during this stop refuses every first twist: with back_out_when_refused, the next move
        out of the stop starts without waiting for backup_after (nothing is gained by waiting on a plan whose
        first motion the stop zone holds)."""
        if self.params.back_out_when_refused and self._mode is not SafetyMode.DRIVING:
            self._back_out_now = True

    def scan_usable(self, t: float) -> bool:
        """True when the latest scan at or before ``t`` (s) was usable (enough beams with a reading) and is
        at most blind_timeout old: what the map may be updated from."""
        if not self.params.enabled:
            return True
        return self._last_usable is not None and t - self._last_usable <= self.params.blind_timeout

    # --- the step ------------------------------------------------------------------------------------------
    def check(self, t: float, scan: Scan | None, estimate: Estimate, command: Command) -> Verdict:
        """One control step at simulated time ``t`` (s). ``command``: what the controller wants applied."""
        if not self.params.enabled:
            return Verdict(command)
        self._take_scan(t, scan)
        if self._mode is SafetyMode.BACKING:
            backing = self._backing(t, estimate)  # None: the move ended, the step is judged in STOPPED
            if backing is not None:
                return backing
        found = self._hazards(t, estimate, command)
        events: list[Event] = []
        self._track_hazards(t, found, events)
        end = self._give_up(t)
        if end is not None:
            events.append(Event(t, "safety_give_up", end[1], "error", {"hazards": sorted(self._since)}))
            return self._verdict(Command.stop(), True, events, end)
        if found:
            return self._hold(t, found, events)
        if self._mode is SafetyMode.DRIVING:
            return self._verdict(command, False, events)
        return self._release(t, command, events)

    # --- pieces of the step --------------------------------------------------------------------------------
    def _take_scan(self, t: float, scan: Scan | None) -> None:
        """Keep the latest usable scan's points (base_link) and when it arrived."""
        if self._last_usable is None:
            self._last_usable = t  # the blind clock starts with the run
        if scan is None:
            return
        read = scan.read
        self._valid_share = float(np.count_nonzero(read)) / max(len(read), 1)
        if self._valid_share >= self.params.min_valid_share:
            self._last_usable = t
            self._points = scan.points_in_base()

    def _hazards(self, t: float, estimate: Estimate, command: Command) -> dict[str, dict[str, Any]]:
        """Each hazard present now, with what the event should say about it."""
        p = self.params
        found: dict[str, dict[str, Any]] = {}
        assert self._last_usable is not None
        blind_for = t - self._last_usable
        if blind_for > p.blind_timeout:
            found["blind"] = {"blind_for": blind_for, "valid_share": self._valid_share}
        if estimate.lost and self.stop_when_lost:
            found["lost"] = {}
        zone = self._zone(command)
        n = self._count(zone) if "blind" not in found else 0
        if n >= p.min_points or (n and self._near_obstacle(zone, command)):
            self._held_points = self._points[zone.inside(self._points)]
            found["obstacle"] = {
                "points": n,
                "zone": [zone.x_min, zone.x_max, zone.half_y, zone.disc, zone.flank_y],
            }
        return found

    def _near_obstacle(self, zone: StopZone, command: Command) -> bool:
        """near_points: whether that many points of the stop zone lie ahead of the face the body drives
        toward, within near of it (not for a twist in place, whose disc already holds the corners' sweep)."""
        p = self.params
        if p.near_points <= 0 or abs(command.v) < p.twist_speed:
            return False
        hl, _ = self.geometry.half_extent
        pts = self._points
        ahead = pts[:, 0] * math.copysign(1.0, command.v)
        close = pts[(ahead > hl) & (ahead <= hl + p.near)]
        return zone.count(close) >= p.near_points

    def _zone(self, command: Command) -> StopZone:
        """The stop zone for the faster of the speed the base has and the one it is asked for (a held stop
        is released only when the commanded speed could be braked from again). Built once per (speed,
        omega): a held command asks for the same zone step after step."""
        p = self.params
        speed = command.v if abs(command.v) >= abs(self._speed) else self._speed
        key = (speed, command.omega)
        zone = self._zones.get(key)
        if zone is None:
            reach = stopping_distance(speed, p.latency, self.decel)
            turn = stopping_turn(command.omega, p.latency, self.turn_decel)
            side = self._side(command.omega)
            zone = stop_zone(self.geometry, p.margin, speed, command.omega, reach, p.twist_speed, side, turn)
            if len(self._zones) >= _ZONES_KEPT:  # a ramp passes many speeds: keep the cache small
                self._zones.clear()
            self._zones[key] = zone
        return zone

    def _count(self, zone: StopZone) -> int:
        """zone.count of the latest scan's points, counted again only when the zone or the points changed
        (both are immutable: a zone from _zone, the read-only points of a Scan)."""
        last = self._counted
        if last is not None and last[0] is zone and last[1] is self._points:
            return last[2]
        n = zone.count(self._points)
        self._counted = (zone, self._points, n)
        return n

    def _side(self, omega: float) -> float:
        """The zone's growth to each side (m) for a turn rate ``omega`` (rad/s): side_margin plus how far the
        body's corners move sideways during the latency, at most margin (a turning body needs it all)."""
        p = self.params
        return min(p.margin, p.side_margin + abs(omega) * self.geometry.circumradius * p.latency)

    def _track_hazards(self, t: float, found: Mapping[str, Mapping[str, Any]], events: list[Event]) -> None:
        """Note when each hazard was first seen during the current stop (one event each). A hazard that
        flickers (points at the zone's edge) keeps its first time until the stop is released."""
        for hazard, data in found.items():
            if hazard not in self._since:
                self._since[hazard] = t
                events.append(_hazard_event(t, hazard, data))

    def _give_up(self, t: float) -> tuple[str, str] | None:
        """("stuck", reason) once the stop has held longer than the largest give-up bound of the hazards
        seen during it."""
        if self._mode is SafetyMode.DRIVING or not self._since:
            return None
        p = self.params
        bounds = {"obstacle": p.obstacle_give_up, "blind": p.blind_give_up, "lost": p.lost_give_up}
        bound = max(bounds[h] for h in self._since)
        if t - self._stopped_at <= bound:
            return None
        what = {
            "obstacle": "an obstacle inside the stop zone",
            "blind": "no usable lidar scan",
            "lost": "the localizer lost",
        }
        causes = " and ".join(what[h] for h in HAZARDS if h in self._since)
        return "stuck", f"safety: stopped for more than {bound:g} s ({causes})"

    # --- backing up out of an obstacle stop -----------------------------------------------------------------
    def _strip(self, sign: float, length: float) -> StopZone:
        """The zone a straight move of ``length`` m (sign +1 ahead, -1 back) must find clear: beyond the face
        it moves toward, ``length`` m plus the margin long, as wide as the stop zone; with careful_backup it
        also covers the body's flanks, grown by side_margin."""
        hl, hw = self.geometry.half_extent
        p = self.params
        inner = hl if p.careful_backup else -hl  # the strip's end on the body's side (of a move back)
        if sign > 0:
            x_min, x_max = -inner, hl + p.margin + length
        else:
            x_min, x_max = -hl - p.margin - length, inner
        flank_x, flank_y = (hl, hw + p.side_margin) if p.careful_backup else (0.0, 0.0)
        return StopZone(x_min, x_max, hw + p.margin, flank_x=flank_x, flank_y=flank_y)

    def _strip_blocked(self, sign: float, length: float) -> bool:
        """Whether enough scan points lie in the strip (:meth:`_strip`) to refuse or end a move: min_points,
        or one with careful_backup."""
        need = 1 if self.params.careful_backup else self.params.min_points
        return self._strip(sign, length).count(self._points) >= need

    def _may_back_up(self, t: float, found: Mapping[str, Any]) -> float:
        """The direction to move out of the stop (-1 back, +1 forward, 0 none): an obstacle stop (nothing
        else) has held backup_after s since it began or since the last backup, backups are left, and the
        strip of the first of backup_moves that is clear for the whole move and its braking."""
        p = self.params
        if (
            p.backup_after <= 0.0
            or not self.backup_moves
            or self._backups >= p.max_backups
            or set(found) != {"obstacle"}
        ):
            return 0.0
        if t - self._held_since < p.backup_after - 1e-9 and not self._back_out_now:
            return 0.0
        reach = stopping_distance(p.backup_speed, p.latency, self.decel)
        for sign in self.backup_moves:
            if not self._strip_blocked(sign, p.backup_distance + reach):
                return sign
        return 0.0

    def _start_backup(self, t: float, events: list[Event], sign: float = -1.0) -> Verdict:
        """STOPPED -> BACKING: a move of backup_distance in the direction ``sign``."""
        p = self.params
        self._mode = SafetyMode.BACKING
        self._back_out_now = False
        self._backups += 1
        self._backup_sign = sign
        self._backup_end = t + p.backup_distance / p.backup_speed
        how = "backing up" if sign < 0 else "the strip behind is blocked: moving forward"
        events.append(
            Event(
                t,
                "safety_backup",
                f"safety: stuck in front of an obstacle; {how} {p.backup_distance:g} m "
                f"({self._backups} of {p.max_backups})",
                "warning",
                {"distance": p.backup_distance, "speed": -sign * p.backup_speed, "backup": self._backups},
            )
        )
        return self._verdict(Command(sign * p.backup_speed, 0.0), True, events)

    def _backing(self, t: float, estimate: Estimate) -> Verdict | None:
        """Go on backing up, or end the backup (BACKING -> STOPPED; None: the step is judged as usual) when
        its time is up, something is in the strip's stopping zone, the scans stopped or the robot is lost."""
        p = self.params
        assert self._last_usable is not None
        reach = stopping_distance(p.backup_speed, p.latency, self.decel)
        blocked = self._strip_blocked(self._backup_sign, reach)
        blind = t - self._last_usable > p.blind_timeout
        if t >= self._backup_end - 1e-9 or blocked or blind or estimate.lost:
            self._mode = SafetyMode.STOPPED
            self._held_since = t
            return None
        return self._verdict(Command(self._backup_sign * p.backup_speed, 0.0), True, [])

    def _hold(self, t: float, found: Mapping[str, Any], events: list[Event]) -> Verdict:
        """A hazard: DRIVING or RELEASING -> STOPPED; then a held obstacle stop may start a move out of it
        (STOPPED -> BACKING), else the stop holds."""
        if self._mode is SafetyMode.DRIVING:
            self._mode = SafetyMode.STOPPED
            self._stopped_at = self._held_since = t
            self._backups = 0
        elif self._mode is SafetyMode.RELEASING:
            self._mode = SafetyMode.STOPPED
        sign = self._may_back_up(t, found)
        if sign:
            return self._start_backup(t, events, sign)
        return self._verdict(Command.stop(), True, events)

    def _release(self, t: float, command: Command, events: list[Event]) -> Verdict:
        """No hazard during a stop: STOPPED -> RELEASING (clear since t); the stop holds until every hazard
        has been absent for resume_delay, then RELEASING -> DRIVING (safety_resume) and ``command`` passes."""
        if self._mode is SafetyMode.STOPPED:
            self._mode = SafetyMode.RELEASING
            self._clear_since = t
        if t - self._clear_since < self.params.resume_delay - 1e-9:
            return self._verdict(Command.stop(), True, events)
        held = t - self._stopped_at
        events.append(
            Event(t, "safety_resume", f"safety: clear, resuming after {held:.2f} s", "info", {"held": held})
        )
        self._mode = SafetyMode.DRIVING
        self._back_out_now = False
        self._since.clear()
        return self._verdict(command, False, events)

    def _verdict(
        self, command: Command, overridden: bool, events: list[Event], end: tuple[str, str] | None = None
    ) -> Verdict:
        self._speed = _toward(self._speed, command.v, self.decel * self.control_period)
        return Verdict(command, overridden, tuple(events), end)


def _hazard_event(t: float, hazard: str, data: Mapping[str, Any]) -> Event:
    if hazard == "blind":
        return Event(
            t,
            "sensor_timeout",
            f"safety: no usable lidar scan for {data['blind_for']:.2f} s "
            f"(last share of readings {data['valid_share']:.0%}): stopped",
            "warning",
            {"hazard": hazard, **data},
        )
    if hazard == "lost":
        return Event(
            t, "safety_stop", "safety: the localizer is lost: stopped", "warning", {"hazard": hazard}
        )
    return Event(
        t,
        "safety_stop",
        f"safety: {data['points']} scan points inside the stop zone: stopped",
        "warning",
        {"hazard": hazard, **data},
    )


def parse_safety(section: Mapping[str, Any] | None) -> SafetyParams:
    """The scene's ``safety:`` section -> SafetyParams (BadInput naming ``safety.<field>``)."""
    return parse_params(SafetyParams, section or {}, prefix="safety")


def monitor_for(
    section: Mapping[str, Any] | None,
    geometry: RobotGeometry,
    *,
    decel: float,
    control_period: float,
    backup_moves: tuple[float, ...] = (-1.0,),
    stop_when_lost: bool = True,
    turn_decel: float = DriveParams.max_alpha,
) -> SafetyMonitor:
    """The monitor of a run: params from the scene's ``safety:`` section, the body, the drive's braking
    (m/s^2, DriveParams.max_accel) and turn rate (rad/s^2, max_alpha), the control period (s), and what the
    stack's recoveries ask of it (see :class:`SafetyMonitor`)."""
    return SafetyMonitor(
        parse_safety(section),
        geometry,
        decel,
        control_period,
        tuple(backup_moves),
        stop_when_lost,
        turn_decel,
    )


def apply_verdict(out: ControlOutput, verdict: Verdict, last: Command | None) -> ControlOutput:
    """The controller's output with the verdict's command. While the monitor acts (a stop, or the step it
    releases one) ``issued`` says whether the applied command changed from ``last`` (the one applied before)."""
    if not (verdict.overridden or verdict.events):
        return out
    return replace(out, command=verdict.command, issued=verdict.command != last)
