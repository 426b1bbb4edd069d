"""The navigation stack behind one object: localize, plan, follow, keep safe, map and replan.

A :class:`Navigator` owns a scene's four components (localizer, planner, controller, refiner), the safety layer
(:mod:`gridnav_bullet.stack.safety`) and the robot's working map (:mod:`gridnav_bullet.stack.map_update`). It never touches
a simulator, a log or a plot: whoever owns the clock (the runner, an offline replay of a log, a gymnasium
environment, a real robot's loop) hands it odometry and scans and applies the commands it returns.

Per control step the caller does::

    nav = navigator.step(odometry, scan_or_none, t, truth=true_pose_or_none)
    apply nav.command (when not None) for one control period
    if nav.decision is not None: the stack has decided (arrived, stuck, no_path); stop the loop
    if nav.state == "stopping": nav = navigator.replan()   # after the stop's control period

States (:data:`STATES`), each change one of the events the runs already log:

- ``planning``: reset done, no plan yet; the first :meth:`Navigator.step` plans from the estimate after its
  scan's correction (event ``plan``).
- ``waiting_for_start``: the planner found the start blocked and ``planner_patience`` allows waiting; the
  stack holds still and plans again every :data:`PLAN_RETRY_PERIOD` (events ``plan_retry``, then
  ``plan_retry_done`` and ``plan``/``replan`` when the start is free, or ``no_path`` at the deadline).
- ``following``: the controller drives the plan; the safety layer may override its command, back up or
  give up (its own events); a controller's "replan" or a safety stop held for ``replan_after`` seconds
  (event ``safety_replan``) stops the base.
- ``stopping``: the stop is applied for one control period; :meth:`Navigator.replan` then marks the last
  scan in the map (events ``scan_registered``, ``map_updated``), refines it and plans again from the
  estimate of before that period (event ``replan``).
- ``finished``: a decision was made (``arrived`` at the goal by the estimate, ``stuck``, ``no_path``);
  whether the run reached the goal is the caller's to judge against the truth.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import BadInput
from ..geometry import Pose2, wrap_angle
from ..grid import OccupancyGrid
from ..interfaces import (
    Command,
    ControlOutput,
    Estimate,
    Event,
    GoalBlocked,
    Holdable,
    MapAware,
    Odometry,
    OdometryAware,
    PlanningError,
    PlanStartSource,
    PoseTracker,
    RobotGeometry,
    Scan,
    StartBlocked,
    TruthAware,
    UncertaintyAware,
)
from ..interfaces import Path as PlanPath
from ..localization.scan_match import WideMatch, register_scan, wide_match
from ..registry import KINDS
from .map_update import CLEAR_KEEP_DISTANCES, WorkingMap
from .safety import SafetyMonitor, Verdict, apply_verdict, monitor_for

if TYPE_CHECKING:
    from ..scene import Scene

#: hard bound on replans per run, whatever the controller's own bounds
MAX_REPLANS = 60
#: while a blocked start is retried (planner_patience), one plan attempt every this many simulated seconds
PLAN_RETRY_PERIOD = 0.25

#: relocalize: the localizer's estimate and the controller's odometry track disagree when they are more than
#: this far apart (m) and more than RESEED_SIGMAS position std of the estimate
RESEED_DISAGREE = 0.5
RESEED_SIGMAS = 3.0
#: relocalize: an estimate this far (m) from the odometry track (the wide match's reach) is a divergence:
#: without a good wide match the localizer is reset on the track itself
RESEED_JUMP = 1.5
#: relocalize: a good wide match resets the localizer only this far (m) or farther from its estimate (nearer,
#: the estimate is kept, whatever its lost flag says: a reset would only spread the filter again)
RESEED_MIN_SHIFT = 0.25
#: relocalize: at most one wide match every this many simulated seconds (a jump: at once)
RESEED_PERIOD = 1.0

STATES = ("planning", "waiting_for_start", "following", "stopping", "finished")

#: decisions the stack makes by itself ("arrived": the controller finished at the goal by the estimate)
DECISIONS = ("arrived", "stuck", "no_path")


@dataclass(frozen=True)
class Decision:
    """The stack's own end of a run: outcome (one of :data:`DECISIONS`) and why."""

    outcome: str
    reason: str = ""


