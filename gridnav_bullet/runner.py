"""The run loop: the only code that owns the (simulated) clock.

Per control step (default 20 Hz) the runner fires the scene's scheduled events into the simulator session
(:mod:`gridnav_bullet.sim.session`), reads the odometry and, every lidar period (10 Hz), a scan, hands them to
the :class:`~gridnav_bullet.navigator.Navigator` (the whole stack), records what it did, applies its command
and steps physics for one control period (240 Hz, contacts counted per physics step, the true clearance
measured after it). After a stop for a replan the navigator replans once that period is over. The run's
outcome is decided in one place, :func:`_outcome_of`; the metrics come from plain accumulators (:class:`_Tally`)
and the navigator's counters.
"""

from __future__ import annotations

import math
import signal
import threading
import time
import traceback
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import results
from .errors import BadInput
from .geometry import Pose2, wrap_angle
from .interfaces import Estimate, Event, Odometry, ParticleSource, Scan
from .navigator import MAX_REPLANS, PLAN_RETRY_PERIOD, Navigator, NavStep  # noqa: F401 (API)
from .registry import KINDS
from .results import OUTCOMES, RunMetrics, RunResult, default_log_path  # noqa: F401 (API)
from .scene import Scene, component_rng

if TYPE_CHECKING:
    from .recording.writer import MessageSink
    from .sim.session import SimSession

#: s between two /particles messages: the filter's particles are the largest message by far (about 8,000
#: floats a second at the lidar rate), and 2 Hz is plenty to watch them (docs/performance.md)
PARTICLE_LOG_PERIOD = 0.5


class RunAborted(Exception):
    """Raised out of :func:`run` after the log was finished with outcome ``aborted``."""


class Terminated(KeyboardInterrupt):
    """SIGTERM during a run: handled like Ctrl-C (the log is finished with outcome ``aborted``)."""


