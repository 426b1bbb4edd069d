"""The dynamic window controller on a kinematic unicycle (no physics): its window, its refusals, its speed,
its stop at the goal, and a box on the path gone around through the Navigator (no pybullet)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gridnav_bullet import registry
from gridnav_bullet.control.common import integrate_unicycle
from gridnav_bullet.control.dwa import DWA, make_dwa
from gridnav_bullet.control.dwa_field import LocalField, Poses, footprint_clearance, least_clearance
from gridnav_bullet.control.dwa_rollout import dynamic_window
from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid, rasterize_rects
from gridnav_bullet.interfaces import (
    GOAL_TOLERANCE,
    ComponentContext,
    Controller,
    Estimate,
    Odometry,
    OdometryAware,
    Path,
    PathNode,
    RobotGeometry,
    Scan,
)
from gridnav_bullet.localization.raycast import synthesize_scan
from gridnav_bullet.scene import STACKS, component_rng, load_scene
from gridnav_bullet.stack.navigator import Decision, Navigator, NavigatorParams
from gridnav_bullet.stack.recovery_list import parse_list

DT = 0.05  # s, the 20 Hz control period
GRID = OccupancyGrid(np.zeros((120, 200)), 0.05, (-2.0, -3.0))  # all free, 10 m x 6 m
HALF = (0.25, 0.25)


def _ctx(**robot: float) -> ComponentContext:
    return ComponentContext(rng=np.random.default_rng(0), robot=RobotGeometry(**robot))


def _path(points: list[tuple[float, float]]) -> Path:
    xy = np.array(points, dtype=float)
    return Path(
        tuple(PathNode(x, y, 0.0) for x, y in points), float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))
    )


def _scan(points: np.ndarray, pose: Pose2, stamp: float = 0.0) -> Scan:
    """A scan whose returns are the map-frame ``points`` seen from ``pose``."""
    d = points - [pose.x, pose.y]
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    base = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=-1)
    base = base[np.argsort(np.arctan2(base[:, 1], base[:, 0]))]
    return Scan(stamp, np.arctan2(base[:, 1], base[:, 0]), np.hypot(base[:, 0], base[:, 1]), 0.05, 8.0)


def _box_points(x0: float, y0: float, x1: float, y1: float, step: float = 0.02) -> np.ndarray:
    """Points every ``step`` m along the boundary of the box [x0, x1] x [y0, y1]."""
    xs, ys = np.arange(x0, x1 + 1e-9, step), np.arange(y0, y1 + 1e-9, step)
    return np.concatenate(
        [np.stack([xs, np.full_like(xs, y0)], -1), np.stack([xs, np.full_like(xs, y1)], -1)]
        + [np.stack([np.full_like(ys, x0), ys], -1), np.stack([np.full_like(ys, x1), ys], -1)]
    )


def _body_distance(poses: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(...,) the exact distance (m) from the body rectangle at poses (..., 3) to the nearest of the points
    (K, 2), brute force (0 for a point inside)."""
    c, s = np.cos(poses[..., 2:3]), np.sin(poses[..., 2:3])
    dx, dy = points[:, 0] - poses[..., 0:1], points[:, 1] - poses[..., 1:2]
    u, w = np.abs(c * dx + s * dy) - HALF[0], np.abs(-s * dx + c * dy) - HALF[1]
    return np.min(np.hypot(np.maximum(u, 0.0), np.maximum(w, 0.0)), axis=-1)


def _drive(ctrl: DWA, pose: Pose2, steps: int, scan_points: np.ndarray | None = None):
    """Run the controller on the exact unicycle (scans every 2nd step when given points); returns the
    poses, outputs and the final pose."""
    poses, outs = [pose], []
    for k in range(steps):
        scan = _scan(scan_points, pose, k * DT) if scan_points is not None and k % 2 == 0 else None
        out = ctrl.step(Estimate(k * DT, pose), scan, k * DT)
        outs.append(out)
        if out.status != "active":
            break
        pose = integrate_unicycle(pose, out.command.v, out.command.omega, DT)
        poses.append(pose)
    return poses, outs, pose


