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
shrink_far (far_shrunk)   a plan's search found no path (the first      plan once more with the map's obstacles
                          plan or a replan, after clear_map)             beyond ``reach`` of the start shrunk by
                                                                         a cell (navigator)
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

import numpy as np

from ..geometry import Pose2, wrap_angle
from ..grid import OccupancyGrid
from ..interfaces import (
    Estimate,
    Event,
    NoPathFound,
    PlanningError,
    PoseTracker,
    Scan,
    StartBlocked,
    StartSnapper,
)
from ..interfaces import Path as PlanPath
from ..localization.scan_match import WideMatch, wide_match
from .recovery_params import (
    ClearMapParams,
    LostDriveParams,
    NoParams,
    RelocalizeParams,
    ReplanParams,
    SafetyReplanParams,
    ShrinkFarParams,
    StartSnapParams,
    WaitForStartParams,
)

#: what a start-blocked recovery returns while the stack holds still to plan again later
WAITING = "waiting"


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
    last_error: PlanningError | None  # the failure of the latest plan that failed

    def now(self) -> float: ...

    def failed(self, status: Any) -> bool: ...

    def registered(self, scan: Scan, est: Estimate, events: list[Event]) -> Pose2: ...

    def refine_map(self, acc: Any) -> None: ...

    def plan_again(self, est: Estimate, acc: Any) -> Any: ...

    def plan_on(self, grid: OccupancyGrid, start: Pose2, est: Estimate, acc: Any) -> Any: ...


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

    def answer(self, nav: Stack, status: Any, est: Estimate, acc: Any, start: Pose2) -> Any:
        """Clear and plan again (from where a replan starts; ``start`` is the failed plan's) for each
        keep_within distance while the status is a failure, the map updates added something and there is
        a scan; the status after."""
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


class ShrinkFar(Recovery):
    """A search that found no path where the map's obstacles far from the robot close every way (an outdated
    map's furniture 0.4 m off its place, a far gap a cell too narrow): plan once more on the map with the
    obstacles beyond ``reach`` of the start shrunk by a cell (:func:`shrunk_beyond`). The lidar checks them on the way: the
    controller's obstacle stop and the safety layer stop the robot where the map was right, and the replan
    there plans on the whole map again (freeing what the scans see through, with ``free_prior_after``)."""

    name, condition, Params, events = "shrink_far", "no path", ShrinkFarParams, ("far_shrunk",)

    def answer(self, nav: Stack, status: Any, est: Estimate, acc: Any, start: Pose2) -> Any:
        """The status after planning on the shrunk map, when the plan from ``start`` failed its search."""
        if not nav.failed(status) or not isinstance(nav.last_error, NoPathFound):
            return status
        grid = shrunk_beyond(nav.refined, start, self.params.reach)
        if grid is None:
            return status
        acc.events.append(
            Event(
                nav.now(),
                "far_shrunk",
                f"no path on the map: planning again with the obstacles farther than {self.params.reach:g} m "
                f"shrunk by a cell (the lidar checks them on the way)",
                "warning",
                {"reach": self.params.reach},
            )
        )
        return nav.plan_on(grid, start, est, acc)


def shrunk_beyond(grid: OccupancyGrid, centre: Pose2, reach: float) -> OccupancyGrid | None:
    """``grid`` with its obstacles farther than ``reach`` (m) from ``centre`` shrunk by one cell where they
    are at least three cells thick: an occupied cell with a free 4-neighbour is freed when the two cells
    beyond it, away from that neighbour, are occupied (so a thin wall keeps every cell and a post keeps its
    core); freed cells at probability 0. None when nothing changes."""
    occ = np.pad(grid.occupied(), 2, constant_values=True)
    h, w = grid.shape
    inner = occ[2 : 2 + h, 2 : 2 + w]

    def at(dr: int, dc: int) -> np.ndarray:
        return occ[2 + dr : 2 + dr + h, 2 + dc : 2 + dc + w]

    freed = np.zeros_like(inner)
    for dr, dc in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        freed |= inner & ~at(-dr, -dc) & at(dr, dc) & at(2 * dr, 2 * dc)
    rows, cols = np.indices(grid.shape)
    xy = grid.cell_to_world(np.stack([rows, cols], axis=-1))
    freed &= np.hypot(xy[..., 0] - centre.x, xy[..., 1] - centre.y) > reach
    if not freed.any():
        return None
    prob = grid.prob.copy()
    prob[freed] = 0.0
    return grid.with_prob(prob)


class SafetyReplan(Recovery):
    """A safety stop that holds is an obstacle to go around: the held stop becomes a stop for a replan."""

    name, condition, Params = "safety_replan", "a safety stop held", SafetyReplanParams
    #: the reason of the replan it asks for (the replan maps the stop's held points)
    reason: ClassVar[str] = "safety stop held"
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
#: the recoveries that answer a plan without path, run in list order after it (navigator)
NO_PATH = (ClearMap, ShrinkFar)

RECOVERIES: dict[str, type[Recovery]] = {
    cls.name: cls
    for cls in (
        StartSnap,
        WaitForStart,
        Replan,
        ClearMap,
        ShrinkFar,
        SafetyReplan,
        Backup,
        EscapeForward,
        LostDrive,
        Relocalize,
    )
}

#: each recovery's parameter dataclass, by name: the ``recovery`` section of the parameter reference
RECOVERY_PARAMS: dict[str, type] = {name: cls.Params for name, cls in RECOVERIES.items()}
