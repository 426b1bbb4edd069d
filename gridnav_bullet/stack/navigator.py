"""The navigation stack behind one object: localize, plan, follow, keep safe, map and replan.

A :class:`Navigator` owns a scene's four components (localizer, planner, controller, refiner), the safety layer
(:mod:`gridnav_bullet.stack.safety`), the robot's working map (:mod:`gridnav_bullet.stack.map_update`) and the stack's
recovery list (:mod:`gridnav_bullet.stack.recovery`, in :class:`NavigatorParams`). It never touches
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
- ``waiting_for_start``: the planner found the start blocked (after ``start_snap`` when listed) and the
  ``wait_for_start`` recovery holds the stack still, planning again every ``period`` s (events
  ``plan_retry``, then ``plan_retry_done`` and ``plan``/``replan`` when the start is free, or ``no_path``
  at the deadline).
- ``following``: the controller drives the plan; the safety layer may override its command, back up or
  give up (its own events); a controller's "replan" (the ``replan`` recovery) or a safety stop held for
  ``safety_replan``'s ``after`` seconds (event ``safety_replan``) stops the base.
- ``stopping``: the stop is applied for one control period; :meth:`Navigator.replan` then marks the last
  scan in the map (events ``scan_registered``, ``map_updated``), refines it and plans again from the
  estimate of before that period (event ``replan``; on no path, ``clear_map`` and ``shrink_far`` when
  listed; ``shrink_far`` answers the first plan too).
- ``finished``: a decision was made (``arrived`` at the goal by the estimate, ``stuck``, ``no_path``);
  whether the run reached the goal is the caller's to judge against the truth.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import BadInput
from ..geometry import Pose2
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
    RobotGeometry,
    Scan,
    StartBlocked,
    StopAware,
    TruthAware,
    UncertaintyAware,
)
from ..interfaces import Path as PlanPath
from ..registry import KINDS
from ..robot_params import DriveParams
from .localizer_health import LocalizerHealth
from .map_update import WorkingMap
from .plans import StopMemory, plan_events
from .recovery import NO_PATH, WAITING, Attempt, LostDrive, Relocalize, Replan, SafetyReplan, WaitForStart
from .recovery_list import RecoveryEntry, backup_moves, check_requirements, first_of
from .safety import SafetyMonitor, Verdict, apply_verdict, monitor_for

if TYPE_CHECKING:
    from ..scene import Scene

STATES = ("planning", "waiting_for_start", "following", "stopping", "finished")

#: decisions the stack makes by itself ("arrived": the controller finished at the goal by the estimate)
DECISIONS = ("arrived", "stuck", "no_path")


@dataclass(frozen=True)
class NavigatorParams:
    """The navigator's part of a scene (:meth:`from_scene`), the one place of its defaults. recovery (list):
    the stack's recovery list, in order (:mod:`gridnav_bullet.stack.recovery`; no default: each stack preset
    declares its list in :data:`gridnav_bullet.scene.STACKS`, ``recovery_list.parse_list`` reads one; empty:
    none). register_map_updates (bool): map a scan from the pose where it fits the prior map, not the
    estimate (:meth:`Navigator.registered`). free_prior_after (int): free a prior obstacle cell the replans'
    scans saw through this many times (0: never; :class:`~gridnav_bullet.stack.map_update.WorkingMap`)."""

    recovery: tuple[RecoveryEntry, ...]
    register_map_updates: bool = True
    free_prior_after: int = 0

    @classmethod
    def from_scene(cls, scene: Scene) -> NavigatorParams:
        body = scene.body
        return cls(body.recovery, body.register_map_updates, body.free_prior_after)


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
class _Pending:
    """What the step being computed has produced so far (becomes a NavStep)."""

    events: list[Event]
    plan: PlanPath | None = None
    tunnel: np.ndarray | None = None
    map: OccupancyGrid | None = None


#: what _plan returns while a blocked start is retried: the stack goes on, standing still
_WAITING = Decision(WAITING)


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


class Navigator:
    """The whole navigation stack (see the module's docstring for the call protocol and the states).

    localizer, planner, controller, refiner: objects satisfying the protocols of
    :mod:`gridnav_bullet.interfaces`. geometry: the robot's body. goal: the goal pose (map frame);
    goal_tolerance (m): kept for the caller's judgement of arrival against the truth. safety: the scene's
    ``safety:`` section. braking, turn_braking: the drive's deceleration (m/s^2) and turn-rate braking
    (rad/s^2) the safety layer's stop zone assumes.
    control_period / scan_period: s between two steps / two scans. params: the recovery list and the map
    updates' registration (:class:`NavigatorParams`; a recovery whose capability a component lacks is a
    BadInput here).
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
        turn_braking: float = DriveParams.max_alpha,
        control_period: float,
        scan_period: float,
        params: NavigatorParams,
        names: Mapping[str, str] | None = None,
    ) -> None:
        self.localizer, self.planner, self.controller, self.refiner = localizer, planner, controller, refiner
        self.geometry = geometry
        self.goal = goal
        self.goal_tolerance = goal_tolerance
        self.safety_section = safety
        self.braking, self.turn_braking = braking, turn_braking
        self.control_period = control_period
        self.scan_period = scan_period
        self.params = params
        try:
            check_requirements(params.recovery, self.components, names)
        except BadInput as exc:
            raise exc.located("<code>") from None
        # optional protocols, checked once (a runtime_checkable isinstance costs tens of microseconds)
        self.truth_aware = isinstance(localizer, TruthAware)
        self._holdable = isinstance(controller, Holdable)
        self._odometry_aware = isinstance(controller, OdometryAware)
        self.state = "finished"  # until reset

    @classmethod
    def from_scene(
        cls,
        scene: Scene,
        *,
        seed: int,
        geometry: RobotGeometry,
        braking: float,
        turn_braking: float = DriveParams.max_alpha,
        components: Mapping[str, Any] | None = None,
    ) -> Navigator:
        """The scene's stack: each component from the scene (its own RNG stream from ``seed``) unless
        ``components`` gives an object of your own for its kind ("planner": MyPlanner(), ...). braking:
        the drive's max_accel (m/s^2; robot.drive in the scene, parsed by the simulator's DriveParams),
        turn_braking its max_alpha (rad/s^2)."""
        own = dict(components or {})
        for kind in own:
            if kind not in KINDS:
                raise BadInput("<code>", f"components.{kind}", f"unknown kind; kinds: {', '.join(KINDS)}")
        comps = {k: own[k] if k in own else scene.build(k, robot=geometry, seed=seed) for k in KINDS}
        names = {k: str(scene.component(k).get("type", "?")) for k in KINDS if k not in own}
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
            turn_braking=turn_braking,
            control_period=dt,
            scan_period=dt * int(round(body.rates.control / body.rates.lidar)),
            params=NavigatorParams.from_scene(scene),
            names=names,
        )

    @property
    def components(self) -> dict[str, Any]:
        return dict(zip(KINDS, (self.localizer, self.planner, self.controller, self.refiner), strict=True))

    # --- the API --------------------------------------------------------------------------------------------
    def reset(self, initial_pose: Pose2, prior_map: OccupancyGrid, t: float = 0.0) -> OccupancyGrid:
        """Start a run: refine the prior map, reset the localizer at ``initial_pose`` on the refined map (a
        TruthAware localizer also observes it as the truth), make the run's recoveries and clear the counters.
        Returns the refined map (also :attr:`refined`)."""
        self.map = WorkingMap(prior_map, self.geometry.inradius, self.params.free_prior_after)
        self.refined = self.refiner.refine(prior_map)
        self.localizer.reset(initial_pose, self.refined, t)
        if self.truth_aware:
            self.localizer.observe_truth(initial_pose, t)
        entries = self.params.recovery
        recs = [e.make(t) for e in entries]
        self._blocked = [r for r in recs if r.condition == WaitForStart.condition]  # in list order
        self._wait: WaitForStart | None = first_of(recs, WaitForStart)
        self._on_no_path = [r for r in recs if isinstance(r, NO_PATH)]  # in list order
        self.last_error: PlanningError | None = None
        self._replan_rec: Replan | None = first_of(recs, Replan)
        self._safety_replan: SafetyReplan | None = first_of(recs, SafetyReplan)
        # a TruthAware error model draws its error around the truth whatever it is reset to
        self._relocalize: Relocalize | None = None if self.truth_aware else first_of(recs, Relocalize)
        self._lost_drive: LostDrive | None = first_of(recs, LostDrive)
        self.safety: SafetyMonitor = monitor_for(
            self.safety_section,
            self.geometry,
            decel=self.braking,
            turn_decel=self.turn_braking,
            control_period=self.control_period,
            backup_moves=backup_moves(entries),
            stop_when_lost=self._lost_drive is None,
        )
        self.state = "planning"
        self.last_scan: Scan | None = None
        self._last_cmd: Command | None = None
        self._safety_hold = 0.0  # s the safety monitor has kept the robot still without a break
        self._health = LocalizerHealth()
        self._replan_reason = ""
        self._t = t
        self._replans = self._stops = 0
        self._plan_time = self._planned_length = 0.0
        self._memory = StopMemory(self.safety.params.margin)  # what held stops teach the plans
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
            start = est.pose if self.state == "planning" else self._plan_start(est)
            first = retry.first if retry is not None else True
            std = (est.position_std, est.heading_std)
            status = self._plan(self.refined, start, first=first, std=std, acc=acc)
            for rec in self._on_no_path:
                status = rec.answer(self, status, est, acc, start)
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
        assert self._replan_rec is not None  # a stop for a replan is the replan recovery's
        limit = self._replan_rec.params.max_replans
        if self._replans > limit:
            return self._finish(self._est, acc, Decision("stuck", f"more than {limit} replans"), None, False)
        est = self.localizer.estimate()
        if self.last_scan is not None:
            self._update_map(self.last_scan, est, acc)
        status = self.plan_again(est, acc)
        for rec in self._on_no_path:
            status = rec.answer(self, status, est, acc, self._plan_start(est))
        if self.failed(status):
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
    def _retry(self) -> Any:
        """The wait_for_start recovery's blocked start being retried (recovery.PlanRetry), or None."""
        return self._wait.retry if self._wait is not None else None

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
            if self._relocalize is not None and self.state in ("following", "waiting_for_start"):
                est = self._est = self._relocalize.answer(self, scan, est, t, acc.events)
        health = self._health.events(self.localizer, t, scan, est)
        acc.events.extend(health)
        if self._lost_drive is not None and any(e.kind == "localizer_lost" for e in health):
            acc.events.append(self._lost_drive.lost(t))
        return est

    def _follow(self, est: Estimate, scan: Scan | None, t: float, acc: _Pending) -> NavStep:
        """The controller's step through the safety layer, then what its status asks for."""
        out = self.controller.step(est, scan, t)
        acc.events.extend(out.events)
        acc.tunnel = out.tunnel
        verdict = self.safety.check(t, scan, est, out.command)  # the safety layer (safety.py)
        acc.events.extend(verdict.events)
        stop = Command.stop()
        if verdict.end is not None and out.status == "active":
            end = Decision(verdict.end[0], verdict.end[1] + self._memory.why_stuck())
            return self._finish(est, acc, end, stop, self._last_cmd != stop)
        out = self._held_stop(apply_verdict(out, verdict, self._last_cmd), verdict, est, t, acc)
        if out.status == "done":
            return self._finish(est, acc, Decision("arrived"), stop, self._last_cmd != stop)
        if out.status == "stuck":
            return self._finish(est, acc, Decision("stuck", out.reason or "controller gave up"), stop, True)
        if out.status == "replan":
            if self._replan_rec is None:
                reason = f"{out.reason}: the stack lists no 'replan' recovery"
                return self._finish(est, acc, Decision("stuck", reason), stop, self._last_cmd != stop)
            self._stops += 1
            self._replan_reason = out.reason
            self.state = "stopping"
            return self._command(est, acc, stop, self._last_cmd != stop)
        return self._command(est, acc, out.command, out.issued)

    def _held_stop(
        self, out: ControlOutput, verdict: Verdict, est: Estimate, t: float, acc: _Pending
    ) -> ControlOutput:
        """Count how long the safety layer has held the robot; the ``safety_replan`` recovery may turn the
        hold into a replan (event ``safety_replan``)."""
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
        rec = self._safety_replan
        if rec is not None and rec.answer(self._safety_hold, usable, est, t, acc.events):
            self._safety_hold = 0.0
            self._memory.held(self.safety.held_points, est.pose)
            return replace(out, status="replan", reason=SafetyReplan.reason)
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
        blocked start is being retried, else the no_path decision. A failed plan goes to the start-blocked
        recoveries in list order (start_snap, wait_for_start)."""
        if isinstance(self.planner, UncertaintyAware):
            self.planner.set_uncertainty(*std)
        if isinstance(self.planner, StopAware):
            self.planner.set_stops(self._memory.points, self._memory.margin)
        t0 = time.perf_counter()
        try:
            path: PlanPath = self.planner.plan(grid, start, self.goal)
        except PlanningError as exc:
            at = Attempt(grid, start, self.goal, std, first, self._t, self.planner)
            answer = self._answer_blocked(at, exc, acc.events)
            self._plan_time += time.perf_counter() - t0
            if answer is WAITING:
                return _WAITING
            if isinstance(answer, PlanningError):
                return self._no_path(answer, acc.events)
            path = answer
        else:
            self._plan_time += time.perf_counter() - t0
        if self._wait is not None:
            self._wait.planned(self._t, acc.events)
        self._planned_length += path.length if first else 0.0
        acc.events.extend(plan_events(self._t, path, first) + self._memory.planned(self._t, path, start))
        acc.plan = path
        if path.info.get("first_twist_refused"):
            self.safety.refused_way_out()
        self.controller.follow(path, grid)
        return None

    def _no_path(self, exc: PlanningError, events: list[Event]) -> Decision:
        self.last_error = exc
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
        waited = self._wait.gave_up_after if self._wait is not None else None
        after = f" (still blocked after {waited:.2f} s of waiting)" if waited is not None else ""
        return Decision(exc.outcome, f"{type(exc).__name__}: {exc}{after}")

    def _answer_blocked(self, at: Attempt, exc: PlanningError, events: list[Event]) -> Any:
        """The start-blocked recoveries in list order: the first path or WAITING one answers, else the
        newest PlanningError (a snapped start's plan may fail otherwise)."""
        for rec in self._blocked:
            answer = rec.answer(at, exc, events)  # type: ignore[attr-defined]
            if isinstance(answer, PlanningError):
                exc = answer
            elif answer is not None:
                return answer
        return exc

    def _plan_start(self, est: Estimate) -> Pose2:
        """Where a replan starts: a PlanStartSource controller's pose when it has one, else the estimate."""
        c = self.controller
        pose = c.planning_pose() if isinstance(c, PlanStartSource) else None
        return pose if pose is not None else est.pose

    # --- the map --------------------------------------------------------------------------------------------
    def _update_map(self, scan: Scan, est: Estimate, acc: _Pending) -> None:
        """Mark the scan's new points in the working map, refine it, hand it to a MapAware localizer."""
        held = self.safety.held_points if self._replan_reason == SafetyReplan.reason else None
        done = self.map.update(scan, self.registered(scan, est, acc.events), est.position_std, held=held)
        prior = f", {done.prior_freed} prior cells seen empty freed" if done.prior_freed else ""
        self.refine_map(acc)
        acc.events.append(
            Event(
                self._t,
                "map_updated",
                f"{done.points} new lidar points added to the map, {done.cleared} cells seen through "
                f"cleared{prior} ({self._replan_reason})",
                "info",
                {"points": done.points, "cleared": done.cleared}
                | ({"prior_freed": done.prior_freed} if done.prior_freed else {}),
            )
        )

    def refine_map(self, acc: _Pending) -> None:
        """Refine the working map for the planner, the step and a MapAware localizer (field derived, exact)."""
        last = self.refined
        self.refined = acc.map = self.refiner.refine(self.map.grid)
        self.refined.derive_distance_field(last)
        if isinstance(self.localizer, MapAware):
            self.localizer.update_map(self.refined)

    # --- what the recoveries use (recovery.Stack) ------------------------------------------------------------
    def now(self) -> float:
        """The simulated time (s) of the step being computed."""
        return self._t

    def failed(self, status: Decision | None) -> bool:
        """Whether a plan's status is a failure (not a plan, not a wait)."""
        return status is not None and status is not _WAITING

    def plan_again(self, est: Estimate, acc: _Pending) -> Decision | None:
        """A replan on the refined map from where a replan starts (:meth:`_plan_start`)."""
        return self.plan_on(self.refined, self._plan_start(est), est, acc)

    def plan_on(self, grid: OccupancyGrid, start: Pose2, est: Estimate, acc: _Pending) -> Decision | None:
        """A plan on ``grid`` (a recovery's variant of the refined map) from ``start``: the first plan while
        no plan was made yet."""
        std, first = (est.position_std, est.heading_std), self.state == "planning"
        return self._plan(grid, start, first=first, std=std, acc=acc)

    def registered(self, scan: Scan, est: Estimate, events: list[Event]) -> Pose2:
        """The pose a map update adds the scan from: the estimate, or with ``register_map_updates`` the pose
        near it where the scan fits the prior map (:meth:`WorkingMap.registered`, event
        ``scan_registered``). The controller and the planner still use the estimate."""
        if not self.params.register_map_updates:
            return est.pose
        pose, event = self.map.registered(scan, est, self._t)
        if event is not None:
            events.append(event)
        return pose
