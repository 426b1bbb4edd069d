"""One run's clock: the simulator session, the navigator and the recorder stepped together.

Per control step (default 20 Hz) an :class:`Episode` fires the scene's scheduled events into the simulator
session (:mod:`gridnav_bullet.sim.session`), reads the odometry and, every lidar period (10 Hz), a scan,
hands them to the :class:`~gridnav_bullet.stack.navigator.Navigator` (the whole stack), records what it did,
applies its command and steps physics for one control period (240 Hz, contacts counted per physics step,
the true clearance measured after it). After a stop for a replan the navigator replans once that period is
over. The run's outcome is decided in one place, :func:`outcome_of`.

Two drivers use it: :func:`gridnav_bullet.run.runner.run` (``begin``, then ``advance`` until an outcome) and the
gymnasium environment (:mod:`gridnav_bullet.run.env`), which calls ``advance`` once per ``env.step`` and may
give the command itself: then the navigator only localizes (:meth:`Navigator.observe`) and the agent drives.
Both make the same calls in the same order, so the environment with the navigator driving is the runner,
step for step.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import BadInput
from ..geometry import Pose2, wrap_angle
from ..interfaces import Command, Estimate, Event, Odometry, ParticleSource, Scan
from ..registry import KINDS
from ..scene import Scene, component_rng
from ..stack.navigator import Navigator, NavStep
from . import results
from .results import RunMetrics

if TYPE_CHECKING:
    from ..recording.writer import MessageSink, RunRecorder
    from ..sim.session import PhysicsStep, SimSession

#: s between two /particles messages: the filter's particles are the largest message by far (about 8,000
#: floats a second at the lidar rate), and 2 Hz is plenty to watch them (docs/performance.md)
PARTICLE_LOG_PERIOD = 0.5


@dataclass
class Tally:
    """The run's plain accumulators: the clock, the truth's track, errors, clearance, contacts, commands."""

    t: float = 0.0
    true_xy: list[tuple[float, float]] = field(default_factory=list)
    errors: list[float] = field(default_factory=list)
    heading_errors: list[float] = field(default_factory=list)
    min_clearance: float = math.inf
    contact_steps: int = 0
    issued: int = 0
    next_particles: float = 0.0  # s: when the next /particles message is due


class Episode:
    """One run of ``scene`` on ``session`` with ``nav``; ``rec``: a RunRecorder, or None for no log.

    :meth:`begin` resets the navigator and makes the first control step; each :meth:`advance` finishes the
    current control step (command, physics, a replan) and makes the next one, until :attr:`outcome` is set.
    :attr:`step` is the navigator's step of the current control step, :attr:`physics` the last physics step,
    :attr:`odometry` and :attr:`scan` the current odometry and the latest scan.
    """

    def __init__(self, scene: Scene, seed: int, session: SimSession, nav: Navigator, rec: Any = None) -> None:
        self.scene, self.seed, self.session, self.nav, self.rec = scene, seed, session, nav, rec
        rates = scene.body.rates
        self.controls_per_scan = int(round(rates.control / rates.lidar))
        self.dt_control = 1.0 / rates.control
        self.last_step = int(math.ceil(scene.body.time_limit * rates.control))
        self.tally = Tally()
        self.outcome: tuple[str, str] | None = None
        self.k = 0
        self.step: NavStep | None = None
        self.physics: PhysicsStep | None = None
        self.odometry: Odometry | None = None  # the current control step's odometry
        self.scan: Scan | None = None  # the latest scan (taken at this or an earlier control step)
        self._agent_cmd: Command | None = None  # the last command an agent gave (issued = it changed)
        self.scores: dict[str, float] = {}  # the scene's benchmark scores, set by finish (results.run_scores)

    # --- the clock ------------------------------------------------------------------------------------------
    def begin(self, *, drive: bool = True) -> NavStep:
        """The prior map, the navigator's reset at the true start, the maps logged, the first control step.
        drive=False: the navigator only localizes this step (an agent will drive)."""
        scene, nav, session = self.scene, self.nav, self.session
        prior = scene.prior_map(component_rng(self.seed, "prior"))
        refined = nav.reset(session.true_pose(), prior, 0.0)
        if self.rec is not None:
            self.rec.grid("/map/truth", 0.0, scene.truth_map())
            self.rec.grid("/map/prior", 0.0, prior)
            self.rec.grid("/map/refined", 0.0, refined)
        self._particle_source = isinstance(nav.localizer, ParticleSource)
        self._scheduler = session.scheduler()
        return self._control_step(0, drive)

    def advance(self, command: Command | None = None) -> NavStep | None:
        """Finish the current control step and make the next: the navigator's command (or ``command``, an
        agent's, when given: then the navigator only localizes the next step), physics, a replan after a
        stop, the outcome. Returns the next step, or None once :attr:`outcome` is set."""
        if self.outcome is not None or self.step is None:
            raise RuntimeError("Episode.advance after the run ended (or before begin)")
        self.outcome = self._act(self.step, command)
        if self.outcome is None and self.k >= self.last_step:
            far = self.session.true_pose().distance_to(self.scene.goal)
            limit = self.scene.body.time_limit
            self.outcome = ("timeout", f"time limit {limit:g} s reached {far:.2f} m from the goal")
        if self.outcome is not None:
            return None
        return self._control_step(self.k + 1, command is None)

    def _control_step(self, k: int, drive: bool) -> NavStep:
        """Control step k: scheduled events, odometry, a scan every lidar period, the navigator."""
        session = self.session
        self.k = k
        t = self.tally.t = k * self.dt_control
        truth = self._truth = session.true_pose()
        self._record_events(self._scheduler.poll(t, truth))
        odom = self.odometry = session.odometry(t)
        scan = session.scan(t) if k % self.controls_per_scan == 0 else None
        self.scan = scan if scan is not None else self.scan
        observe = self.nav.step if drive else self.nav.observe
        step = self.step = observe(odom, scan, t, truth=truth)
        self._record_state(t, truth, step.estimate, odom, scan)
        return step

    def _act(self, step: NavStep, command: Command | None) -> tuple[str, str] | None:
        """Record the navigator's step, apply its command (or the agent's), step physics unless the stack
        decided, and after a stop let the navigator replan (a contact during the stop ends the run before)."""
        self._record_nav(step)
        cmd, issued = step.command, step.issued
        if command is not None:
            cmd, issued = command, command != self._agent_cmd
            self._agent_cmd = command
        if cmd is not None:
            self.session.apply(cmd)
            self.tally.issued += int(issued)
            if self.rec is not None:
                self.rec.cmd_vel(step.t, cmd, issued)
        hit = step.decision is None and self._physics(step.t)
        truth = self.session.true_pose() if hit or command is not None else self._truth
        end = outcome_of(self.scene, truth, step, hit, agent=command is not None)
        if end is not None or step.state != "stopping" or command is not None:
            return end
        replanned = self.nav.replan()
        self._record_nav(replanned)
        return outcome_of(self.scene, self._truth, replanned, False)

    def _physics(self, t: float) -> bool:
        """One control period of physics; True on a contact (and stop_on_collision)."""
        done = self.physics = self.session.physics()
        self.tally.contact_steps += done.contact_steps
        self.tally.min_clearance = min(self.tally.min_clearance, done.clearance)
        if self.rec is not None:
            self.rec.metrics(t + self.dt_control, done.clearance, int(done.contact_steps > 0), done.speed)
        return done.contact_steps > 0 and self.scene.body.stop_on_collision

    # --- recording ------------------------------------------------------------------------------------------
    def record_event(self, event: Event) -> None:
        """An event of the caller's (the run's outcome, an abort) into the log."""
        self._record_events((event,))

    def _record_events(self, events: Sequence[Event]) -> None:
        for ev in events if self.rec is not None else ():
            self.rec.event(ev)

    def _record_nav(self, step: NavStep) -> None:
        self._record_events(step.events)
        rec = self.rec
        if rec is None:
            return
        if step.plan is not None:
            rec.plan(step.t, step.plan)
        if step.tunnel is not None:
            rec.tunnel(step.t, step.tunnel)
        if step.map is not None:
            rec.grid("/map/updated", step.t, step.map)

    def _record_state(self, t: float, truth: Pose2, est: Estimate, odom: Odometry, scan: Scan | None) -> None:
        tally = self.tally
        tally.true_xy.append((truth.x, truth.y))
        err = truth.distance_to(est.pose)
        tally.errors.append(err)
        tally.heading_errors.append(abs(float(wrap_angle(truth.theta - est.pose.theta))))
        rec = self.rec
        if rec is None:
            return
        rec.state(t, truth, est, odom, self.session.lidar.sensor_offset, err, tally.heading_errors[-1])
        if scan is not None:
            rec.scan(t, scan)
            if self._particle_source and t >= tally.next_particles:
                tally.next_particles = t + PARTICLE_LOG_PERIOD - 1e-9
                poses, weights = self.nav.localizer.particles()
                rec.particles(t, poses, weights)

    # --- the end -------------------------------------------------------------------------------------------
    def finish(self, wall0: float | None = None) -> RunMetrics:
        """The run ended with :attr:`outcome`: its event and the summary record end the log; the metrics."""
        assert self.outcome is not None
        outcome, reason = self.outcome
        metrics = self.metrics(wall0)
        self.scores = results.run_scores(
            self.scene, outcome, metrics, self.tally.true_xy, self.dt_control, self.session.geometry.inradius
        )
        if self.rec is not None:
            info = {"outcome": outcome, "reason": reason}
            text = f"{outcome}: {reason}" if reason else outcome
            level = "info" if outcome == "reached" else "error"
            self.rec.event(Event(self.tally.t, "outcome", text, level, info))
            record = {**info, "metrics": results.jsonable(asdict(metrics))}
            if self.scores:  # only scenes with a scoring section: every other record stays as it was
                record["scores"] = results.jsonable(self.scores)
            self.rec.finish(record)
            self.rec = None
        return metrics

    def abort(self, reason: str, tb: str = "") -> None:
        """The run broke off (an exception, Ctrl-C, a closed environment): the log ends as ``aborted``,
        truncated but readable."""
        self.outcome = ("aborted", reason)
        if self.rec is None:
            return
        self.rec.event(Event(self.tally.t, "aborted", reason, "error", {"traceback": tb}))
        try:
            metrics = results.jsonable(asdict(self.metrics(None)))
        except Exception:  # the metrics themselves may be what broke
            metrics = {}
        self.rec.finish({"outcome": "aborted", "reason": reason, "metrics": metrics})
        self.rec = None

    # --- figures --------------------------------------------------------------------------------------------
    def metrics(self, wall0: float | None) -> RunMetrics:
        """The run's figures so far (wall0: perf_counter at the start, None for no wall time)."""
        tally, nav = self.tally, self.nav
        xy = np.asarray(tally.true_xy, dtype=float).reshape(-1, 2)
        length = float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1))) if len(xy) > 1 else 0.0
        err, herr = np.asarray(tally.errors, dtype=float), np.asarray(tally.heading_errors, dtype=float)
        wall = time.perf_counter() - wall0 if wall0 is not None else 0.0
        return RunMetrics(
            sim_time=tally.t,
            wall_time=wall,
            real_time_factor=tally.t / wall if wall > 0 else 0.0,
            path_length=length,
            planned_length=nav.planned_length,
            min_clearance=tally.min_clearance,
            contacts=tally.contact_steps,
            loc_error_mean=float(err.mean()) if err.size else 0.0,
            loc_error_rms=float(np.sqrt(np.mean(err**2))) if err.size else 0.0,
            loc_error_max=float(err.max()) if err.size else 0.0,
            heading_error_max=float(herr.max()) if herr.size else 0.0,
            commands_issued=tally.issued,
            replans=nav.replans,
            stops=nav.stops,
            plan_time=nav.plan_time,
            goal_distance=self.session.true_pose().distance_to(self.scene.goal),
        )