@dataclass(frozen=True, eq=False)
class NavStep:
    """What one :meth:`Navigator.step` (or :meth:`Navigator.replan`) produced, at simulated time ``t`` (s).

    command: the wheel command to apply for the next control period, None when there is nothing to apply
    (a failed first plan, :meth:`Navigator.replan`). issued: whether it counts as a new command (the
    paper's method issues few). events: this step's events, in order. estimate: the localizer's estimate
    the step acted on. plan / tunnel / map: the new plan, the controller's new safe tunnel ((K, 3) circles
    x, y, r) and the updated refined map, each only when it changed, else None. state: the navigator's
    state after the step (:data:`STATES`). decision: set when the stack decided the run's end."""

    t: float
    state: str
    estimate: Estimate
    command: Command | None = None
    issued: bool = False
    events: tuple[Event, ...] = ()
    plan: PlanPath | None = None
    tunnel: np.ndarray | None = None
    map: OccupancyGrid | None = None
    decision: Decision | None = None


@dataclass
class _PlanRetry:
    """A blocked start being retried: the attempt that failed first (first plan or a replan), when, the
    deadline (planner_patience later), the next attempt and how many were made."""

    first: bool
    since: float
    deadline: float
    next_try: float = 0.0
    attempts: int = 0


@dataclass
class _Pending:
    """What the step being computed has produced so far (becomes a NavStep)."""

    events: list[Event]
    plan: PlanPath | None = None
    tunnel: np.ndarray | None = None
    map: OccupancyGrid | None = None


#: what _plan returns while a blocked start is retried: the stack goes on, standing still
_WAITING = Decision("waiting")


def localize(
    localizer: Any, odometry: Odometry, scan: Scan | None, t: float, truth: Pose2 | None = None
) -> Estimate:
    """A localizer's part of one control step, in the one order the runner, the navigator and the offline
    replays all use: predict with the odometry; show a TruthAware localizer the true pose (``truth``: give
    it only to those); correct with the scan when one arrived; the estimate."""
    localizer.predict(odometry)
    if truth is not None:
        localizer.observe_truth(truth, t)
    if scan is not None:
        localizer.correct(scan)
    return localizer.estimate()


def reseed(localizer: Any, pose: Pose2, grid: OccupancyGrid, t: float, stamp: float) -> Estimate:
    """A localizer's part of a re-localization (``relocalize``), made after that step's :func:`localize`
    and shared with the offline replay: ``reset(pose, grid, t)`` on the current refined map, then the
    estimate the step goes on with (and logs), stamped ``stamp`` (the step's estimate's)."""
    localizer.reset(pose, grid, t)
    return replace(localizer.estimate(), stamp=stamp)