def _raise_terminated(signum: int, frame: Any) -> None:
    raise Terminated("terminated (SIGTERM)")


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """While a run goes on in the main thread, SIGTERM raises :class:`Terminated`; elsewhere a no-op."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run(
    scene: Scene,
    *,
    seed: int | None = None,
    log_path: Path | str | None = None,
    out_dir: Path | str | None = None,
    record: bool = True,
    gui: bool = False,
    components: Mapping[str, Any] | None = None,
    overwrite: bool = False,
    sink: MessageSink | None = None,
) -> RunResult:
    """Run a scene to its end and return the result.

    seed: overrides the scene's seed (every random stream derives from it). log_path / out_dir: where the
    MCAP log goes (default logs/<scene>/seed<N>-<stack>-<utc>.mcap). components: objects of your own that
    satisfy the protocols, by kind ("planner": MyPlanner(), ...), used instead of the scene's entries.
    sink: gets every logged message too, also with record=False (a live viewer, :mod:`gridnav_bullet.live`).
    """
    runner = _Runner(
        scene, seed=scene.seed if seed is None else int(seed), gui=gui, components=components or {}
    )
    path: Path | None = None
    if record:
        path = (
            Path(log_path)
            if log_path is not None
            else default_log_path(scene, runner.seed, out_dir and Path(out_dir))
        )
    return runner.execute(path, overwrite=overwrite, sink=sink)


@dataclass
class _Tally:
    """The run's plain accumulators: the clock, the truth's track, errors, clearance, contacts, commands."""

    t: float = 0.0
    true_xy: list[tuple[float, float]] = field(default_factory=list)
    errors: list[float] = field(default_factory=list)
    heading_errors: list[float] = field(default_factory=list)
    min_clearance: float = math.inf
    contact_steps: int = 0
    issued: int = 0
    next_particles: float = 0.0  # s: when the next /particles message is due


class _Runner:
    def __init__(self, scene: Scene, *, seed: int, gui: bool, components: Mapping[str, Any]) -> None:
        self.scene, self.seed, self.gui = scene, seed, gui
        self.user_components = dict(components)
        rates = scene.body.rates
        self.controls_per_scan = int(round(rates.control / rates.lidar))
        self.dt_control = 1.0 / rates.control
        self.rec: Any = None
        self.tally = _Tally()
        self.session: SimSession  # both built by execute, before anything reads them
        self.nav: Navigator

    # --- set-up and end -----------------------------------------------------------------------------------
    def execute(
        self, log_path: Path | None, *, overwrite: bool, sink: MessageSink | None = None
    ) -> RunResult:
        wall0 = time.perf_counter()
        from .sim.session import SimSession

        session = self.session = SimSession(self.scene, self.seed, gui=self.gui)
        try:
            self.nav = Navigator.from_scene(
                self.scene,
                seed=self.seed,
                geometry=session.geometry,
                braking=session.braking,
                components=self.user_components,
            )
            self._open_log(log_path, overwrite, sink)
            try:
                with _sigterm_as_interrupt():
                    outcome, reason = self._loop()
            except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM as Terminated
                why = "terminated (SIGTERM)" if isinstance(exc, Terminated) else "interrupted (Ctrl-C)"
                self._abort(why, traceback.format_exc())
                raise
            except Exception as exc:
                self._abort(f"{type(exc).__name__}: {exc}", traceback.format_exc())
                raise
            metrics = self._metrics(wall0)
            own, comps = self.user_components, self.nav.components
            names = {k: results.type_name(self.scene, own, k, comps) for k in KINDS}
            if self.rec is not None:
                info = {"outcome": outcome, "reason": reason}
                text = f"{outcome}: {reason}" if reason else outcome
                level = "info" if outcome == "reached" else "error"
                self.rec.event(Event(self.tally.t, "outcome", text, level, info))
                self.rec.finish({**info, "metrics": results.jsonable(asdict(metrics))})
            stack = self._stack_label()
            return RunResult(self.scene.name, self.seed, stack, outcome, reason, metrics, log_path, names)
        finally:
            session.close()

    def _open_log(self, log_path: Path | None, overwrite: bool, sink: MessageSink | None) -> None:
        if log_path is None and sink is None:
            return
        from .recording.writer import RunRecorder

        if log_path is not None:
            log_path.parent.mkdir(parents=True, exist_ok=True)
        own, comps = self.user_components, self.nav.components
        metadata = results.run_metadata(self.scene, self.seed, self._stack_label(), own, comps, self.session)
        try:
            self.rec = RunRecorder(
                log_path, metadata=metadata, scene_text=self.scene.to_yaml(), overwrite=overwrite, sink=sink
            )
        except FileExistsError:
            raise BadInput(str(log_path), None, "log file exists (use --overwrite)") from None

    def _stack_label(self) -> str:
        """The scene's stack, or "<stack> with own planner, ..." when the caller passed components."""
        own = [kind for kind in KINDS if kind in self.user_components]
        return f"{self.scene.body.stack} with own {', '.join(own)}" if own else self.scene.body.stack

    def _abort(self, reason: str, tb: str) -> None:
        if self.rec is None:
            return
        self.rec.event(Event(self.tally.t, "aborted", reason, "error", {"traceback": tb}))
        try:
            metrics = results.jsonable(asdict(self._metrics(None)))
        except Exception:  # the metrics themselves may be what broke
            metrics = {}
        self.rec.finish({"outcome": "aborted", "reason": reason, "metrics": metrics})

    # --- the clock ----------------------------------------------------------------------------------------
    def _loop(self) -> tuple[str, str]:
        scene, nav, session = self.scene, self.nav, self.session
        prior = scene.prior_map(component_rng(self.seed, "prior"))
        refined = nav.reset(session.true_pose(), prior, 0.0)
        if self.rec is not None:
            self.rec.grid("/map/truth", 0.0, scene.truth_map())
            self.rec.grid("/map/prior", 0.0, prior)
            self.rec.grid("/map/refined", 0.0, refined)
        self.particle_source = isinstance(nav.localizer, ParticleSource)
        scheduler = session.scheduler()
        for k in range(int(math.ceil(scene.body.time_limit * scene.body.rates.control)) + 1):
            t = self.tally.t = k * self.dt_control
            truth = session.true_pose()
            self._record_events(scheduler.poll(t, truth))
            odom = session.odometry(t)
            scan = session.scan(t) if k % self.controls_per_scan == 0 else None
            step = nav.step(odom, scan, t, truth=truth)
            self._record_state(t, truth, step.estimate, odom, scan)
            end = self._act(step, truth)
            if end is not None:
                return end
        return _outcome_of(scene, session.true_pose(), None, None, timeout=True)

    def _act(self, step: NavStep, truth: Pose2) -> tuple[str, str] | None:
        """Record the navigator's step, apply its command, step physics unless the stack decided, and
        after a stop let the navigator replan (a contact during the stop ends the run before)."""
        self._record_nav(step)
        if step.command is not None:
            self.session.apply(step.command)
            self.tally.issued += int(step.issued)
            if self.rec is not None:
                self.rec.cmd_vel(step.t, step.command, step.issued)
        hit = step.decision is None and self._physics(step.t)
        end = _outcome_of(self.scene, self.session.true_pose() if hit else truth, step, hit)
        if end is not None or step.state != "stopping":
            return end
        replanned = self.nav.replan()
        self._record_nav(replanned)
        return _outcome_of(self.scene, truth, replanned, False)

    def _physics(self, t: float) -> bool:
        """One control period of physics; True on a contact (and stop_on_collision)."""
        done = self.session.physics()
        self.tally.contact_steps += done.contact_steps
        self.tally.min_clearance = min(self.tally.min_clearance, done.clearance)
        if self.rec is not None:
            self.rec.metrics(t + self.dt_control, done.clearance, int(done.contact_steps > 0), done.speed)
        return done.contact_steps > 0 and self.scene.body.stop_on_collision

    # --- recording ----------------------------------------------------------------------------------------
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
            if self.particle_source and t >= tally.next_particles:
                tally.next_particles = t + PARTICLE_LOG_PERIOD - 1e-9
                poses, weights = self.nav.localizer.particles()
                rec.particles(t, poses, weights)

    # --- metrics ------------------------------------------------------------------------------------------
    def _metrics(self, wall0: float | None) -> RunMetrics:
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


#: what a contact means, by the navigator's state during the control period it happened in
_CONTACT = {
    "waiting_for_start": "contact while waiting to plan",
    "stopping": "contact while stopping",
    "following": "contact with an obstacle",
}


def _outcome_of(
    scene: Scene, truth: Pose2, step: NavStep | None, hit: bool | None, *, timeout: bool = False
) -> tuple[str, str] | None:
    """The run's (outcome, reason) once it ends, else None: the one place outcomes are decided. truth: the
    true pose the outcome is judged at (after the contact's physics for a collision). A stack's "arrived"
    is reached or missed by the TRUE pose; its stuck / no_path are the navigator's; a contact (with
    stop_on_collision) is a collision; the time limit a timeout. Exceptions end a run as aborted
    (_Runner._abort)."""
    body = scene.body
    if timeout:
        far = truth.distance_to(scene.goal)
        return "timeout", f"time limit {body.time_limit:g} s reached {far:.2f} m from the goal"
    assert step is not None
    decision = step.decision
    if decision is not None and decision.outcome == "arrived":
        d = truth.distance_to(scene.goal)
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
    return None