# --- registration and parameters ----------------------------------------------------------------------------


def test_it_is_a_registered_odometry_aware_controller_and_the_dwa_stack_uses_it() -> None:
    ctrl = registry.create("controller", {"type": "dwa"}, _ctx())
    assert isinstance(ctrl, DWA) and isinstance(ctrl, Controller) and isinstance(ctrl, OdometryAware)
    assert "dwa" in registry.builtin_names("controller")
    body = load_scene("scene1", {"stack": "dwa"}).body
    assert body.controller["type"] == "dwa" and body.planner["type"] == "grid_astar"
    assert {k: STACKS["dwa"][k] for k in ("localizer", "refiner", "planner")} == {
        k: STACKS["baseline"][k] for k in ("localizer", "refiner", "planner")
    }


@pytest.mark.parametrize(
    "params",
    [
        {"sim_time": 0.0},
        {"vx_samples": 0},
        {"inflation_radius": 0.01},
        {"min_vel_x": -0.1},
        {"lookahed": 1.0},
    ],
)
def test_bad_parameters_name_the_field(params: dict) -> None:
    with pytest.raises(BadInput) as info:
        make_dwa(params, _ctx())
    assert next(iter(params)) in str(info.value)


# --- the window -----------------------------------------------------------------------------------------------


def test_the_window_is_what_the_drive_reaches_in_one_control_period() -> None:
    w = dynamic_window(0.3, 0.2, v_limits=(0.0, 0.5), w_max=1.5, acc_v=1.0, acc_w=3.0, period=0.05)
    assert (w.v_lo, w.v_hi, w.w_lo, w.w_hi) == pytest.approx((0.25, 0.35, 0.05, 0.35))
    top = dynamic_window(0.49, -1.45, v_limits=(0.0, 0.5), w_max=1.5, acc_v=1.0, acc_w=3.0, period=0.05)
    assert (top.v_lo, top.v_hi, top.w_lo, top.w_hi) == pytest.approx((0.44, 0.5, -1.5, -1.3))
    over = dynamic_window(0.8, 0.0, v_limits=(0.0, 0.5), w_max=1.5, acc_v=1.0, acc_w=3.0, period=0.05)
    assert over.v_lo == over.v_hi == 0.5  # a velocity beyond the limits: the nearest reachable limit


def test_the_samples_come_from_the_drives_limits_and_the_odometry() -> None:
    ctrl = make_dwa({}, _ctx(max_accel=0.5, max_alpha=2.0))
    ctrl.follow(_path([(0.0, 0.0), (5.0, 0.0)]), GRID)
    ctrl.observe_odometry(Odometry(0.0, Pose2(0.0, 0.0), 0.3, 0.4))
    ev = ctrl.evaluate(Pose2(0.0, 0.0, 0.0))
    assert ev.v.min() == pytest.approx(0.275) and ev.v.max() == pytest.approx(0.325)  # 0.5 m/s^2 x 0.05 s
    assert ev.omega.min() == pytest.approx(0.3) and ev.omega.max() == pytest.approx(0.5)  # 2 rad/s^2 x 0.05 s
    assert len(ev.v) == 20 * 40
    own = make_dwa({"acc_lim_x": 2.0, "acc_lim_theta": 1.0}, _ctx(max_accel=0.5, max_alpha=2.0))
    own.follow(_path([(0.0, 0.0), (5.0, 0.0)]), GRID)
    ev = own.evaluate(Pose2(0.0, 0.0, 0.0), (0.3, 0.4))
    assert (ev.v.min(), ev.v.max(), ev.omega.min(), ev.omega.max()) == pytest.approx((0.2, 0.4, 0.35, 0.45))


