"""The run loop: the only code that steps physics and owns the (simulated) clock.

Per control step (default 20 Hz): read wheel odometry -> localizer.predict; every lidar period (10 Hz) a scan
-> localizer.correct; estimate -> controller.step -> command -> robot; physics steps (240 Hz) with a contact
check after each; the true clearance of the body once per control step; scheduled events; everything logged.
A controller's "replan" marks the scan's new points in the robot's map (through the ESTIMATED pose), refines
the updated map and plans again from the estimate. Outcomes are decided in one place, :func:`_outcome_of`.
"""

from __future__ import annotations

import json
import math
import platform
import signal
import threading
import time
import traceback
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import __version__
from .errors import BadInput
from .events import EventScheduler, FaultState, keep_clear_circle
from .geometry import Pose2, wrap_angle
from .grid import OccupancyGrid
from .interfaces import (
    Command,
    Estimate,
    Event,
    GoalBlocked,
    Holdable,
    Localizer,
    MapAware,
    Odometry,
    OdometryAware,
    ParticleSource,
    PlanningError,
    PlanStartSource,
    Scan,
    StartBlocked,
    TruthAware,
    UncertaintyAware,
)
from .interfaces import Path as PlanPath
from .localization.scan_match import register_scan
from .map_update import CLEAR_KEEP_DISTANCES, WorkingMap
from .params import parse_params
from .registry import KINDS
from .safety import apply_verdict, monitor_for
from .scene import EventSpec, Scene, component_rng, resolve_path

if TYPE_CHECKING:
    from .recording.writer import MessageSink

OUTCOMES = ("reached", "collision", "timeout", "no_path", "stuck", "missed", "aborted")

#: s between two /particles messages: the filter's particles are the largest message by far (about 8,000
#: floats a second at the lidar rate), and 2 Hz is plenty to watch them (docs/performance.md)
PARTICLE_LOG_PERIOD = 0.5
#: hard bound on replans per run, whatever the controller's own bounds
MAX_REPLANS = 60
#: while a blocked start is retried (planner_patience), one plan attempt every this many simulated seconds
PLAN_RETRY_PERIOD = 0.25


@dataclass(frozen=True)
class RunMetrics:
    """Figures of one run. Times in s, lengths in m. contacts: physics steps with a contact between the
    robot and anything but the floor. loc_error_*: position error of the estimate against the truth.
    goal_distance: the true pose's distance to the goal when the run ended (m; NaN before the robot exists)."""

    sim_time: float = 0.0
    wall_time: float = 0.0
    real_time_factor: float = 0.0
    path_length: float = 0.0
    planned_length: float = 0.0
    min_clearance: float = math.inf
    contacts: int = 0
    loc_error_mean: float = 0.0
    loc_error_rms: float = 0.0
    loc_error_max: float = 0.0
    heading_error_max: float = 0.0
    commands_issued: int = 0
    replans: int = 0
    stops: int = 0
    plan_time: float = 0.0
    goal_distance: float = math.nan


@dataclass(frozen=True)
class RunResult:
    """What :func:`run` returns: the outcome (one of OUTCOMES) with its reason, the metrics and the log."""

    scene: str
    seed: int
    stack: str
    outcome: str
    reason: str
    metrics: RunMetrics
    log_path: Path | None
    components: dict[str, str] = field(default_factory=dict)

    @property
    def reached(self) -> bool:
        return self.outcome == "reached"

    def line(self) -> str:
        m = self.metrics
        clear = f"{m.min_clearance:.2f} m" if math.isfinite(m.min_clearance) else "n/a"
        parts = [
            f"{self.outcome}" + (f" ({self.reason})" if self.reason and not self.reached else ""),
            f"scene {self.scene}",
            f"stack {self.stack}",
            f"seed {self.seed}",
            f"time {m.sim_time:.1f} s",
            f"path {m.path_length:.2f} m",
            f"min clearance {clear}",
            f"contacts {m.contacts}",
            f"loc error mean {m.loc_error_mean:.3f} m max {m.loc_error_max:.3f} m",
            f"replans {m.replans}",
            f"{m.real_time_factor:.0f}x real time",
        ]
        if self.log_path is not None:
            parts.append(f"log {self.log_path}")
        return " | ".join(parts)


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


