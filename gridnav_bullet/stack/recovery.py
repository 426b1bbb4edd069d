"""Recovery as data: the ordered list of guarded behaviours a :class:`~gridnav_bullet.stack.navigator.Navigator`
runs when navigation goes wrong.

Each recovery is a small class: a ``name``, the ``condition`` it answers, the capability it ``requires`` of a
component (a protocol of :mod:`gridnav_bullet.interfaces`), its parameters (a frozen dataclass, defaults and
bounds there), its action and the event kinds that mark its runs in a log (``gridnav play`` counts them). A
stack declares its list in its preset (``STACKS`` in :mod:`gridnav_bullet.scene`); a scene overrides it::

    recovery: [start_snap, {wait_for_start: {patience: 2.0}}, replan]   # a list: the whole list, in order
    recovery: {clear_map: false, wait_for_start: {period: 0.5}}         # a mapping: edits of the stack's list

In the mapping form ``false`` takes an entry out, ``true`` or a mapping of parameters puts it in (at its place
in :data:`RECOVERIES`' order when the list lacks it); ``--set recovery.clear_map=false`` is the same edit.

========================  =============================================  =======================================
recovery (event)          condition                                      action (who runs it)
========================  =============================================  =======================================
start_snap                the planner finds the start blocked            plan from the nearest start within
(start_snapped)                                                          ``sigmas`` position std that has the
                                                                         clearance (navigator; planner:
                                                                         StartSnapper)
wait_for_start            the start is (still) blocked                   hold still, plan again every
(plan_retry)                                                             ``period`` s for up to ``patience`` s
replan (map_updated)      a stop for a replan (the controller's path     map the last scan, refine, plan again
                          is blocked, or safety_replan)                  (navigator), at most ``max_replans``
clear_map (map_cleared)   a replan found no path                         the map back to the prior plus the
                                                                         newest scan within each of
                                                                         ``keep_within``, plan again
safety_replan             a safety stop held ``after`` s with a usable   stop for a replan (needs ``replan``)
(safety_replan)           scan and a localized robot
backup (safety_backup,    an obstacle stop held ``safety.backup_after``  back up ``safety.backup_distance``
speed > 0)                s, the strip behind clear                      (the safety monitor)
escape_forward            ... the strip ahead clear                      move forward the same way (the
(safety_backup, < 0)                                                     safety monitor)
lost_drive (lost_drive)   the localizer reports itself lost              drive on the odometry track for up to
                                                                         ``distance`` m; the safety monitor does
                                                                         not stop for the lost estimate
                                                                         (controller: PoseTracker)
relocalize (relocalized)  the localizer is lost, or its estimate is far  reset it where a wide scan match around
                          from the controller's odometry track           the track fits (navigator; controller:
                                                                         PoseTracker)
========================  =============================================  =======================================

Order: recoveries answering the same condition are tried in list order (``start_snap`` before
``wait_for_start`` plans from the snapped start first; ``backup`` before ``escape_forward`` tries the strip
behind first); the others are independent guards. A recovery whose capability is missing is a load-time
BadInput naming both (:func:`~gridnav_bullet.stack.recovery_list.check_requirements`; the list's entries and the
scene's forms are in :mod:`gridnav_bullet.stack.recovery_list`). ``relocalize`` is not run for a TruthAware localizer (the
``noisy`` error models draw their error around the truth: a reset cannot move it). ``start_snap`` and
``lost_drive`` emit ``start_snapped`` (a snapped start found) and ``lost_drive`` (the localizer just
reported itself lost).

Not recoveries, and so component parameters: ``safety.near_points`` (a stop-zone rule: two points close
ahead are an obstacle), ``controller.pass_nodes`` (a rule of the robust controller for reaching a node),
``safety.careful_backup`` (a parameter of the backup's strip), and the backup's timing and length
(``safety.backup_after``, ``backup_speed``, ``backup_distance``, ``max_backups``). ``lost_drive``'s distance
reaches the controller as its ``lost_drive`` parameter (:meth:`Recovery.settings`): a scene sets it in the
list only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Protocol

from ..geometry import Pose2, wrap_angle
from ..grid import OccupancyGrid
from ..interfaces import Estimate, Event, PlanningError, PoseTracker, Scan, StartBlocked, StartSnapper
from ..interfaces import Path as PlanPath
from ..localization.scan_match import WideMatch, wide_match
from ..params import require

#: what a start-blocked recovery returns while the stack holds still to plan again later
WAITING = "waiting"


# ----------------------------------------------------------------------------------------------------------
# Parameters
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class NoParams:
    """A recovery without parameters of its own."""


@dataclass(frozen=True)
class StartSnapParams:
    """sigmas (1): the snapped start lies within this many of the estimate's position std of the blocked one."""

    sigmas: float = 2.0

    def __post_init__(self) -> None:
        require(self.sigmas > 0.0, "sigmas", "must be positive")


