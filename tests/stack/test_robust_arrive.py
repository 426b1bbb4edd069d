"""The robust stack's recoveries under a considerable localization error (docs/control.md, "Arriving under a
considerable error"): a lost localizer no longer freezes the robust controller, a start the estimate puts
inside a wall's margin is moved out of it, and a replan that finds no path clears what the map updates
added and plans once more. Only the robust stack lists them (the paper and baseline stacks are unchanged)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.map_room import BOUNDS, INRADIUS, POSE, PRIOR, RES, WALLS, scan
from helpers.planning import ROBOT, assert_valid, make_planner, rooms_map
from helpers.safety import monitor, ring_scan, run_monitor, with_wall
from helpers.unicycle import DT, SMALL_GRID, context, drive, node_path

from gridnav_bullet.control.robust_tunnel import make_robust_tunnel
from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import rasterize_rects
from gridnav_bullet.interfaces import Command, Estimate, NoPathFound, StartBlocked
from gridnav_bullet.planning.fields import ClearanceLookup
from gridnav_bullet.planning.lattice import snap_start
from gridnav_bullet.scene import STACKS
from gridnav_bullet.stack.map_update import WorkingMap
from gridnav_bullet.stack.recovery import Attempt, LostDriveParams, StartSnap, StartSnapParams
from gridnav_bullet.stack.safety import SafetyMonitor, SafetyParams

COV = np.diag([0.01, 0.01, 0.001])  # the localized estimate's covariance (0.1 m, 0.03 rad)


# --- a lost localizer ------------------------------------------------------------------------------------
def _drive_lost(lost_drive: float, lost_from: float, steps: int = 400):
    """The exact unicycle from the origin toward (4, 0); odometry = truth; the estimate is the truth and
    reports itself lost (with a huge covariance, 2 m off) from ``lost_from`` s on."""
    ctrl = make_robust_tunnel({"lost_drive": lost_drive}, context())
    ctrl.follow(node_path([(0.0, 0.0), (4.0, 0.0)]), SMALL_GRID)

    def estimate_at(t: float, pose: Pose2) -> Estimate:
        if t >= lost_from:
            return Estimate(t, Pose2(pose.x, pose.y + 2.0, 1.0), np.eye(3) * 4.0, True)
        return Estimate(t, pose, COV)

    return drive(ctrl, steps, estimate_at=estimate_at, odometry=True)


def test_a_lost_localizer_no_longer_freezes_the_robust_controller() -> None:
    """Lost from 1 s on (0.5 m into a 4 m segment): with lost_drive the controller drives on along the
    odometry to the node; without it (the paper's behaviour, today's default) it stops and gives up."""
    poses, outs = _drive_lost(5.0, 1.0)
    assert outs[-1].status == "done"
    assert abs(poses[-1].x - 4.0) <= 0.25 and max(abs(p.y) for p in poses) < 1e-9
    assert all("localizer_lost" not in [e.kind for e in o.events] for o in outs)

    poses0, outs0 = _drive_lost(0.0, 1.0)
    assert outs0[-1].status == "stuck" and "localizer lost" in outs0[-1].reason
    assert poses0[-1].x < 1.0


def test_a_filter_lost_from_its_first_scan_drives_on_from_the_pose_it_was_reset_to() -> None:
    """A filter on an outdated map may call itself lost from its first scan on while its pose is right
    (it was reset where the robot stands): with lost_drive the controller takes its correction from that
    first estimate and drives on; without lost_drive it stops and gives up after max_lost_time."""

    def lost_at_truth(t: float, pose: Pose2) -> Estimate:
        return Estimate(t, pose, COV, True)

    for lost_drive, status in ((5.0, "done"), (0.0, "stuck")):
        ctrl = make_robust_tunnel({"lost_drive": lost_drive}, context())
        ctrl.follow(node_path([(0.0, 0.0), (4.0, 0.0)]), SMALL_GRID)
        poses, outs = drive(ctrl, 400, estimate_at=lost_at_truth, odometry=True)
        assert outs[-1].status == status
        if status == "done":
            assert abs(poses[-1].x - 4.0) <= 0.25 and max(abs(p.y) for p in poses) < 1e-9
        else:
            assert "localizer lost" in outs[-1].reason and max(p.x for p in poses) < 1e-9


def test_lost_drive_is_bounded_by_the_odometry_distance() -> None:
    """lost_drive 1 m: lost at x = 0.5 m, the robot stops about 1 m farther on and waits, as the paper's."""
    poses, outs = _drive_lost(1.0, 1.0)
    assert outs[-1].status == "stuck"
    assert 1.4 <= max(p.x for p in poses) <= 1.7
    with pytest.raises(BadInput) as err:
        make_robust_tunnel({"lost_drive": -1.0}, context())
    assert err.value.field == "lost_drive"