def stack_label(scene: Scene, own: Mapping[str, Any]) -> str:
    """The scene's stack with the components that differ from it ("paper+controller=mine",
    :func:`results.scene_stack_label`), and "... with own planner, ..." when the caller passed objects."""
    mine = [kind for kind in KINDS if kind in own]
    label = results.scene_stack_label(scene, skip=mine)
    return f"{label} with own {', '.join(mine)}" if mine else label


def open_recorder(
    scene: Scene,
    seed: int,
    stack: str,
    own: Mapping[str, Any],
    nav: Navigator,
    session: SimSession,
    log_path: Path | None,
    overwrite: bool,
    sink: MessageSink | None,
) -> RunRecorder | None:
    """The run's log (and/or live sink) with its metadata and scene attachment; None for neither."""
    if log_path is None and sink is None:
        return None
    from ..recording.writer import RunRecorder

    metadata = results.run_metadata(scene, seed, stack, own, nav.components, session)
    try:
        if log_path is not None:
            log_path.parent.mkdir(parents=True, exist_ok=True)
        return RunRecorder(
            log_path, metadata=metadata, scene_text=scene.to_yaml(), overwrite=overwrite, sink=sink
        )
    except FileExistsError:
        raise BadInput(str(log_path), None, "log file exists (use --overwrite)") from None
    except OSError as exc:  # no permission, a file where a folder should be, a file system like /sys
        raise BadInput(str(log_path), None, f"cannot write the log ({exc.strerror or exc})") from None