def test_consecutive_commands_never_change_faster_than_the_drive_can_follow() -> None:
    ctrl = make_dwa({}, _ctx())
    ctrl.follow(_path([(0.0, 0.0), (1.5, 0.0), (1.5, 1.5), (0.0, 1.5)]), GRID)
    _, outs, _ = _drive(ctrl, Pose2(0.0, 0.0, 0.0), 800)
    assert outs[-1].status == "done"
    v = np.array([0.0] + [o.command.v for o in outs[:-1]])  # the stop at "done" is the runner's to ramp
    w = np.array([0.0] + [o.command.omega for o in outs[:-1]])
    assert np.max(np.abs(np.diff(v))) <= 1.0 * DT + 1e-9  # RobotGeometry's max_accel, m/s^2
    assert np.max(np.abs(np.diff(w))) <= 3.0 * DT + 1e-9  # max_alpha, rad/s^2
    assert np.max(np.abs(w)) > 0.5  # it did turn


# --- refusals -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("source", ["scan", "map"])
def test_a_trajectory_through_an_obstacle_is_never_chosen(source: str) -> None:
    """A box 0.6 m ahead of a robot driving at 0.2 m/s: every sample whose simulated body (brute force)
    enters the box, or comes within the margin of it (to within a centimetre, the field's error), is
    refused, the fastest straight one among them, and the chosen one keeps the margin. The box is the
    scan's or the map's."""
    box = (0.6, -0.3, 0.9, 0.3)
    pose = Pose2(0.0, 0.0, 0.0)
    ctrl = make_dwa({}, _ctx())
    if source == "scan":
        ctrl.follow(_path([(0.0, 0.0), (3.0, 0.0)]), GRID)
        points = _box_points(*box)
        ctrl.step(Estimate(0.0, pose), _scan(points, pose), 0.0)
    else:
        grid = rasterize_rects([box], 0.05, (-2.0, -3.0, 8.0, 3.0))
        ctrl.follow(_path([(0.0, 0.0), (3.0, 0.0)]), grid)
        rows, cols = np.nonzero(grid.occupied())
        points = np.stack([grid.origin[0] + (cols + 0.5) * 0.05, grid.origin[1] + (rows + 0.5) * 0.05], -1)
    ev = ctrl.evaluate(pose, (0.2, 0.0))
    exact = np.min(_body_distance(ev.paths.poses(), points), axis=1)
    margin = ctrl.params.margin
    assert np.all(~ev.admissible[exact <= 0.0]) and np.any(exact <= 0.0)  # through the box: refused
    assert np.all(~ev.admissible[exact < margin - 0.01])  # into the margin: refused (to a cell's error)
    straight = int(np.argmin(np.abs(ev.v - 0.25) + np.abs(ev.omega)))
    assert ev.omega[straight] == 0.0 and not ev.admissible[straight]
    assert ev.best is not None and exact[ev.best] >= margin - 0.01
    assert 0 < ev.admissible.sum() < len(ev.v)


def test_the_body_clearance_is_exact_to_a_cell_and_never_below_the_truth() -> None:
    rng = np.random.default_rng(4)
    points = rng.uniform(-1.5, 1.5, size=(60, 2))
    field = LocalField(GRID, points, (0.0, 0.0), 2.5, 0.05)
    poses = np.column_stack([rng.uniform(-1.0, 1.0, (2000, 2)), rng.uniform(-math.pi, math.pi, 2000)])
    est = footprint_clearance(field, Poses.of(poses), HALF, cap=0.5)
    exact = _body_distance(poses, points)
    outside = exact > 0.0
    assert np.all(est[outside] >= exact[outside] - 1e-9)
    near = outside & (exact < 0.4)
    assert near.sum() > 150 and np.max(est[near] - exact[near]) <= 0.01
    assert (~outside).sum() > 100 and np.all(est[~outside] <= 0.0)  # a point on or in the body
    # along trajectories (rows of poses), the pruned least is the least of the poses' values below the cap
    rows = poses.reshape(100, 20, 3)
    least = least_clearance(field, Poses.of(rows), HALF, cap=0.5)
    each = np.min(est.reshape(100, 20), axis=1)
    assert np.allclose(np.minimum(least, 0.5), np.minimum(each, 0.5))