@dataclass(frozen=True)
class WaitForStartParams:
    """patience (s): how long a blocked start is waited on (move_base's planner_patience, for the start
    only). period (s): one plan attempt every this long while waiting."""

    patience: float = 5.0
    period: float = 0.25

    def __post_init__(self) -> None:
        require(self.patience > 0.0, "patience", "must be positive (s; to not wait, leave the recovery out)")
        require(self.period > 0.0, "period", "must be positive (s)")


@dataclass(frozen=True)
class ReplanParams:
    """max_replans (1): more replans than this over a run end it as stuck, whatever the controller's bounds."""

    max_replans: int = 60

    def __post_init__(self) -> None:
        require(self.max_replans >= 1, "max_replans", "must be >= 1")


@dataclass(frozen=True)
class ClearMapParams:
    """keep_within (m): one clearing per value, in order, each keeping the newest scan's end points within
    that distance of the robot (0: the prior map alone), until a plan is found."""

    keep_within: tuple[float, ...] = (1.0, 0.0)

    def __post_init__(self) -> None:
        require(len(self.keep_within) >= 1, "keep_within", "needs at least one distance")
        require(all(d >= 0.0 for d in self.keep_within), "keep_within", "each must be >= 0 (m)")


@dataclass(frozen=True)
class SafetyReplanParams:
    """after (s): a safety stop held this long (with a usable recent scan, the robot localized) becomes a stop
    for a replan: a static obstacle is gone around instead of waited for (a moving one has usually passed)."""

    after: float = 3.0

    def __post_init__(self) -> None:
        require(self.after >= 0.0, "after", "must be >= 0 (s)")


@dataclass(frozen=True)
class LostDriveParams:
    """distance (m): how far (odometry, straight line from where it was lost) the controller drives on its
    odometry track while the localizer is lost; beyond it, the controller's own stop and wait."""

    distance: float = 3.0

    def __post_init__(self) -> None:
        require(self.distance > 0.0, "distance", "must be positive (m)")


@dataclass(frozen=True)
class RelocalizeParams:
    """disagree (m): the estimate and the odometry track disagree when they are farther apart than this and
    than sigmas position std of the estimate. sigmas (1): see disagree. jump (m): farther apart than this (the
    wide match's reach) is a divergence, acted on at once; without a good match the localizer is reset on the
    track itself. min_shift (m): a good match resets the localizer only this far or farther from its estimate
    (nearer, the estimate is kept). period (s): at most one wide match this often (a jump: at once)."""

    disagree: float = 0.5
    sigmas: float = 3.0
    jump: float = 1.5
    min_shift: float = 0.25
    period: float = 1.0

    def __post_init__(self) -> None:
        for name in ("disagree", "sigmas", "jump", "min_shift", "period"):
            require(getattr(self, name) >= 0.0, name, "must be >= 0")


# ----------------------------------------------------------------------------------------------------------
# The recoveries
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Requirement:
    """A capability a recovery needs: the component ``kind`` must satisfy ``protocol``; ``what`` says it in
    words ("a controller that tracks odometry")."""

    kind: str
    protocol: type
    what: str


@dataclass(frozen=True)
class Attempt:
    """One plan attempt that failed: the map, start and goal, the estimate's (position, heading) std, whether
    it was the run's first plan, the simulated time (s) and the planner."""

    grid: OccupancyGrid
    start: Pose2
    goal: Pose2
    std: tuple[float, float]
    first: bool
    t: float
    planner: Any