def test_the_safety_monitor_stops_for_a_lost_estimate_only_when_asked() -> None:
    lost = Estimate(0.0, Pose2(1.0, 1.0, 0.0), lost=True)
    go = Command(0.3, 0.0)
    for stop_when_lost, overridden in ((True, True), (False, False)):
        monitor = SafetyMonitor(SafetyParams(), ROBOT, 1.0, DT, stop_when_lost=stop_when_lost)
        assert monitor.check(0.0, None, lost, go).overridden is overridden
    assert SafetyMonitor(SafetyParams(), ROBOT, 1.0, DT).stop_when_lost  # the default keeps the paper's stop


# --- a start inside a margin -----------------------------------------------------------------------------
def test_snap_start_finds_the_nearest_point_with_the_clearance() -> None:
    """A wall at x <= 1 m: from (1.1, 2) the nearest point with 0.3 m of clearance is about 0.2 m to the
    right; a radius below that finds none."""
    grid = rasterize_rects([(0.0, 0.0, 1.0, 4.0)], RES, BOUNDS)
    lookup = ClearanceLookup.of(grid)
    found = snap_start(lookup, np.array([1.1, 2.0]), 0.3, 0.5)
    assert found is not None and lookup(found[None])[0] >= 0.3
    assert 0.14 <= found[0] - 1.1 <= 0.3 and abs(found[1] - 2.0) < 1e-9
    assert snap_start(lookup, np.array([1.1, 2.0]), 0.3, 0.1) is None


def test_a_start_the_estimate_puts_inside_a_wall_margin_is_snapped_out_of_it() -> None:
    """A start 0.1 m from a wall (the robot cannot be there): StartBlocked; the start_snap recovery (2 x a
    0.25 m std) plans from the nearest point that is a valid start for the same planner."""
    grid, goal = rooms_map(1.6), Pose2(8.5, 8.3)
    start = Pose2(0.2, 1.5, 0.0)  # the outer wall's face is at x = 0.1
    planner = make_planner("lattice")
    planner.set_uncertainty(0.25, 0.05)
    with pytest.raises(StartBlocked) as blocked:
        planner.plan(grid, start, goal)
    snap = StartSnap(StartSnapParams(sigmas=2.0))
    path = snap.answer(Attempt(grid, start, goal, (0.25, 0.05), True, 0.0, planner), blocked.value, [])
    first = Pose2(path.nodes[0].x, path.nodes[0].y, 0.0)
    assert 0.0 < first.distance_to(start) <= 0.5 and "start_snapped" in path.info
    again = planner.plan(grid, first, goal)  # a valid start for the planner itself
    assert again.nodes[0].x == pytest.approx(first.x) and again.nodes[0].y == pytest.approx(first.y)
    assert math.hypot(path.nodes[-1].x - goal.x, path.nodes[-1].y - goal.y) <= path.info["goal_radius"] + 1e-9
    planner.set_uncertainty(0.01, 0.01)  # a std too small for the snap radius to reach out of the margin
    small = Attempt(grid, start, goal, (0.01, 0.01), True, 0.0, planner)
    assert snap.answer(small, blocked.value, []) is None