def test_with_nothing_admissible_it_stops_and_rotates_then_asks_for_a_replan() -> None:
    """A ring of points 0.42 m from the centre (7 cm beyond the corners) of a robot at 0.3 m/s (a drive that does not slow down):
    every trajectory of the window enters the margin; the robot brakes as hard as the window allows,
    turns toward the path, and after blocked_replan_after seconds asks for a replan; max_replans bounds
    that."""
    ctrl = make_dwa({"blocked_replan_after": 0.5, "max_replans": 1, "blocked_path_distance": 0.0}, _ctx())
    ctrl.follow(_path([(0.0, 0.0), (0.0, 3.0)]), GRID)  # the path goes left of the robot's heading
    ring = 0.42 * np.stack(
        [np.cos(np.linspace(0, 2 * math.pi, 90)), np.sin(np.linspace(0, 2 * math.pi, 90))], -1
    )
    pose = Pose2(0.0, 0.0, 0.0)
    ctrl.observe_odometry(Odometry(0.0, pose, 0.3, 0.0))
    first = ctrl.step(Estimate(0.0, pose), _scan(ring, pose), 0.0)
    assert first.status == "active" and [e.kind for e in first.events] == ["dwa_blocked"]
    assert first.command.v == pytest.approx(0.25) and first.command.omega == pytest.approx(0.15)
    statuses = []
    for k in range(1, 40):
        ctrl.observe_odometry(Odometry(k * DT, pose, 0.3, 0.0))
        out = ctrl.step(Estimate(k * DT, pose), _scan(ring, pose, k * DT), k * DT)
        statuses.append(out.status)
        if out.status == "stuck":
            break
        if out.status == "replan":
            ctrl.follow(_path([(0.0, 0.0), (0.0, 3.0)]), GRID)
    assert statuses.count("replan") == 1 and statuses[-1] == "stuck"
    assert statuses.index("replan") == pytest.approx(0.5 / DT, abs=1)


def test_a_robot_that_makes_no_progress_asks_for_a_replan() -> None:
    ctrl = make_dwa({"patience": 2.0}, _ctx())
    ctrl.follow(_path([(0.0, 0.0), (3.0, 0.0)]), GRID)
    held = Pose2(0.0, 0.0, 0.0)  # the estimate never moves (a robot held by something the map lacks)
    outs = [ctrl.step(Estimate(k * DT, held), None, k * DT) for k in range(int(2.0 / DT) + 1)]
    assert [o.status for o in outs[:-1]] == ["active"] * (len(outs) - 1)
    assert outs[-1].status == "replan" and "no progress" in outs[-1].reason


# --- driving --------------------------------------------------------------------------------------------------


def test_on_a_clear_straight_path_it_drives_at_the_top_speed_of_the_window() -> None:
    ctrl = make_dwa({}, _ctx())
    ctrl.follow(_path([(0.0, 0.0), (6.0, 0.0)]), GRID)
    for v0, expected in ((0.0, 0.05), (0.3, 0.35), (0.47, 0.5), (0.5, 0.5)):
        ctrl.observe_odometry(Odometry(0.0, Pose2(0.0, 0.0), v0, 0.0))
        out = ctrl.step(Estimate(0.0, Pose2(0.5, 0.0, 0.0)), None, 0.0)
        assert (out.command.v, out.command.omega) == pytest.approx((expected, 0.0)), v0
    fresh = make_dwa({}, _ctx())
    fresh.follow(_path([(0.0, 0.0), (6.0, 0.0)]), GRID)
    _, outs, _ = _drive(fresh, Pose2(0.0, 0.0, 0.0), 40)
    v = [o.command.v for o in outs]
    assert v[:10] == pytest.approx([0.05 * (k + 1) for k in range(10)])  # a * dt per step up to the top
    assert v[10:] == pytest.approx([0.5] * 30) and all(o.command.omega == 0.0 for o in outs)