class Stack(Protocol):
    """What the recoveries the navigator runs use of it."""

    controller: Any
    localizer: Any
    map: Any  # map_update.WorkingMap
    refined: OccupancyGrid
    last_scan: Scan | None

    def now(self) -> float: ...

    def failed(self, status: Any) -> bool: ...

    def registered(self, scan: Scan, est: Estimate, events: list[Event]) -> Pose2: ...

    def refine_map(self, acc: Any) -> None: ...

    def plan_again(self, est: Estimate, acc: Any) -> Any: ...


class Recovery:
    """A recovery: its name, the condition it answers, what it requires, its parameters and the events that
    mark its runs. An instance is made per run (it may keep the run's state); its action is the method the
    owner of its condition calls."""

    name: ClassVar[str]
    condition: ClassVar[str]
    Params: ClassVar[type] = NoParams
    requires: ClassVar[tuple[Requirement, ...]] = ()
    needs: ClassVar[tuple[str, ...]] = ()  # other recoveries of the list it relies on
    events: ClassVar[tuple[str, ...]] = ()  # event kinds marking a run (empty: it runs silently)

    def __init__(self, params: Any, t: float = 0.0) -> None:
        self.params = params

    @classmethod
    def marks(cls, event: Event) -> bool:
        """Whether ``event`` marks one run of this recovery."""
        return event.kind in cls.events

    def settings(self) -> dict[str, dict[str, Any]]:
        """Component parameters this recovery sets ({kind: {field: value}}): the scene builds the component
        with them, a component built in code must have them."""
        return {}


class StartSnap(Recovery):
    """A robot cannot stand inside an obstacle's margin: a blocked start is the estimate's error, so plan
    from the nearest start with the clearance within ``sigmas`` position std (the planner finds it)."""

    name, condition, Params, events = "start_snap", "start blocked", StartSnapParams, ("start_snapped",)
    requires = (
        Requirement("planner", StartSnapper, "a planner that can move a blocked start (StartSnapper)"),
    )

    def answer(self, at: Attempt, exc: PlanningError, events: list[Event]) -> Any:
        """A path from the snapped start (event ``start_snapped`` when one is found), a newer
        PlanningError, or None (no start within reach)."""
        if not isinstance(exc, StartBlocked):
            return None
        snapped = at.planner.snapped_start(at.grid, at.start, self.params.sigmas * at.std[0])
        if snapped is None:
            return None
        moved = snapped.distance_to(at.start)
        note = f"start ({at.start.x:.2f}, {at.start.y:.2f}) moved {moved:.2f} m out of the margin"
        events.append(
            Event(
                at.t,
                "start_snapped",
                f"the start is blocked: planning from ({snapped.x:.2f}, {snapped.y:.2f}), {moved:.2f} m away",
                "warning",
                {"start": [at.start.x, at.start.y], "snapped": [snapped.x, snapped.y], "moved": moved},
            )
        )
        try:
            path: PlanPath = at.planner.plan(at.grid, snapped, at.goal)
        except PlanningError as again:
            return again
        return replace(path, info={**path.info, "start_snapped": note})


@dataclass
class PlanRetry:
    """A blocked start being retried: the attempt that failed first (first plan or a replan), when, the
    deadline (patience later), the next attempt and how many were made."""

    first: bool
    since: float
    deadline: float
    next_try: float = 0.0
    attempts: int = 0


class WaitForStart(Recovery):
    """Whether to hold still and plan again later instead of ending the run: a robot cannot stand inside an
    obstacle, so a start inside the planner's margin is most often the estimate's error, and a later
    estimate (more scans, the next sample of a noisy one) may be outside it; a blocked goal or a failed search
    does not change by waiting."""

    name, condition, Params, events = "wait_for_start", "start blocked", WaitForStartParams, ("plan_retry",)

    def __init__(self, params: WaitForStartParams, t: float = 0.0) -> None:
        super().__init__(params, t)
        self.retry: PlanRetry | None = None
        self.gave_up_after: float | None = None  # s waited on a start that stayed blocked

    def answer(self, at: Attempt, exc: PlanningError, events: list[Event]) -> Any:
        """WAITING while within patience of the first blocked attempt, else None."""
        if not isinstance(exc, StartBlocked):
            return None
        patience, t = self.params.patience, at.t
        retry = self.retry
        if retry is None:
            retry = self.retry = PlanRetry(first=at.first, since=t, deadline=t + patience)
            events.append(
                Event(
                    t,
                    "plan_retry",
                    f"the start is blocked ({exc}); holding still and planning again for up to {patience:g} s",
                    "warning",
                    {"patience": patience},
                )
            )
        retry.attempts += 1
        if t >= retry.deadline - 1e-9:
            self.retry = None
            self.gave_up_after = t - retry.since
            return None
        retry.next_try = t + self.params.period
        return WAITING

    def planned(self, t: float, events: list[Event]) -> None:
        """A plan succeeded: the wait (if any) is over (event ``plan_retry_done``)."""
        if self.retry is None:
            return
        waited = t - self.retry.since
        events.append(
            Event(
                t,
                "plan_retry_done",
                f"the start is free after {waited:.2f} s and {self.retry.attempts} attempts",
                "info",
                {"waited": waited, "attempts": self.retry.attempts},
            )
        )
        self.retry = None