class Navigator:
    """The whole navigation stack (see the module's docstring for the call protocol and the states).

    localizer, planner, controller, refiner: objects satisfying the protocols of
    :mod:`gridnav_bullet.interfaces`. geometry: the robot's body. goal: the goal pose (map frame);
    goal_tolerance (m): kept for the caller's judgement of arrival against the truth. safety: the scene's
    ``safety:`` section. braking: the drive's deceleration (m/s^2) the safety layer's stop zone assumes.
    control_period / scan_period: s between two steps / two scans. planner_patience: s a blocked start is
    waited on. register_map_updates: map a scan from the pose where it fits the prior map, not the estimate.
    clear_map_on_no_path: a replan that finds no path clears what the map updates added and plans again
    (:meth:`_clear_recovery`). relocalize: when the localizer is lost or far from a PoseTracker
    controller's odometry track, re-localize it by a wide scan match around the track (:meth:`_reseed`;
    not for a TruthAware localizer).
    """

    def __init__(
        self,
        localizer: Any,
        planner: Any,
        controller: Any,
        refiner: Any,
        *,
        geometry: RobotGeometry,
        goal: Pose2,
        goal_tolerance: float,
        safety: Mapping[str, Any] | None,
        braking: float,
        control_period: float,
        scan_period: float,
        planner_patience: float = 0.0,
        register_map_updates: bool = False,
        clear_map_on_no_path: bool = False,
        relocalize: bool = False,
    ) -> None:
        self.localizer, self.planner, self.controller, self.refiner = localizer, planner, controller, refiner
        self.geometry = geometry
        self.goal = goal
        self.goal_tolerance = goal_tolerance
        self.safety_section = safety
        self.braking = braking
        self.control_period = control_period
        self.scan_period = scan_period
        self.planner_patience = planner_patience
        self.register_map_updates = register_map_updates
        self.clear_map_on_no_path = clear_map_on_no_path
        self.relocalize = relocalize
        # optional protocols, checked once (a runtime_checkable isinstance costs tens of microseconds)
        self.truth_aware = isinstance(localizer, TruthAware)
        self._holdable = isinstance(controller, Holdable)
        self._odometry_aware = isinstance(controller, OdometryAware)
        # relocalize needs the controller's odometry track and a localizer a reset re-seeds (a TruthAware
        # error model draws its error around the truth whatever it is reset to)
        self._reseeds = relocalize and isinstance(controller, PoseTracker) and not self.truth_aware
        self.state = "finished"  # until reset

    @classmethod
    def from_scene(
        cls,
        scene: Scene,
        *,
        seed: int,
        geometry: RobotGeometry,
        braking: float,
        components: Mapping[str, Any] | None = None,
    ) -> Navigator:
        """The scene's stack: each component from the scene (its own RNG stream from ``seed``) unless
        ``components`` gives an object of your own for its kind ("planner": MyPlanner(), ...). braking:
        the drive's max_accel (m/s^2; robot.drive in the scene, parsed by the simulator's DriveParams)."""
        own = dict(components or {})
        for kind in own:
            if kind not in KINDS:
                raise BadInput("<code>", f"components.{kind}", f"unknown kind; kinds: {', '.join(KINDS)}")
        comps = {k: own[k] if k in own else scene.build(k, robot=geometry, seed=seed) for k in KINDS}
        body = scene.body
        dt = 1.0 / body.rates.control
        return cls(
            comps["localizer"],
            comps["planner"],
            comps["controller"],
            comps["refiner"],
            geometry=geometry,
            goal=scene.goal,
            goal_tolerance=body.goal_tolerance,
            safety=body.safety,
            braking=braking,
            control_period=dt,
            scan_period=dt * int(round(body.rates.control / body.rates.lidar)),
            planner_patience=body.planner_patience,
            register_map_updates=body.register_map_updates,
            clear_map_on_no_path=body.clear_map_on_no_path,
            relocalize=body.relocalize,
        )

    @property
    def components(self) -> dict[str, Any]:
        return {
            "localizer": self.localizer,
            "planner": self.planner,
            "controller": self.controller,
            "refiner": self.refiner,
        }

    # --- the API --------------------------------------------------------------------------------------------
    def reset(self, initial_pose: Pose2, prior_map: OccupancyGrid, t: float = 0.0) -> OccupancyGrid:
        """Start a run: refine the prior map, reset the localizer at ``initial_pose`` on the refined map (a
        TruthAware localizer also observes it as the truth) and clear the counters. Returns the refined map
        (also :attr:`refined`)."""
        self.map = WorkingMap(prior_map, self.geometry.inradius)  # prior + what replans add
        self.refined = self.refiner.refine(prior_map)
        self.localizer.reset(initial_pose, self.refined, t)
        if self.truth_aware:
            self.localizer.observe_truth(initial_pose, t)
        self.safety: SafetyMonitor = monitor_for(
            self.safety_section, self.geometry, decel=self.braking, control_period=self.control_period
        )
        self.state = "planning"
        self.last_scan: Scan | None = None
        self._last_cmd: Command | None = None
        self._retry: _PlanRetry | None = None
        self._gave_up_after: float | None = None  # s waited on a start that stayed blocked
        self._safety_hold = 0.0  # s the safety monitor has kept the robot still without a break
        self._lost_reported = False
        self._next_reseed = t  # relocalize: the earliest time of the next wide match
        self._replan_reason = ""
        self._t = t
        self._replans = self._stops = 0
        self._plan_time = self._planned_length = 0.0
        return self.refined

    def step(self, odometry: Odometry, scan: Scan | None, t: float, *, truth: Pose2 | None = None) -> NavStep:
        """One control step at simulated time ``t`` (s): the odometry, and the scan when one arrived. truth:
        the true pose, used only by TruthAware localizers (the ``noisy`` error models, which draw their
        error around it); None elsewhere (a replay, a real robot)."""
        if self.state in ("stopping", "finished"):
            raise RuntimeError(f"Navigator.step in state {self.state!r} (call reset, or replan after a stop)")
        self._t = t
        acc = _Pending([])
        est = self._localize(odometry, scan, t, truth, acc)
        retry = self._retry
        if self.state == "planning" or (retry is not None and t >= retry.next_try - 1e-9):
            # the first plan starts from the estimate after the first scan's correction; a retry from the
            # estimate of now
            status = self._plan(
                self.refined,
                est.pose if self.state == "planning" else self._plan_start(est),
                first=retry.first if retry is not None else True,
                std=(est.position_std, est.heading_std),
                acc=acc,
            )
            if status is not None and status is not _WAITING:
                return self._finish(est, acc, status, None, False)
        if self._retry is not None:  # the start is blocked: stand still and keep localizing
            self.state = "waiting_for_start"
            return self._command(est, acc, Command.stop(), self._last_cmd != Command.stop())
        self.state = "following"
        return self._follow(est, scan, t, acc)

    def replan(self) -> NavStep:
        """After a stop (state ``stopping``) held for one control period: add the last scan to the map from
        the estimate (or where it fits the prior map), refine, and plan again from the estimate."""
        if self.state != "stopping":
            raise RuntimeError(f"Navigator.replan in state {self.state!r}")
        acc = _Pending([])
        self._replans += 1
        if self._replans > MAX_REPLANS:
            return self._finish(
                self._est, acc, Decision("stuck", f"more than {MAX_REPLANS} replans"), None, False
            )
        est = self.localizer.estimate()
        if self.last_scan is not None:
            self._update_map(self.last_scan, est, acc)
        status = self._plan(
            self.refined,
            self._plan_start(est),
            first=False,
            std=(est.position_std, est.heading_std),
            acc=acc,
        )
        if self.clear_map_on_no_path:
            status = self._clear_recovery(status, est, acc)
        if status is not None and status is not _WAITING:
            return self._finish(est, acc, status, None, False)
        self.state = "waiting_for_start" if self._retry is not None else "following"
        return self._result(est, acc, None, False, None)

    def observe(
        self, odometry: Odometry, scan: Scan | None, t: float, *, truth: Pose2 | None = None
    ) -> NavStep:
        """Localize only, for a control step someone else drives (a gymnasium agent): the localizer's step
        and its health events, no planning, no command. The state stays what it was."""
        self._t = t
        acc = _Pending([])
        est = self._localize(odometry, scan, t, truth, acc)
        return self._result(est, acc, None, False, None)

    # --- counters (read-only) -------------------------------------------------------------------------------
    @property
    def replans(self) -> int:
        """Replans attempted (map updates after a stop)."""
        return self._replans

    @property
    def stops(self) -> int:
        """Stops for a replan (a controller's "replan" or a held safety stop)."""
        return self._stops

    @property
    def plan_time(self) -> float:
        """Wall-clock seconds spent in the planner (the one wall-clock figure of the stack)."""
        return self._plan_time

    @property
    def planned_length(self) -> float:
        """m: the first plan's length."""
        return self._planned_length

    # --- steps of a control step ----------------------------------------------------------------------------
    def _localize(
        self, odom: Odometry, scan: Scan | None, t: float, truth: Pose2 | None, acc: _Pending
    ) -> Estimate:
        """The localizer's step (:func:`localize`), the odometry to the controller, the localizer's health."""
        est = self._est = localize(self.localizer, odom, scan, t, truth if self.truth_aware else None)
        if self._odometry_aware:
            self.controller.observe_odometry(odom)
        if scan is not None:
            self.last_scan = scan
            if self._reseeds and self.state in ("following", "waiting_for_start"):
                est = self._est = self._reseed(scan, est, t, acc.events)
        self._health_events(t, scan, est, acc.events)
        return est

    def _reseed(self, scan: Scan, est: Estimate, t: float, events: list[Event]) -> Estimate:
        """``relocalize`` (AMCL's initial pose, set by the stack itself): when the localizer is lost or its
        estimate is far from the controller's odometry track (RESEED_DISAGREE, RESEED_SIGMAS), match the
        scan widely on the refined map around the track; a good fit resets the localizer there and
        re-anchors the track (event ``relocalized``). Returns the estimate the step goes on with."""
        track = self.controller.tracked_pose()
        if track is None:
            return est
        apart = track.distance_to(est.pose)
        if not est.lost and apart <= max(RESEED_DISAGREE, RESEED_SIGMAS * est.position_std):
            return est
        if apart <= RESEED_JUMP and t < self._next_reseed - 1e-9:  # a jump is acted on at once
            return est
        self._next_reseed = t + RESEED_PERIOD
        match = wide_match(self.refined, scan.points_in_base(), track, est.pose)
        if apart <= RESEED_JUMP and (not match.good or match.best.distance_to(est.pose) < RESEED_MIN_SHIFT):
            return est
        pose = match.best if match.good else track
        reset = reseed(self.localizer, pose, self.refined, t, est.stamp)
        self.controller.reanchor(pose)
        events.append(_relocalized_event(t, est, pose, match, apart))
        return reset

    def _health_events(self, t: float, scan: Scan | None, est: Estimate, events: list[Event]) -> None:
        health = getattr(self.localizer, "health", None)
        if scan is not None and callable(health):
            h = health()
            if h.get("injected", 0):
                events.append(
                    Event(
                        t,
                        "particles_injected",
                        f"{h['injected']} random particles injected",
                        "debug",
                        {"injected": int(h["injected"]), "n_eff": float(h.get("n_eff", 0.0))},
                    )
                )
        if est.lost and not self._lost_reported:
            events.append(
                Event(t, "localizer_lost", "the localizer reports it has lost the robot", "warning")
            )
            self._lost_reported = True
        elif not est.lost and self._lost_reported:
            events.append(Event(t, "localizer_recovered", "the localizer has found the robot again", "info"))
            self._lost_reported = False

    def _follow(self, est: Estimate, scan: Scan | None, t: float, acc: _Pending) -> NavStep:
        """The controller's step through the safety layer, then what its status asks for."""
        out = self.controller.step(est, scan, t)
        acc.events.extend(out.events)
        acc.tunnel = out.tunnel
        verdict = self.safety.check(t, scan, est, out.command)  # the safety layer (safety.py)
        acc.events.extend(verdict.events)
        stop = Command.stop()
        if verdict.end is not None and out.status == "active":
            return self._finish(est, acc, Decision(*verdict.end), stop, self._last_cmd != stop)
        out = self._held_stop(apply_verdict(out, verdict, self._last_cmd), verdict, est, t, acc)
        if out.status == "done":
            return self._finish(est, acc, Decision("arrived"), stop, self._last_cmd != stop)
        if out.status == "stuck":
            return self._finish(est, acc, Decision("stuck", out.reason or "controller gave up"), stop, True)
        if out.status == "replan":
            self._stops += 1
            self._replan_reason = out.reason
            self.state = "stopping"
            return self._command(est, acc, stop, self._last_cmd != stop)
        return self._command(est, acc, out.command, out.issued)

    def _held_stop(
        self, out: ControlOutput, verdict: Verdict, est: Estimate, t: float, acc: _Pending
    ) -> ControlOutput:
        """Count how long the safety layer has held the robot; past ``replan_after`` with a usable recent
        scan, turn the hold into a replan (event ``safety_replan``)."""
        if not verdict.overridden:
            self._safety_hold = 0.0
            return out
        self._safety_hold += self.control_period
        if self._holdable:
            self.controller.hold(self.control_period)
        usable = (
            self.last_scan is not None
            and t - self.last_scan.stamp <= 2 * self.scan_period
            and self.safety.scan_usable(t)  # a scan of dropped beams is not mapped from
        )
        if self._safety_hold >= self.safety.params.replan_after and usable and not est.lost:
            self._safety_hold = 0.0
            acc.events.append(
                Event(
                    t, "safety_replan", "the safety stop held: map the obstacle and plan again", "warning", {}
                )
            )
            return replace(out, status="replan", reason="safety stop held")
        return out

    def _command(self, est: Estimate, acc: _Pending, cmd: Command, issued: bool) -> NavStep:
        self._last_cmd = cmd
        return self._result(est, acc, cmd, issued, None)

    def _finish(
        self, est: Estimate, acc: _Pending, decision: Decision, cmd: Command | None, issued: bool
    ) -> NavStep:
        self.state = "finished"
        return self._result(est, acc, cmd, issued, decision)

    def _result(
        self, est: Estimate, acc: _Pending, cmd: Command | None, issued: bool, decision: Decision | None
    ) -> NavStep:
        return NavStep(
            self._t, self.state, est, cmd, issued, tuple(acc.events), acc.plan, acc.tunnel, acc.map, decision
        )

    # --- planning -------------------------------------------------------------------------------------------
    def _plan(
        self,
        grid: OccupancyGrid,
        start: Pose2,
        *,
        first: bool,
        std: tuple[float, float],
        acc: _Pending,
    ) -> Decision | None:
        """Plan from ``start`` and hand the path to the controller: None on success, _WAITING while a
        blocked start is being retried (:meth:`_wait_for_start`), else the no_path decision."""
        if isinstance(self.planner, UncertaintyAware):
            self.planner.set_uncertainty(*std)
        t0 = time.perf_counter()
        try:
            path: PlanPath = self.planner.plan(grid, start, self.goal)
        except PlanningError as exc:
            self._plan_time += time.perf_counter() - t0
            if self._wait_for_start(exc, first, acc.events):
                return _WAITING
            return self._no_path(exc, acc.events)
        self._plan_time += time.perf_counter() - t0
        if self._retry is not None:
            waited = self._t - self._retry.since
            acc.events.append(
                Event(
                    self._t,
                    "plan_retry_done",
                    f"the start is free after {waited:.2f} s and {self._retry.attempts} attempts",
                    "info",
                    {"waited": waited, "attempts": self._retry.attempts},
                )
            )
            self._retry = None
        self._planned_length += path.length if first else 0.0
        acc.events.extend(_plan_events(self._t, path, first))
        acc.plan = path
        self.controller.follow(path, grid)
        return None

    def _no_path(self, exc: PlanningError, events: list[Event]) -> Decision:
        what = (
            "start" if isinstance(exc, StartBlocked) else "goal" if isinstance(exc, GoalBlocked) else "search"
        )
        events.append(
            Event(
                self._t,
                "no_path",
                f"planning failed ({what}): {exc}",
                "error",
                {"error": type(exc).__name__, "expansions": exc.expansions},
            )
        )
        waited = self._gave_up_after
        after = f" (still blocked after {waited:.2f} s of waiting)" if waited is not None else ""
        return Decision(exc.outcome, f"{type(exc).__name__}: {exc}{after}")

    def _wait_for_start(self, exc: PlanningError, first: bool, events: list[Event]) -> bool:
        """Whether to hold still and plan again later instead of ending the run on ``exc``: only for a
        blocked start, within planner_patience seconds of the first blocked attempt. A robot cannot stand
        inside an obstacle, so a start inside the planner's margin is most often the estimate's error,
        and a later estimate (more scans, the next sample of a noisy one) may be outside it; a blocked goal
        or a failed search does not change by waiting. move_base's planner_patience, for the start only."""
        patience, t = self.planner_patience, self._t
        if not isinstance(exc, StartBlocked) or patience <= 0:
            return False
        retry = self._retry
        if retry is None:
            retry = self._retry = _PlanRetry(first=first, since=t, deadline=t + patience)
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
            self._retry = None
            self._gave_up_after = t - retry.since
            return False
        retry.next_try = t + PLAN_RETRY_PERIOD
        return True

    def _plan_start(self, est: Estimate) -> Pose2:
        """Where a replan starts: a PlanStartSource controller's pose when it has one, else the estimate."""
        c = self.controller
        pose = c.planning_pose() if isinstance(c, PlanStartSource) else None
        return pose if pose is not None else est.pose

    # --- the map --------------------------------------------------------------------------------------------
    def _update_map(self, scan: Scan, est: Estimate, acc: _Pending) -> None:
        """Mark the scan's new points in the working map, refine it, hand it to a MapAware localizer."""
        done = self.map.update(scan, self._registered(scan, est, acc.events), est.position_std)
        self._refine_working_map(acc)
        acc.events.append(
            Event(
                self._t,
                "map_updated",
                f"{done.points} new lidar points added to the map, {done.cleared} cells seen through "
                f"cleared ({self._replan_reason})",
                "info",
                {"points": done.points, "cleared": done.cleared},
            )
        )

    def _refine_working_map(self, acc: _Pending) -> None:
        """The working map refined: what the planner uses from now on, the step's new map, and a MapAware
        localizer's map."""
        self.refined = acc.map = self.refiner.refine(self.map.grid)
        if isinstance(self.localizer, MapAware):
            self.localizer.update_map(self.refined)

    def _clear_recovery(self, status: Decision | None, est: Estimate, acc: _Pending) -> Decision | None:
        """``clear_map_on_no_path``, Nav2's clear-costmap recovery after a replan found no path: the map back
        to the prior plus the newest scan's points within each of CLEAR_KEEP_DISTANCES (1 m, then none),
        placed from the registered pose, refined and planned again, until a plan (None) or waiting."""
        for within in CLEAR_KEEP_DISTANCES:
            if status is None or status is _WAITING or self.last_scan is None or not self.map.added.any():
                break
            done = self.map.clear(
                self.last_scan, self._registered(self.last_scan, est, acc.events), est.position_std, within
            )
            self._refine_working_map(acc)
            acc.events.append(
                Event(
                    self._t,
                    "map_cleared",
                    f"no path: the map updates cleared, {done.cleared} cells back to the prior, "
                    f"{done.points} points of the newest scan added",
                    "warning",
                    {"points": done.points, "cleared": done.cleared},
                )
            )
            std = (est.position_std, est.heading_std)
            status = self._plan(self.refined, self._plan_start(est), first=False, std=std, acc=acc)
        return status

    def _registered(self, scan: Scan, est: Estimate, events: list[Event]) -> Pose2:
        """The pose a map update adds the scan from: the estimate, or with ``register_map_updates`` the pose
        near it at which the scan fits the prior map's obstacles (localization/scan_match.py), so known
        walls seen through a poor estimate do not come back as phantom walls beside themselves. The
        controller and the planner still use the estimate."""
        if not self.register_map_updates:
            return est.pose
        match = register_scan(
            self.map.prior, scan.points_in_base(), est.pose, est.position_std, est.heading_std
        )
        if match.accepted:
            dx, dy, dth = match.shift
            events.append(
                Event(
                    self._t,
                    "scan_registered",
                    f"map update: the scan fits the map {math.hypot(dx, dy):.2f} m and {dth:+.3f} rad from the "
                    f"estimate (mean end-point distance {match.fit_before:.3f} -> {match.fit_after:.3f} m)",
                    "info",
                    {
                        "shift": [dx, dy, dth],
                        "fit_before": match.fit_before,
                        "fit_after": match.fit_after,
                        "points": match.points,
                    },
                )
            )
        return match.pose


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


def _plan_events(t: float, path: PlanPath, first: bool) -> list[Event]:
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