def default_log_path(scene: Scene, seed: int, out_dir: Path | None = None) -> Path:
    stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S-%f")
    base = Path(out_dir) if out_dir is not None else Path.cwd() / "logs"
    return base / scene.name / f"seed{seed}-{scene.body.stack}-{stamp}.mcap"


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


#: what _plan returns while a blocked start is retried: the run goes on, standing still
WAITING: tuple[str, str] = ("waiting", "")


@dataclass
class _PlanRetry:
    """A blocked start being retried: the attempt that failed first (first plan or a replan), when, the
    deadline (planner_patience later), the next attempt and how many were made."""

    first: bool
    since: float
    deadline: float
    next_try: float = 0.0
    attempts: int = 0


class _Runner:
    def __init__(self, scene: Scene, *, seed: int, gui: bool, components: Mapping[str, Any]) -> None:
        for kind in components:
            if kind not in KINDS:
                raise BadInput("<code>", f"components.{kind}", f"unknown kind; kinds: {', '.join(KINDS)}")
        self.scene = scene
        self.seed = seed
        self.gui = gui
        self.user_components = dict(components)
        body = scene.body
        self.rates = body.rates
        self.steps_per_control = int(round(self.rates.physics / self.rates.control))
        self.controls_per_scan = int(round(self.rates.control / self.rates.lidar))
        self.dt_control = 1.0 / self.rates.control
        self.events: list[Event] = []
        self.rec: Any = None
        self._wheel_friction: float | None = None
        self.last_scan: Scan | None = None
        self.safety_hold = 0.0  # s the safety monitor has kept the robot still without a break
        self._next_particles = 0.0  # s: when the next /particles message is due

    # --- set-up -------------------------------------------------------------------------------------------
    def _build_sim(self) -> None:
        from .sim.lidar import Lidar, LidarParams
        from .sim.robot import DriveParams, Robot
        from .sim.world import World, WorldParams

        scene, body = self.scene, self.scene.body
        drive = parse_params(DriveParams, body.robot.drive, prefix="robot.drive")
        lidar_p = parse_params(LidarParams, body.robot.lidar, prefix="robot.lidar")
        self.lidar_params = lidar_p
        world_params = WorldParams(
            timestep=1.0 / self.rates.physics,
            wall_height=body.world.wall_height,
            gui=self.gui,
            solver_iterations=body.world.solver_iterations,
        )
        self.world = World(
            scene.world_rects(known_only=False),
            scene.truth_source_grid(),
            world_params,
            grid_threshold=body.world.map_occupied,
        )
        urdf = resolve_path(body.robot.urdf, scene.base_dir)
        self.robot = Robot(self.world, urdf, scene.start, drive, component_rng(self.seed, "robot"))
        self.lidar = Lidar(self.world, self.robot, lidar_p, component_rng(self.seed, "lidar"))
        self.geometry = self.robot.geometry

    def _build_components(self) -> dict[str, Any]:
        comps: dict[str, Any] = {}
        for kind in KINDS:
            if kind in self.user_components:
                comps[kind] = self.user_components[kind]
            else:
                comps[kind] = self.scene.build(kind, robot=self.geometry, seed=self.seed)
        return comps

    def _metadata(self, comps: Mapping[str, Any]) -> dict[str, str]:
        import mcap
        import pybullet  # noqa: F401

        body = self.scene.body
        return {
            "scene": self.scene.name,
            "scene_file": self.scene.source,
            "seed": str(self.seed),
            "stack": self._stack_label(),
            "localizer": self._type_name("localizer", comps),
            "planner": self._type_name("planner", comps),
            "controller": self._type_name("controller", comps),
            "refiner": self._type_name("refiner", comps),
            "parameters": json.dumps({k: self.scene.component(k) for k in KINDS}, sort_keys=True),
            "rates": json.dumps(asdict(self.rates)),
            "goal": json.dumps(list(body.goal)),
            "goal_tolerance": str(body.goal_tolerance),
            "start": json.dumps(list(body.start)),
            # the pose the localizer is reset with, exact (repr floats): offline replays start from it
            "initial_pose": json.dumps([float(v) for v in self.robot.true_pose().as_array()]),
            "robot_half_extent": json.dumps(list(self.geometry.half_extent)),
            "gridnav_bullet": __version__,
            "python": platform.python_version(),
            "numpy": np.__version__,
            "mcap": getattr(mcap, "__version__", "unknown"),
            "pybullet": _pybullet_version(),
            "started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        }

    def _stack_label(self) -> str:
        """The scene's stack, or "<stack> with own planner, ..." when the caller passed components."""
        own = [kind for kind in KINDS if kind in self.user_components]
        return f"{self.scene.body.stack} with own {', '.join(own)}" if own else self.scene.body.stack

    def _type_name(self, kind: str, comps: Mapping[str, Any]) -> str:
        if kind in self.user_components:
            return f"{type(comps[kind]).__module__}.{type(comps[kind]).__qualname__}"
        return str(self.scene.component(kind).get("type", "?"))

    # --- the loop -----------------------------------------------------------------------------------------
    def execute(
        self, log_path: Path | None, *, overwrite: bool, sink: MessageSink | None = None
    ) -> RunResult:
        wall0 = time.perf_counter()
        self._build_sim()
        try:
            comps = self._build_components()
            self.comps = comps
            if log_path is not None or sink is not None:
                from .recording.writer import RunRecorder

                if log_path is not None:
                    log_path.parent.mkdir(parents=True, exist_ok=True)
                try:
                    self.rec = RunRecorder(
                        log_path,
                        metadata=self._metadata(comps),
                        scene_text=self.scene.to_yaml(),
                        overwrite=overwrite,
                        sink=sink,
                    )
                except FileExistsError:
                    raise BadInput(str(log_path), None, "log file exists (use --overwrite)") from None
            self.log_path = log_path
            try:
                with _sigterm_as_interrupt():
                    outcome, reason = self._loop(comps)
            except Terminated:
                self._abort("terminated (SIGTERM)", traceback.format_exc())
                raise
            except KeyboardInterrupt:
                self._abort("interrupted (Ctrl-C)", traceback.format_exc())
                raise
            except Exception as exc:
                self._abort(f"{type(exc).__name__}: {exc}", traceback.format_exc())
                raise
            metrics = self._metrics(wall0)
            result = RunResult(
                self.scene.name,
                self.seed,
                self._stack_label(),
                outcome,
                reason,
                metrics,
                log_path,
                {k: self._type_name(k, comps) for k in KINDS},
            )
            if self.rec is not None:
                self.rec.event(
                    Event(
                        self.t,
                        "outcome",
                        f"{outcome}: {reason}" if reason else outcome,
                        "info" if outcome == "reached" else "error",
                        {"outcome": outcome, "reason": reason},
                    )
                )
                self.rec.finish({"outcome": outcome, "reason": reason, "metrics": _jsonable(asdict(metrics))})
            return result
        finally:
            self.world.close()

    def _abort(self, reason: str, tb: str) -> None:
        if self.rec is None:
            return
        t = getattr(self, "t", 0.0)
        self.rec.event(Event(t, "aborted", reason, "error", {"traceback": tb}))
        try:
            metrics = _jsonable(asdict(self._metrics(None)))
        except Exception:  # the metrics themselves may be what broke
            metrics = {}
        self.rec.finish({"outcome": "aborted", "reason": reason, "metrics": metrics})

    def _emit(self, ev: Event) -> None:
        self.events.append(ev)
        if self.rec is not None:
            self.rec.event(ev)

    def _loop(self, comps: Mapping[str, Any]) -> tuple[str, str]:
        scene, body = self.scene, self.scene.body
        localizer: Localizer = comps["localizer"]
        planner, controller, refiner = comps["planner"], comps["controller"], comps["refiner"]
        rec = self.rec
        goal = scene.goal
        self.t = 0.0
        self.true_xy: list[tuple[float, float]] = []
        self.errors: list[float] = []
        self.heading_errors: list[float] = []
        self.min_clearance = math.inf
        self.contact_steps = 0
        self.issued = 0
        self.replans = 0
        self.stops = 0
        self.plan_time = 0.0
        self.planned_length = 0.0
        self.faults = FaultState()
        self._retry: _PlanRetry | None = None  # a blocked start being retried (planner_patience)
        self._gave_up_after: float | None = None  # s waited on a start that stayed blocked
        self._raw_odom: Pose2 | None = None  # the robot's odometry pose at the last control step
        self._biased_odom: Pose2 | None = None  # the reported pose once an odometry_bias fault began

        prior = scene.prior_map(component_rng(self.seed, "prior"))
        self.map = WorkingMap(prior, self.geometry.inradius)  # prior + what replans add (map_update.py)
        refined = refiner.refine(prior)
        self.refined = refined
        truth0 = self.robot.true_pose()
        localizer.reset(truth0, refined, 0.0)
        # optional protocols, checked once (a runtime_checkable isinstance costs tens of microseconds)
        truth_aware = isinstance(localizer, TruthAware)
        self.particle_source = isinstance(localizer, ParticleSource)
        holdable = isinstance(controller, Holdable)
        odometry_aware = isinstance(controller, OdometryAware)
        if truth_aware:
            localizer.observe_truth(truth0, 0.0)
        if rec is not None:
            rec.grid("/map/truth", 0.0, scene.truth_map())
            rec.grid("/map/prior", 0.0, prior)
            rec.grid("/map/refined", 0.0, refined)

        scheduler = EventScheduler(
            body.events,
            spawn=self._spawn,
            start_fault=self._start_fault,
            end_fault=self._end_fault,
        )
        safety = monitor_for(
            body.safety, self.geometry, decel=self.robot.params.max_accel, control_period=self.dt_control
        )
        n_steps = int(math.ceil(body.time_limit * self.rates.control))
        last_cmd: Command | None = None
        scan = None
        for k in range(n_steps + 1):
            t = k * self.dt_control
            self.t = t
            truth = self.robot.true_pose()
            for ev in scheduler.poll(t, truth):
                self._emit(ev)
            odom = self._odometry(t)
            localizer.predict(odom)
            if odometry_aware:
                controller.observe_odometry(odom)
            if truth_aware:
                localizer.observe_truth(truth, t)
            scan = self.lidar.scan(t) if k % self.controls_per_scan == 0 else None
            if scan is not None:
                localizer.correct(scan)
                self.last_scan = scan
            est = localizer.estimate()
            self._record_state(t, truth, est, odom, scan, localizer)
            retry = self._retry
            if k == 0 or (retry is not None and t >= retry.next_try - 1e-9):
                # the first plan starts from the estimate after the first scan's correction; a retry from
                # the estimate of now
                status = self._plan(
                    planner,
                    controller,
                    self.refined,
                    est.pose if k == 0 else self._plan_start(controller, est),
                    goal,
                    first=retry.first if retry is not None else True,
                    std=(est.position_std, est.heading_std),
                )
                if status is not None and status is not WAITING:
                    return status
            if self._retry is not None:  # the start is blocked: stand still and keep localizing
                stop = Command.stop()
                self._apply(stop, t, issued=last_cmd != stop)
                last_cmd = stop
                if self._physics():
                    truth = self.robot.true_pose()
                    return "collision", f"contact while waiting to plan at ({truth.x:.2f}, {truth.y:.2f})"
                continue

            out = controller.step(est, scan, t)
            for ev in out.events:
                self._emit(ev)
            if out.tunnel is not None and rec is not None:
                rec.tunnel(t, out.tunnel)
            verdict = safety.check(t, scan, est, out.command)  # the safety layer (gridnav_bullet/safety.py)
            for ev in verdict.events:
                self._emit(ev)
            if verdict.end is not None and out.status == "active":
                self._apply(Command.stop(), t, issued=last_cmd != Command.stop())
                return verdict.end
            out = apply_verdict(out, verdict, last_cmd)
            if verdict.overridden:
                self.safety_hold += self.dt_control
                if holdable:
                    controller.hold(self.dt_control)
                usable = (
                    self.last_scan is not None
                    and t - self.last_scan.stamp <= 2 * self.dt_control * self.controls_per_scan
                    and safety.scan_usable(t)  # a scan of dropped beams is not mapped from
                )
                if self.safety_hold >= safety.params.replan_after and usable and not est.lost:
                    self.safety_hold = 0.0
                    self._emit(
                        Event(
                            t,
                            "safety_replan",
                            "the safety stop held: map the obstacle and plan again",
                            "warning",
                            {},
                        )
                    )
                    out = replace(out, status="replan", reason="safety stop held")
            else:
                self.safety_hold = 0.0
            cmd = out.command
            if out.status == "done":
                self._apply(Command.stop(), t, issued=last_cmd != Command.stop())
                d = truth.distance_to(goal)
                if d <= body.goal_tolerance:
                    return "reached", ""
                return "missed", (
                    f"the controller finished at the estimated goal but the true pose is {d:.2f} m "
                    f"away (tolerance {body.goal_tolerance:g} m)"
                )
            if out.status == "stuck":
                self._apply(Command.stop(), t, issued=True)
                return "stuck", out.reason or "controller gave up"
            if out.status == "replan":
                self.stops += 1
                self._apply(Command.stop(), t, issued=last_cmd != Command.stop())
                last_cmd = Command.stop()
                if self._physics():  # the base decelerates while the map is updated
                    truth = self.robot.true_pose()
                    return "collision", f"contact while stopping at ({truth.x:.2f}, {truth.y:.2f})"
                result = self._replan(planner, controller, refiner, localizer, goal, out.reason)
                if result is not None and result is not WAITING:
                    return result
                continue
            self._apply(cmd, t, issued=out.issued)
            last_cmd = cmd
            if self._physics():
                truth = self.robot.true_pose()
                return "collision", f"contact with an obstacle at ({truth.x:.2f}, {truth.y:.2f})"
        return (
            "timeout",
            f"time limit {body.time_limit:g} s reached {self.robot.true_pose().distance_to(goal):.2f} m from the goal",
        )

    # --- pieces of the loop ---------------------------------------------------------------------------
    def _odometry(self, t: float) -> Odometry:
        """The odometry the localizer is given: the robot's, or under an odometry_bias fault the robot's
        increments dead-reckoned with a heading that drifts by the bias (rad/s). The drifted heading also
        bends the integrated position, as a gyro bias does, and the drift stays after the fault ends."""
        odom = self.robot.read_odometry(t)
        prev_raw, self._raw_odom = self._raw_odom, odom.pose
        bias = self.faults.odometry_bias
        if self._biased_odom is None:
            if bias == 0.0:
                return odom
            self._biased_odom = prev_raw if prev_raw is not None else odom.pose
        step = odom.pose.relative_to(prev_raw) if prev_raw is not None else Pose2(0.0, 0.0, 0.0)
        moved = self._biased_odom.compose(step)
        self._biased_odom = Pose2(moved.x, moved.y, float(wrap_angle(moved.theta + bias * self.dt_control)))
        return Odometry(odom.stamp, self._biased_odom, odom.v, odom.omega + bias)

    def _apply(self, cmd: Command, t: float, *, issued: bool) -> None:
        self.robot.apply(cmd, self.dt_control)
        if issued:
            self.issued += 1
        if self.rec is not None:
            self.rec.cmd_vel(t, cmd, issued)

    def _physics(self) -> bool:
        """Step physics for one control period; True on a contact (and stop_on_collision)."""
        hit = False
        for _ in range(self.steps_per_control):
            if self.faults.push_force is not None:
                self.robot.push(self.faults.push_force)
            self.world.step()
            if self.robot.contacts() > 0:
                self.contact_steps += 1
                hit = True
        clearance = self.robot.min_clearance()
        self.min_clearance = min(self.min_clearance, clearance)
        if self.rec is not None:
            v, _ = self.robot.true_velocity()
            self.rec.metrics(self.t + self.dt_control, clearance, int(hit), abs(v))
        return hit and self.scene.body.stop_on_collision

    def _record_state(
        self, t: float, truth: Pose2, est: Any, odom: Odometry, scan: Any, localizer: Any
    ) -> None:
        self.true_xy.append((truth.x, truth.y))
        err = truth.distance_to(est.pose)
        self.errors.append(err)
        self.heading_errors.append(abs(float(wrap_angle(truth.theta - est.pose.theta))))
        rec = self.rec
        if rec is None:
            return
        rec.state(t, truth, est, odom, self.lidar.sensor_offset, err, self.heading_errors[-1])
        if scan is not None:
            rec.scan(t, scan)
            if self.particle_source and t >= self._next_particles:
                self._next_particles = t + PARTICLE_LOG_PERIOD - 1e-9
                poses, weights = localizer.particles()
                rec.particles(t, poses, weights)
        health = getattr(localizer, "health", None)
        if scan is not None and callable(health):
            h = health()
            if h.get("injected", 0):
                self._emit(
                    Event(
                        t,
                        "particles_injected",
                        f"{h['injected']} random particles injected",
                        "debug",
                        {"injected": int(h["injected"]), "n_eff": float(h.get("n_eff", 0.0))},
                    )
                )
        if est.lost and not getattr(self, "_lost_reported", False):
            self._emit(Event(t, "localizer_lost", "the localizer reports it has lost the robot", "warning"))
            self._lost_reported = True
        elif not est.lost and getattr(self, "_lost_reported", False):
            self._emit(Event(t, "localizer_recovered", "the localizer has found the robot again", "info"))
            self._lost_reported = False

    def _plan(
        self,
        planner: Any,
        controller: Any,
        grid: OccupancyGrid,
        start: Pose2,
        goal: Pose2,
        *,
        first: bool,
        std: tuple[float, float] | None = None,
    ) -> tuple[str, str] | None:
        """Plan from ``start`` and hand the path to the controller: None on success, WAITING while a
        blocked start is being retried (:meth:`_wait_for_start`), else the run's (outcome, reason)."""
        if isinstance(planner, UncertaintyAware) and std is not None:
            planner.set_uncertainty(*std)
        t0 = time.perf_counter()
        try:
            path: PlanPath = planner.plan(grid, start, goal)
        except PlanningError as exc:
            self.plan_time += time.perf_counter() - t0
            if self._wait_for_start(exc, first):
                return WAITING
            what = (
                "start"
                if isinstance(exc, StartBlocked)
                else "goal"
                if isinstance(exc, GoalBlocked)
                else "search"
            )
            self._emit(
                Event(
                    self.t,
                    "no_path",
                    f"planning failed ({what}): {exc}",
                    "error",
                    {"error": type(exc).__name__, "expansions": exc.expansions},
                )
            )
            waited = self._gave_up_after
            after = f" (still blocked after {waited:.2f} s of waiting)" if waited is not None else ""
            return exc.outcome, f"{type(exc).__name__}: {exc}{after}"
        self.plan_time += time.perf_counter() - t0
        if self._retry is not None:
            waited = self.t - self._retry.since
            self._emit(
                Event(
                    self.t,
                    "plan_retry_done",
                    f"the start is free after {waited:.2f} s and {self._retry.attempts} attempts",
                    "info",
                    {"waited": waited, "attempts": self._retry.attempts},
                )
            )
            self._retry = None
        self.planned_length += path.length if first else 0.0
        self._emit(
            Event(
                self.t,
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
        )
        fallback = path.info.get("fallback")
        if fallback:
            self._emit(
                Event(
                    self.t,
                    "plan_margin_fallback",
                    "no path at the localizer's margin; planned at the configured one",
                    "warning",
                    {"reason": str(fallback)},
                )
            )
        if self.rec is not None:
            self.rec.plan(self.t, path)
        controller.follow(path, grid)
        return None

    def _wait_for_start(self, exc: PlanningError, first: bool) -> bool:
        """Whether to hold still and plan again later instead of ending the run on ``exc``: only for a
        blocked start, within planner_patience seconds of the first blocked attempt. A robot cannot stand
        inside an obstacle, so a start inside the planner's margin is most often the estimate's error,
        and a later estimate (more scans, the next sample of a noisy one) may be outside it; a blocked goal
        or a failed search does not change by waiting. move_base's planner_patience, for the start only."""
        patience = self.scene.body.planner_patience
        if not isinstance(exc, StartBlocked) or patience <= 0:
            return False
        retry = self._retry
        if retry is None:
            retry = self._retry = _PlanRetry(first=first, since=self.t, deadline=self.t + patience)
            self._emit(
                Event(
                    self.t,
                    "plan_retry",
                    f"the start is blocked ({exc}); holding still and planning again for up to {patience:g} s",
                    "warning",
                    {"patience": patience},
                )
            )
        retry.attempts += 1
        if self.t >= retry.deadline - 1e-9:
            self._retry = None
            self._gave_up_after = self.t - retry.since
            return False
        retry.next_try = self.t + PLAN_RETRY_PERIOD
        return True

    def _replan(
        self, planner: Any, controller: Any, refiner: Any, localizer: Any, goal: Pose2, reason: str
    ) -> tuple[str, str] | None:
        self.replans += 1
        if self.replans > MAX_REPLANS:
            return "stuck", f"more than {MAX_REPLANS} replans"
        est = localizer.estimate()
        scan = self.last_scan if self.last_scan is not None else self.lidar.scan(self.t)
        done = self.map.update(scan, self._registered(scan, est), est.position_std)
        self.refined = refiner.refine(self.map.grid)
        self._emit(
            Event(
                self.t,
                "map_updated",
                f"{done.points} new lidar points added to the map, {done.cleared} cells seen through "
                f"cleared ({reason})",
                "info",
                {"points": done.points, "cleared": done.cleared},
            )
        )
        if self.rec is not None:
            self.rec.grid("/map/updated", self.t, self.refined)
        if isinstance(localizer, MapAware):
            localizer.update_map(self.refined)
        result = self._plan(
            planner,
            controller,
            self.refined,
            self._plan_start(controller, est),
            goal,
            first=False,
            std=(est.position_std, est.heading_std),
        )
        if not self.scene.body.clear_map_on_no_path:
            return result
        for within in CLEAR_KEEP_DISTANCES:  # the newest scan's near points kept, then none
            if result is None or result is WAITING or not self.map.added.any():
                break
            result = self._clear_and_plan(planner, controller, refiner, localizer, goal, scan, within)
        return result

    def _clear_and_plan(
        self,
        planner: Any,
        controller: Any,
        refiner: Any,
        localizer: Any,
        goal: Pose2,
        scan: Scan,
        within: float,
    ) -> tuple[str, str] | None:
        """``clear_map_on_no_path``, Nav2's clear-costmap recovery after a replan found no path: the map
        back to the prior plus the newest scan's points within ``within`` m (placed from the registered
        pose), refined, planned once more: None on a plan, else what :meth:`_plan` returns."""
        est = localizer.estimate()
        done = self.map.clear(scan, self._registered(scan, est), est.position_std, within)
        self.refined = refiner.refine(self.map.grid)
        self._emit(
            Event(
                self.t,
                "map_cleared",
                f"no path: the map updates cleared, {done.cleared} cells back to the prior, "
                f"{done.points} points of the newest scan added",
                "warning",
                {"points": done.points, "cleared": done.cleared},
            )
        )
        if self.rec is not None:
            self.rec.grid("/map/updated", self.t, self.refined)
        if isinstance(localizer, MapAware):
            localizer.update_map(self.refined)
        return self._plan(
            planner,
            controller,
            self.refined,
            self._plan_start(controller, est),
            goal,
            first=False,
            std=(est.position_std, est.heading_std),
        )

    def _plan_start(self, controller: Any, est: Estimate) -> Pose2:
        """Where a replan starts: a PlanStartSource controller's pose when it has one, else the estimate."""
        pose = controller.planning_pose() if isinstance(controller, PlanStartSource) else None
        return pose if pose is not None else est.pose

    def _registered(self, scan: Scan, est: Estimate) -> Pose2:
        """The pose a map update adds the scan from: the estimate, or with ``register_map_updates`` the pose
        near it at which the scan fits the prior map's obstacles (localization/scan_match.py), so known
        walls seen through a poor estimate do not come back as phantom walls beside themselves. The
        controller and the planner still use the estimate."""
        if not self.scene.body.register_map_updates:
            return est.pose
        match = register_scan(
            self.map.prior, scan.points_in_base(), est.pose, est.position_std, est.heading_std
        )
        if match.accepted:
            dx, dy, dth = match.shift
            self._emit(
                Event(
                    self.t,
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

    # --- faults and events ----------------------------------------------------------------------------
    def _spawn(self, spec: EventSpec, t: float) -> int:
        keep = [keep_clear_circle(self.robot.true_pose(), self.geometry.circumradius)]
        if spec.type == "moving_obstacle":
            return self.world.spawn_moving_box(spec.rect, spec.velocity, keep_clear=keep)
        return self.world.spawn_box(spec.rect, keep_clear=keep)

    def _start_fault(self, spec: EventSpec, t: float) -> None:
        kind = spec.type
        if kind == "lidar_blackout":
            self.lidar.set_fault(blackout=True)
        elif kind == "beam_dropout":
            self.lidar.set_fault(dropout=spec.value)
        elif kind == "spurious_returns":
            self.lidar.set_fault(spurious=spec.value)
        elif kind == "wheel_slip":
            if self._wheel_friction is None:
                self._wheel_friction = self.robot.wheel_friction()
            self.robot.set_wheel_friction(spec.value)
        elif kind == "odometry_bias":
            self.faults.odometry_bias = spec.value
        elif kind == "kidnap":
            assert spec.pose is not None
            self.robot.teleport(Pose2(*spec.pose))
        elif kind == "push":
            self.faults.push_force = (spec.value, 0.0) if spec.velocity is None else tuple(spec.velocity)  # type: ignore[assignment]

    def _end_fault(self, spec: EventSpec, t: float) -> None:
        kind = spec.type
        if kind == "lidar_blackout":
            self.lidar.set_fault(blackout=False)
        elif kind == "beam_dropout":
            self.lidar.set_fault(dropout=self.lidar_params.dropout)
        elif kind == "spurious_returns":
            self.lidar.set_fault(spurious=0.0)
        elif kind == "wheel_slip" and self._wheel_friction is not None:
            self.robot.set_wheel_friction(self._wheel_friction)
        elif kind == "odometry_bias":
            self.faults.odometry_bias = 0.0
        elif kind == "push":
            self.faults.push_force = None

    # --- metrics --------------------------------------------------------------------------------------
    def _metrics(self, wall0: float | None) -> RunMetrics:
        xy = np.asarray(getattr(self, "true_xy", []), dtype=float).reshape(-1, 2)
        length = float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1))) if len(xy) > 1 else 0.0
        err = np.asarray(getattr(self, "errors", []), dtype=float)
        herr = np.asarray(getattr(self, "heading_errors", []), dtype=float)
        sim_time = getattr(self, "t", 0.0)
        wall = time.perf_counter() - wall0 if wall0 is not None else 0.0
        return RunMetrics(
            sim_time=sim_time,
            wall_time=wall,
            real_time_factor=sim_time / wall if wall > 0 else 0.0,
            path_length=length,
            planned_length=getattr(self, "planned_length", 0.0),
            min_clearance=getattr(self, "min_clearance", math.inf),
            contacts=getattr(self, "contact_steps", 0),
            loc_error_mean=float(err.mean()) if err.size else 0.0,
            loc_error_rms=float(np.sqrt(np.mean(err**2))) if err.size else 0.0,
            loc_error_max=float(err.max()) if err.size else 0.0,
            heading_error_max=float(herr.max()) if herr.size else 0.0,
            commands_issued=getattr(self, "issued", 0),
            replans=getattr(self, "replans", 0),
            stops=getattr(self, "stops", 0),
            plan_time=getattr(self, "plan_time", 0.0),
            goal_distance=self._goal_distance(),
        )

    def _goal_distance(self) -> float:
        robot = getattr(self, "robot", None)
        return robot.true_pose().distance_to(self.scene.goal) if robot is not None else math.nan


def _jsonable(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def _pybullet_version() -> str:
    try:
        from importlib.metadata import version

        return version("pybullet")
    except Exception:
        return "unknown"