class Replan(Recovery):
    """The paper's answer to an obstacle on the path: stop, map the last scan, plan again (the navigator's
    :meth:`~gridnav_bullet.stack.navigator.Navigator.replan`; without it a controller's replan ends the run)."""

    name, condition, Params, events = "replan", "a stop for a replan", ReplanParams, ("map_updated",)


class ClearMap(Recovery):
    """Nav2's clear-costmap-except-region recovery after a replan found no path."""

    name, condition, Params, events = "clear_map", "no path on a replan", ClearMapParams, ("map_cleared",)
    needs = ("replan",)

    def answer(self, nav: Stack, status: Any, est: Estimate, acc: Any) -> Any:
        """Clear and plan again for each keep_within distance while the replan's status is a failure, the
        map updates added something and there is a scan; the status after."""
        for within in self.params.keep_within:
            if not nav.failed(status) or nav.last_scan is None or not nav.map.added.any():
                break
            scan = nav.last_scan
            done = nav.map.clear(scan, nav.registered(scan, est, acc.events), est.position_std, within)
            nav.refine_map(acc)
            acc.events.append(
                Event(
                    nav.now(),
                    "map_cleared",
                    f"no path: the map updates cleared, {done.cleared} cells back to the prior, "
                    f"{done.points} points of the newest scan added",
                    "warning",
                    {"points": done.points, "cleared": done.cleared},
                )
            )
            status = nav.plan_again(est, acc)
        return status


class SafetyReplan(Recovery):
    """A safety stop that holds is an obstacle to go around: the held stop becomes a stop for a replan."""

    name, condition, Params = "safety_replan", "a safety stop held", SafetyReplanParams
    events, needs = ("safety_replan",), ("replan",)

    def answer(self, held: float, usable: bool, est: Estimate, t: float, events: list[Event]) -> bool:
        """Whether a stop held ``held`` s becomes a stop for a replan (event ``safety_replan``)."""
        if held < self.params.after or not usable or est.lost:
            return False
        events.append(
            Event(t, "safety_replan", "the safety stop held: map the obstacle and plan again", "warning", {})
        )
        return True


class Backup(Recovery):
    """Back straight out of a held obstacle stop (the safety monitor's move, :mod:`gridnav_bullet.stack.safety`)."""

    name, condition, events = "backup", "an obstacle stop held", ("safety_backup",)
    #: the safety monitor's move: -1 back, +1 forward (SafetyMonitor.backup_moves)
    direction: ClassVar[float] = -1.0

    @classmethod
    def marks(cls, event: Event) -> bool:
        """safety_backup with a positive ``speed`` (the speed backwards) is a backup, negative a forward move."""
        return event.kind == "safety_backup" and -cls.direction * float(event.data.get("speed", 0.0)) > 0.0


class EscapeForward(Backup):
    """A robot with a wall at its back can neither back up nor twist: move forward out of the stop."""

    name, condition, direction = "escape_forward", "an obstacle stop held, the strip behind blocked", 1.0