# --- a replan that finds no path --------------------------------------------------------------------------
def test_clearing_the_map_frees_what_updates_added_beyond_the_kept_distance() -> None:
    """Phantom cells an earlier update added across a doorway block every route; the clear-map recovery
    takes them back to the prior, keeps the newest scan's points within the distance, and a plan exists."""
    door = rasterize_rects([*WALLS, (3.0, 0.0, 3.1, 1.6), (3.0, 2.4, 3.1, 4.0)], RES, BOUNDS)
    phantom = rasterize_rects([*WALLS, (3.0, 0.0, 3.1, 4.0)], RES, BOUNDS)  # the doorway closed
    wm = WorkingMap(door, INRADIUS)
    wm.update(scan(phantom), POSE, position_std=0.0)
    planner = make_planner("lattice")
    goal = Pose2(5.0, 2.0)
    with pytest.raises(NoPathFound):
        planner.plan(wm.grid, POSE, goal)
    near = rasterize_rects(
        [*WALLS, (3.0, 0.0, 3.1, 1.6), (3.0, 2.4, 3.1, 4.0), (2.0, 2.6, 2.1, 2.8)], RES, BOUNDS
    )
    done = wm.clear(scan(near), POSE, 0.0, within=1.0)
    assert done.cleared > 0 and done.points > 0
    added = wm.grid.cell_to_world(np.argwhere(wm.added))
    assert np.hypot(added[:, 0] - POSE.x, added[:, 1] - POSE.y).max() <= 1.0 + RES
    assert_valid(wm.grid, planner.plan(wm.grid, POSE, goal), POSE, goal)
    assert PRIOR.shape == wm.grid.shape


def test_the_navigator_clears_the_map_and_plans_again_after_a_replan_without_path() -> None:
    """Scene 2 (a box appears: a replan that maps it), the truth as the localizer, the paper stack's
    components (any stack may list the recovery), a planner that fails the first replan: with clear_map the
    run plans once more on the cleared map and reaches the goal; without it the run ends no_path."""
    from gridnav_bullet.run.runner import run
    from gridnav_bullet.scene import load_scene

    class FailsFirstReplan:
        def __init__(self, inner) -> None:
            self.inner, self.calls = inner, 0

        def plan(self, grid, start, goal):
            self.calls += 1
            if self.calls == 2:
                raise NoPathFound("a route needs more clearance than the updated map offers")
            return self.inner.plan(grid, start, goal)

    outcomes = {}
    for clear in (False, True):
        scene = load_scene(
            "scene2", {"stack": "paper", "localizer.type": "truth", "recovery.clear_map": clear}
        )
        planner = FailsFirstReplan(scene.build("planner"))
        result = run(scene, seed=0, record=False, components={"planner": planner})
        outcomes[clear] = (result.outcome, planner.calls)
    assert outcomes[False] == ("no_path", 2)
    assert outcomes[True][0] == "reached" and outcomes[True][1] >= 3


def test_only_the_robust_stack_turns_the_recoveries_on() -> None:
    robust_only = {"start_snap", "clear_map", "escape_forward", "lost_drive", "relocalize"}
    for name in ("paper", "baseline"):
        assert not robust_only & set(STACKS[name]["recovery"]) and "safety" not in STACKS[name]
    robust = STACKS["robust"]
    assert robust_only <= set(robust["recovery"])
    assert robust["safety"] == {"careful_backup": True, "near_points": 2, "back_out_when_refused": True}
    assert LostDriveParams().distance > 0 and math.isfinite(LostDriveParams().distance)


# --- a stop the robot can neither back nor twist out of ----------------------------------------------------
def test_a_robot_with_a_wall_at_its_back_escapes_forward_when_asked() -> None:
    """A wall 0.32 m behind the centre (inside the twist disc and the strip behind), nothing ahead, a twist
    asked for: the monitor stops; after backup_after it moves forward out of it with escape_forward, and
    never moves with the backup alone."""

    wall_behind = lambda t: with_wall(ring_scan(t), -0.32)  # noqa: E731
    twist = Command(0.0, 0.5)
    for escape in (False, True):
        moves = (-1.0, 1.0) if escape else (-1.0,)  # the backup and escape_forward recoveries
        verdicts = run_monitor(monitor(moves), 0.0, 8.0, wall_behind, command=twist)
        moving = [(t, v.command.v) for t, v in verdicts if v.command.v != 0.0]
        if not escape:
            assert moving == [] and all(v.overridden for _, v in verdicts)
            continue
        assert moving[0][0] == pytest.approx(5.0) and all(v == pytest.approx(0.1) for _, v in moving)
        assert len(moving) == 50  # 0.25 m at 0.1 m/s
        (event,) = [e for _, v in verdicts for e in v.events if e.kind == "safety_backup"]
        assert "moving forward" in event.message