@pytest.mark.parametrize("tolerance", [GOAL_TOLERANCE, 1.0])
def test_it_stops_at_the_goal_within_the_goal_radius(tolerance: float) -> None:
    ctx = ComponentContext(rng=np.random.default_rng(0), goal_tolerance=tolerance)
    ctrl = make_dwa({}, ctx)
    ctrl.follow(_path([(0.0, 0.0), (3.0, 0.0)]), GRID)
    poses, outs, end = _drive(ctrl, Pose2(0.0, 0.0, 0.0), 400)
    assert outs[-1].status == "done" and outs[-1].command.v == 0.0
    d = math.hypot(3.0 - end.x, end.y)
    assert d <= ctrl.goal_radius
    assert max(p.x for p in poses) <= 3.0 + 1e-9  # no overshoot
    if tolerance == GOAL_TOLERANCE:
        assert ctrl.goal_radius == pytest.approx(0.15) and outs[-2].command.v < 0.2  # slowed on the way in
    else:
        assert d > 0.5  # the scene's coarse tolerance widened the radius
    assert ctrl.step(Estimate(99.0, end), None, 99.0).status == "done"


def test_it_goes_around_a_box_on_the_path_that_only_the_scan_shows() -> None:
    """The dwa stack through the Navigator on a unicycle with a ray-cast lidar (no pybullet): a 0.4 m box
    stands on the straight route in the world but not in the map. The controller sees it on the path and
    asks for a replan; the new route goes around it; the robot arrives without touching it."""
    room = [(0.0, 0.0, 6.0, 0.1), (0.0, 3.9, 6.0, 4.0), (0.0, 0.0, 0.1, 4.0), (5.9, 0.0, 6.0, 4.0)]
    box = (2.8, 1.8, 3.2, 2.2)
    prior = rasterize_rects(room, 0.05, (0.0, 0.0, 6.0, 4.0))
    world = rasterize_rects([*room, box], 0.05, (0.0, 0.0, 6.0, 4.0))
    geometry = RobotGeometry()
    section = {**STACKS["dwa"], "localizer": {"type": "truth"}}
    comps = {
        kind: registry.create(
            kind, section[kind], ComponentContext(rng=component_rng(0, kind), robot=geometry)
        )
        for kind in ("localizer", "planner", "controller", "refiner")
    }
    start, goal = Pose2(1.0, 2.0, 0.0), Pose2(5.0, 2.0, 0.0)
    nav = Navigator(
        *(comps[k] for k in ("localizer", "planner", "controller", "refiner")),
        geometry=geometry,
        goal=goal,
        goal_tolerance=0.3,
        safety=None,
        braking=1.0,
        control_period=DT,
        scan_period=2 * DT,
        params=NavigatorParams(parse_list(STACKS["dwa"]["recovery"]), register_map_updates=False),
    )
    beams = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    truth, odom = start, Pose2(0.0, 0.0, 0.0)
    nav.reset(truth, prior)
    v = w = 0.0
    kinds: list[str] = []
    closest = math.inf
    box_points = _box_points(*box)
    for k in range(1200):
        t = k * DT
        scan = synthesize_scan(world, truth, beams, range_max=8.0, stamp=t) if k % 2 == 0 else None
        step = nav.step(Odometry(t, odom, v, w), scan, t, truth=truth)
        kinds += [e.kind for e in step.events]
        if step.command is not None:
            v, w = step.command.v, step.command.omega
        if step.decision is not None:
            break
        truth, odom = integrate_unicycle(truth, v, w, DT), integrate_unicycle(odom, v, w, DT)
        closest = min(closest, float(_body_distance(np.array([truth.as_array()]), box_points)[0]))
        if step.state == "stopping":
            kinds += [e.kind for e in nav.replan().events]
    assert step.decision == Decision("arrived")
    assert truth.distance_to(goal) <= 0.3
    assert "obstacle_stop" in kinds and "replan" in kinds
    assert closest > 0.0