class LostDrive(Recovery):
    """A lost localizer does not freeze the robot: the controller drives on its odometry track (the robust
    controller's ``lost_drive``, which :meth:`settings` sets) and the safety monitor does not stop for the
    lost estimate (its obstacle and blind checks stay on)."""

    name, condition, Params, events = "lost_drive", "the localizer lost", LostDriveParams, ("lost_drive",)
    requires = (Requirement("controller", PoseTracker, "a controller that tracks odometry (PoseTracker)"),)

    def settings(self) -> dict[str, dict[str, Any]]:
        return {"controller": {"lost_drive": self.params.distance}}

    def lost(self, t: float) -> Event:
        """The event of a run: the localizer has just reported itself lost (at ``t``, s)."""
        d = self.params.distance
        return Event(
            t,
            "lost_drive",
            f"the localizer is lost: no safety stop for it; the controller drives on its odometry track for up "
            f"to {d:g} m",
            "warning",
            {"distance": d},
        )


class Relocalize(Recovery):
    """AMCL's initial pose, set by the stack itself."""

    name, condition = "relocalize", "the localizer lost or far from the odometry track"
    Params, events = RelocalizeParams, ("relocalized",)
    requires = (Requirement("controller", PoseTracker, "a controller that tracks odometry (PoseTracker)"),)

    def __init__(self, params: RelocalizeParams, t: float = 0.0) -> None:
        super().__init__(params, t)
        self.next_try = t  # the earliest time of the next wide match

    def answer(self, nav: Stack, scan: Scan, est: Estimate, t: float, events: list[Event]) -> Estimate:
        """When the localizer is lost or its estimate far from the controller's odometry track, match the scan
        widely on the refined map around the track; a good fit resets the localizer there and re-anchors the
        track (event ``relocalized``). Returns the estimate the step goes on with."""
        p = self.params
        track = nav.controller.tracked_pose()
        if track is None:
            return est
        apart = track.distance_to(est.pose)
        if not est.lost and apart <= max(p.disagree, p.sigmas * est.position_std):
            return est
        if apart <= p.jump and t < self.next_try - 1e-9:  # a jump is acted on at once
            return est
        self.next_try = t + p.period
        match = wide_match(nav.refined, scan.points_in_base(), track, est.pose)
        if apart <= p.jump and (not match.good or match.best.distance_to(est.pose) < p.min_shift):
            return est
        pose = match.best if match.good else track
        reset = reseed(nav.localizer, pose, nav.refined, t, est.stamp)
        nav.controller.reanchor(pose)
        events.append(_relocalized_event(t, est, pose, match, apart))
        return reset


def reseed(localizer: Any, pose: Pose2, grid: OccupancyGrid, t: float, stamp: float) -> Estimate:
    """A localizer's part of a re-localization (``relocalize``), made after that step's localize and shared
    with the offline replay: ``reset(pose, grid, t)`` on the current refined map, then the estimate the step
    goes on with (and logs), stamped ``stamp`` (the step's estimate's)."""
    localizer.reset(pose, grid, t)
    return replace(localizer.estimate(), stamp=stamp)


def _relocalized_event(t: float, est: Estimate, pose: Pose2, match: WideMatch, apart: float) -> Event:
    dx, dy = pose.x - est.pose.x, pose.y - est.pose.y
    why = "lost" if est.lost else f"{apart:.2f} m from the odometry track"
    where = "where the scan fits the map" if match.good else "on the odometry track (no clear scan match)"
    return Event(
        t,
        "relocalized",
        f"localizer {why}: reset {where}, {math.hypot(dx, dy):.2f} m from its estimate "
        f"(mean end-point distance {match.claimed_fit:.3f} -> {match.fit:.3f} m, {match.on_map:.0%} on the map)",
        "warning",
        {
            "pose": [float(pose.x), float(pose.y), float(pose.theta)],  # exact: the replay resets there
            "shift": [dx, dy, float(wrap_angle(pose.theta - est.pose.theta))],
            "matched": match.good,
            "fit": match.fit,
            "claimed_fit": match.claimed_fit,
            "on_map": match.on_map,
            "lost": est.lost,
        },
    )


#: every recovery by name, in the order a full list takes them (the ``robust`` stack's)
RECOVERIES: dict[str, type[Recovery]] = {
    cls.name: cls
    for cls in (
        StartSnap,
        WaitForStart,
        Replan,
        ClearMap,
        SafetyReplan,
        Backup,
        EscapeForward,
        LostDrive,
        Relocalize,
    )
}

#: each recovery's parameter dataclass, by name: the ``recovery`` section of the parameter reference
RECOVERY_PARAMS: dict[str, type] = {name: cls.Params for name, cls in RECOVERIES.items()}