def test_a_careful_backup_keeps_the_flanks_clear() -> None:
    """A wall 0.32 m ahead (the twist disc and the strip ahead blocked) and a post's corner 1 cm beside the
    body's rear flank, two beams of it (one just behind the rear face): the monitor backs up past the
    corner (the strip behind sees one point, fewer than min_points); with careful_backup the flank band
    counts and one point refuses the move: the robot stays."""

    hl, hw = 0.25, 0.25  # the default body

    def post_beside(t: float):
        scan = with_wall(ring_scan(t), 0.32)
        ranges = scan.ranges.copy()
        for x, y in ((-0.24, hw + 0.012), (-0.257, hw + 0.008)):
            k = int(np.argmin(np.abs(scan.angles - math.atan2(y, x))))
            ranges[k] = math.hypot(x, y)
        return type(scan)(scan.stamp, scan.angles, ranges, scan.range_min, scan.range_max)

    pts = post_beside(0.0).points_in_base()
    corner = pts[(pts[:, 0] < 0.0) & (np.hypot(pts[:, 0], pts[:, 1]) < 0.5)]
    assert len(corner) == 2 and np.all(np.abs(corner[:, 1]) > hw) and np.all(np.abs(corner[:, 1]) < hw + 0.02)
    assert np.sum(corner[:, 0] < -hl) == 1  # one point in the strip behind, one beside the flank
    twist = Command(0.0, 0.5)
    for careful in (False, True):
        verdicts = run_monitor(
            monitor((-1.0, 1.0), careful_backup=careful), 0.0, 8.0, post_beside, command=twist
        )
        moving = [v.command.v for _, v in verdicts if v.command.v != 0.0]
        assert all(v.overridden for _, v in verdicts)
        if careful:
            assert moving == []
        else:
            assert moving and all(v == pytest.approx(-0.1) for v in moving)


def _corner(scan, x: float, bearing: float):
    """``scan`` with two neighbouring beams from ``bearing`` (rad) on returning on the line x = ``x`` (m, base
    link): the two points a small object's face square to the heading shows."""
    ranges = scan.ranges.copy()
    k = int(np.argmin(np.abs(scan.angles - bearing)))
    for j in (k, k + 1):
        ranges[j] = x / math.cos(scan.angles[j])
    return type(scan)(scan.stamp, scan.angles, ranges, scan.range_min, scan.range_max)


@pytest.mark.parametrize("ahead", [0.08, 0.2])
def test_two_points_close_to_the_body_are_an_obstacle(ahead: float) -> None:
    """Two beams on a table leg's corner ``ahead`` m beyond the front face, in front of the front-left
    corner, driving at 0.5 m/s (the stop zone reaches 0.25 m beyond the face): min_points = 3 drives on
    either way; near_points = 2 stops for the corner 8 cm ahead, not for the one 20 cm ahead."""

    x = 0.25 + ahead
    corner = lambda t: _corner(ring_scan(t), x, math.atan2(0.2, x))  # noqa: E731
    pts = corner(0.0).points_in_base()
    near = pts[np.hypot(pts[:, 0], pts[:, 1]) < 1.0]
    assert len(near) == 2 and np.all((near[:, 1] > 0.15) & (near[:, 1] < 0.3))
    plain = run_monitor(monitor(), 0.0, 0.5, corner)
    assert not any(v.overridden for _, v in plain)
    careful = run_monitor(monitor(near_points=2), 0.0, 0.5, corner)
    assert any(v.overridden for _, v in careful) == (ahead < 0.1)


def test_the_near_points_do_not_stop_a_twist() -> None:
    """A twist in place is judged on its disc (the corners' sweep) with min_points: two points of a post
    just inside the disc, by the front corner, do not stop it (they stopped the robust stack between two
    posts of fields 11 and 43 for good)."""

    corner = lambda t: _corner(ring_scan(t), 0.27, math.atan2(0.26, 0.27))  # noqa: E731
    twist = Command(0.0, 0.5)
    verdicts = run_monitor(monitor(near_points=2), 0.0, 0.5, corner, command=twist)
    assert not any(v.overridden for _, v in verdicts)