#: what a contact means, by the navigator's state during the control period it happened in
_CONTACT = {
    "planning": "contact while an agent drives",
    "waiting_for_start": "contact while waiting to plan",
    "stopping": "contact while stopping",
    "following": "contact with an obstacle",
}


def outcome_of(
    scene: Scene, truth: Pose2, step: NavStep, hit: bool, *, agent: bool = False
) -> tuple[str, str] | None:
    """The run's (outcome, reason) once a control step ends it, else None: the one place outcomes are
    decided (the time limit, a timeout, is the clock's: :meth:`Episode.advance`; an exception ends a run
    as aborted: :func:`gridnav_bullet.run.runner.run`). truth: the true pose the outcome is judged at (after
    the physics for a contact). The stack's "arrived" is reached or missed by the TRUE pose; its stuck /
    no_path are the navigator's; a contact (with stop_on_collision) is a collision. agent: an outside
    controller drives, and the run is reached once the true pose is within the goal tolerance."""
    body = scene.body
    decision = step.decision
    d = truth.distance_to(scene.goal)
    if decision is not None and decision.outcome == "arrived":
        if d <= body.goal_tolerance:
            return "reached", ""
        return "missed", (
            f"the controller finished at the estimated goal but the true pose is {d:.2f} m "
            f"away (tolerance {body.goal_tolerance:g} m)"
        )
    if decision is not None:
        return decision.outcome, decision.reason
    if hit:
        return "collision", f"{_CONTACT[step.state]} at ({truth.x:.2f}, {truth.y:.2f})"
    if agent and d <= body.goal_tolerance:
        return "reached", ""
    return None
