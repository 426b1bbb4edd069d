"""The tunnel controller's state machine with scripted estimates and scans, and on a kinematic unicycle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.unicycle import DT, SMALL_GRID, context, drive, node_path, pose_noise

from gridnav_bullet import registry
from gridnav_bullet.control.common import integrate_unicycle, tunnel_margin
from gridnav_bullet.control.pure_pursuit import make_pure_pursuit
from gridnav_bullet.control.tunnel import TunnelController, make_tunnel
from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid
from gridnav_bullet.interfaces import ControlOutput, Estimate, Scan


def _ctrl(**params: object) -> TunnelController:
    return make_tunnel(params, context())


def _est(
    x: float, y: float, th: float, t: float = 0.0, heading_std: float = 0.0, lost: bool = False
) -> Estimate:
    cov = np.diag([0.0, 0.0, heading_std**2])
    return Estimate(t, Pose2(x, y, th), cov, lost)


def _scan(points: np.ndarray, stamp: float = 0.0) -> Scan:
    return Scan(
        stamp, np.arctan2(points[:, 1], points[:, 0]), np.hypot(points[:, 0], points[:, 1]), 0.05, 8.0
    )


def _kinds(out: ControlOutput) -> list[str]:
    return [e.kind for e in out.events]


# --- the state machine -------------------------------------------------------------------------------------


def test_twists_in_place_then_drives_straight() -> None:
    ctrl = _ctrl()
    ctrl.follow(node_path([(0.0, 0.0), (2.0, 0.0)]), SMALL_GRID)
    poses, outs = drive(ctrl, 200, Pose2(0.0, 0.0, math.pi / 2))
    first = outs[0]
    assert _kinds(first) == ["segment_start", "twist"]
    assert first.command.v == 0.0 and first.command.omega < 0.0  # node on the right: clockwise
    assert first.tunnel is not None and first.tunnel[-1] == pytest.approx([2.0, 0.0, 0.5])
    k_fwd = next(i for i, o in enumerate(outs) if "forward" in _kinds(o))
    assert all(o.command.v == 0.0 for o in outs[:k_fwd])  # a pure twist: no forward motion
    assert abs(poses[k_fwd].theta) < 0.1 + 1.0 * DT
    assert outs[k_fwd].command.omega == 0.0 and outs[k_fwd].command.v == pytest.approx(0.5)
    assert outs[-1].status == "done" and _kinds(outs[-1]) == ["node_reached", "done"]
    assert all(o.tunnel is None for o in outs[1:])


def test_twist_rate_is_two_level_and_held_between_decisions() -> None:
    ctrl = _ctrl(twist_rate=1.0, twist_rate_slow=0.25, slow_twist_angle=0.4)
    ctrl.follow(node_path([(0.0, 0.0), (0.0, 2.0)]), SMALL_GRID)
    _, outs = drive(ctrl, 100)
    k_fwd = next(i for i, o in enumerate(outs) if "forward" in _kinds(o))
    omegas = [o.command.omega for o in outs[:k_fwd]]
    assert set(omegas) == {1.0, 0.25}
    assert sum(o.issued for o in outs[:k_fwd]) == 2  # the twist, and the switch to the slow rate


def test_twist_reverses_slowly_on_overshoot() -> None:
    ctrl = _ctrl()
    ctrl.follow(node_path([(0.0, 0.0), (2.0, 0.0)]), SMALL_GRID)
    assert ctrl.step(_est(0.0, 0.0, 1.0), None, 0.0).command.omega == -1.0
    out = ctrl.step(_est(0.0, 0.0, -0.3), None, 0.05)  # overshot past the node's bearing
    assert out.command.omega == pytest.approx(0.3) and out.issued


def test_heading_tolerance_widens_with_the_heading_std() -> None:
    ctrl = _ctrl(heading_tolerance=0.1, heading_std_factor=2.0, heading_tolerance_max=0.35)
    short = node_path([(0.0, 0.0), (0.3, 0.0)])  # the aim bound asin(0.125 / 0.3) = 0.43 rad does not bind
    ctrl.follow(short, SMALL_GRID)
    assert "twist" in _kinds(ctrl.step(_est(0.0, 0.0, 0.2), None, 0.0))  # 0.2 rad off, std 0: twist
    ctrl.follow(short, SMALL_GRID)
    assert "forward" in _kinds(ctrl.step(_est(0.0, 0.0, 0.2, heading_std=0.15), None, 0.0))  # E = 0.3
    ctrl.follow(short, SMALL_GRID)
    assert "twist" in _kinds(ctrl.step(_est(0.0, 0.0, 0.4, heading_std=1.0), None, 0.0))  # capped at 0.35


def test_heading_tolerance_narrows_so_a_long_run_ends_in_the_reach_circle() -> None:
    ctrl = _ctrl(heading_tolerance=0.1, aim_fraction=0.5)
    ctrl.follow(
        node_path([(0.0, 0.0), (2.0, 0.0)]), SMALL_GRID
    )  # aim bound asin(0.5 * 0.25 / 2) = 0.0625 rad
    assert "twist" in _kinds(ctrl.step(_est(0.0, 0.0, 0.08), None, 0.0))
    assert "forward" in _kinds(ctrl.step(_est(0.0, 0.0, 0.06), None, 0.05))
    floor = _ctrl(heading_tolerance_min=0.05)
    floor.follow(node_path([(0.0, 0.0), (20.0, 0.0)]), SMALL_GRID)  # aim bound 0.006 rad, floored at 0.05
    assert "forward" in _kinds(floor.step(_est(0.0, 0.0, 0.045), None, 0.0))


def test_command_is_held_while_the_estimate_jitters_inside_the_tunnel() -> None:
    """A noisy straight run: the tunnel controller issues a handful of commands, pure pursuit hundreds."""
    pts = [(0.0, 0.0), (1.5, 0.0), (3.0, 0.0), (4.5, 0.0)]
    ctrl = _ctrl()
    ctrl.follow(node_path(pts), SMALL_GRID)
    poses, outs = drive(ctrl, 400, estimate_at=pose_noise(np.random.default_rng(7), 0.04, 0.03))
    assert outs[-1].status == "done"
    kinds = [k for o in outs for k in _kinds(o)]
    assert "left_tunnel" not in kinds
    issued = sum(o.issued for o in outs)
    assert issued <= 2 * (len(pts) - 1) + 1  # per segment at most a twist and a forward, then the stop
    assert max(abs(p.y) for p in poses) < 0.15  # held straight commands: no weaving
    pp = make_pure_pursuit({}, context())
    pp.follow(node_path(pts), SMALL_GRID)
    _, pp_outs = drive(pp, 400, estimate_at=pose_noise(np.random.default_rng(7), 0.04, 0.03))
    assert sum(o.issued for o in pp_outs) > 10 * issued


def test_leaving_the_tunnel_stops_twists_and_goes_on() -> None:
    ctrl = _ctrl()
    ctrl.follow(node_path([(0.0, 0.0), (2.0, 0.0)]), SMALL_GRID)
    assert "forward" in _kinds(ctrl.step(_est(0.0, 0.0, 0.0), None, 0.0))
    inside = ctrl.step(_est(1.0, 0.45, 0.0, 0.5), None, 0.5)  # 0.45 m off a line of circles of r = 0.5
    assert _kinds(inside) == [] and not inside.issued and inside.command.v == 0.5
    out = ctrl.step(_est(1.0, 0.6, 0.0, 0.55), None, 0.55)
    assert _kinds(out) == ["left_tunnel", "twist"]
    assert out.command.v == 0.0 and out.command.omega < 0.0 and out.issued
    assert out.tunnel is not None and tunnel_margin(out.tunnel, np.array([1.0, 0.6])) >= 0.0
    assert out.tunnel[-1, :2] == pytest.approx([2.0, 0.0])
    bearing = math.atan2(-0.6, 1.0)
    go = ctrl.step(_est(1.0, 0.6, bearing, 1.0), None, 1.0)
    assert _kinds(go) == ["forward"] and go.command.v == 0.5 and go.command.omega == 0.0


def test_tunnel_exits_are_bounded_per_segment() -> None:
    ctrl = _ctrl(max_tunnel_exits=2)
    ctrl.follow(node_path([(0.0, 0.0), (4.0, 0.0)]), SMALL_GRID)
    ctrl.step(_est(0.0, 0.0, 0.0), None, 0.0)
    statuses, y, t = [], 0.0, 0.0
    for _ in range(3):
        y += 0.7  # each exit re-anchors the tunnel, so step further out each time
        t += 0.1
        out = ctrl.step(_est(0.5, y, 0.0), None, t)
        statuses.append(out.status)
        if out.status == "active":
            ctrl.step(_est(0.5, y, math.atan2(-y, 3.5)), None, t + 0.05)  # face the node: forward again
    assert statuses == ["active", "active", "stuck"]
    assert "tunnel exit" in out.reason and _kinds(out) == ["stuck"] and out.command.v == 0.0
    assert ctrl.step(_est(0.5, y, 0.0), None, t + 1.0).status == "stuck"  # held until the next follow()


def test_node_reached_at_half_the_tunnel_radius() -> None:
    ctrl = _ctrl()
    ctrl.follow(
        node_path([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)], precision=0.6), SMALL_GRID
    )  # PR = 0.3, reach 0.15
    ctrl.step(_est(0.0, 0.0, 0.0), None, 0.0)
    near = ctrl.step(_est(2.0 - 0.16, 0.0, 0.0, 0.1), None, 0.1)
    assert _kinds(near) == [] and near.command.v == pytest.approx(0.5)
    out = ctrl.step(_est(2.0 - 0.149, 0.0, 0.0, 0.2), None, 0.2)
    assert _kinds(out) == ["node_reached", "segment_start", "twist"]
    assert out.command.v == 0.0 and out.command.omega > 0.0 and ctrl.segment_index == 2
    assert out.tunnel is not None and out.tunnel[0, 2] == pytest.approx(0.3)
    done = ctrl.step(_est(2.0, 2.0 - 0.1, math.pi / 2, 5.0), None, 5.0)
    assert done.status == "done" and _kinds(done) == ["node_reached", "done"] and done.command.v == 0.0


def test_nodes_already_within_reach_are_passed_in_one_step() -> None:
    ctrl = _ctrl()
    ctrl.follow(node_path([(0.0, 0.0), (0.1, 0.0), (2.0, 0.0)]), SMALL_GRID)
    out = ctrl.step(_est(0.0, 0.0, 0.0), None, 0.0)
    assert _kinds(out) == ["segment_start", "node_reached", "segment_start", "forward"]
    assert ctrl.segment_index == 2


def _ring(n: int, r: float) -> np.ndarray:
    a = np.linspace(-0.5, 0.5, n)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)


def test_obstacle_stop_on_more_than_ns_points_and_not_on_ns() -> None:
    ctrl = _ctrl(obstacle_points=4)
    ctrl.follow(node_path([(0.0, 0.0), (3.0, 0.0)], precision=0.8), SMALL_GRID)  # PR = 0.4
    ctrl.step(_est(0.0, 0.0, 0.0), None, 0.0)
    four = np.vstack([_ring(4, 0.39), _ring(10, 0.41)])  # 4 closer than PR, 10 just outside
    out = ctrl.step(_est(0.1, 0.0, 0.0, 0.1), _scan(four), 0.1)
    assert out.status == "active" and not out.issued
    out = ctrl.step(_est(0.2, 0.0, 0.0, 0.2), _scan(_ring(5, 0.39)), 0.2)
    assert out.status == "replan" and _kinds(out) == ["obstacle_stop"] and out.command.v == 0.0
    assert out.events[0].data["points"] == 5
    assert ctrl.step(_est(0.2, 0.0, 0.0, 0.25), None, 0.25).status == "replan"  # held until follow()


def test_obstacle_check_uses_the_current_nodes_precision() -> None:
    ctrl = _ctrl()
    ctrl.follow(node_path([(0.0, 0.0), (3.0, 0.0)], precision=0.5), SMALL_GRID)  # PR = 0.25
    ctrl.step(_est(0.0, 0.0, 0.0), None, 0.0)
    assert ctrl.step(_est(0.1, 0.0, 0.0), _scan(_ring(8, 0.3)), 0.1).status == "active"
    assert ctrl.step(_est(0.1, 0.0, 0.0), _scan(_ring(8, 0.2)), 0.2).status == "replan"


def test_forward_box_option_and_scan_window() -> None:
    box = _ctrl(forward_stop_distance=0.8, obstacle_points=4)
    box.follow(node_path([(0.0, 0.0), (3.0, 0.0)]), SMALL_GRID)
    box.step(_est(0.0, 0.0, 0.0), None, 0.0)
    wall = np.stack([np.full(6, 0.7), np.linspace(-0.2, 0.2, 6)], axis=-1)  # beyond PR = 0.5, in the box
    assert box.step(_est(0.1, 0.0, 0.0), _scan(wall), 0.1).status == "replan"
    plain = _ctrl(obstacle_points=4, obstacle_checks=2)
    plain.follow(node_path([(0.0, 0.0), (3.0, 0.0)]), SMALL_GRID)
    plain.step(_est(0.0, 0.0, 0.0), _scan(_ring(6, 0.3)), 0.0)  # seen while starting: kept in the window
    assert plain.step(_est(0.1, 0.0, 0.0), None, 0.05).status == "active"  # no new scan: no check
    out = plain.step(_est(0.1, 0.0, 0.0), _scan(np.zeros((0, 2))), 0.1)
    assert out.status == "replan"  # the window holds the 2 newest scans


def test_replans_are_counted_across_follow_calls() -> None:
    ctrl = _ctrl(max_replans=2)
    statuses = []
    for k in range(3):
        ctrl.follow(node_path([(0.0, 0.0), (3.0, 0.0)]), SMALL_GRID)
        ctrl.step(_est(0.0, 0.0, 0.0), None, float(k))
        statuses.append(ctrl.step(_est(0.0, 0.0, 0.0), _scan(_ring(6, 0.3)), k + 0.05).status)
    assert statuses == ["replan", "replan", "stuck"]
    assert ctrl.replans.count == 3


def test_a_twist_that_takes_too_long_is_retried_then_stuck() -> None:
    ctrl = _ctrl(twist_timeout=1.0, max_twist_retries=1)
    ctrl.follow(node_path([(0.0, 0.0), (2.0, 0.0)]), SMALL_GRID)
    ctrl.step(_est(0.0, 0.0, 2.0), None, 0.0)  # the estimate never turns (a wheel slips, say)
    outs = [ctrl.step(_est(0.0, 0.0, 2.0), None, k * DT) for k in range(1, 60)]
    retries = [o for o in outs if any(e.kind == "twist" and e.level == "warning" for e in o.events)]
    assert len(retries) == 1
    assert outs[-1].status == "stuck" and "twist" in outs[-1].reason
    stuck_at = next(k for k, o in enumerate(outs, 1) if o.status == "stuck") * DT
    assert 2.0 < stuck_at <= 2.0 + 2 * DT


def test_lost_localization_stops_holds_and_resumes() -> None:
    ctrl = _ctrl(max_lost_time=1.0)
    ctrl.follow(node_path([(0.0, 0.0), (3.0, 0.0)]), SMALL_GRID)
    ctrl.step(_est(0.0, 0.0, 0.0), None, 0.0)
    lost = [ctrl.step(_est(0.5, 0.0, 0.0, lost=True), None, 0.1 + k * DT) for k in range(5)]
    assert _kinds(lost[0]) == ["localizer_lost"] and all(_kinds(o) == [] for o in lost[1:])
    assert all(o.status == "active" and o.command.v == 0.0 and o.command.omega == 0.0 for o in lost)
    back = ctrl.step(_est(0.6, 0.3, 0.0), None, 0.5)
    assert _kinds(back)[0] == "localizer_recovered" and back.tunnel is not None
    assert back.command.v == 0.0 and back.command.omega < 0.0  # twist toward the node from the new estimate
    ctrl.step(_est(0.6, 0.3, 0.0, lost=True), None, 0.6)
    assert ctrl.step(_est(0.6, 0.3, 0.0, lost=True), None, 1.5).status == "active"
    out = ctrl.step(_est(0.6, 0.3, 0.0, lost=True), None, 1.7)
    assert out.status == "stuck" and "lost" in out.reason


def test_noise_free_run_never_leaves_its_tunnels() -> None:
    pts = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (2.0, 2.0), (1.0, 2.0), (1.0, 3.0), (2.5, 3.5)]
    ctrl = _ctrl()
    ctrl.follow(node_path(pts, precision=0.6, speed=0.3), SMALL_GRID)
    _, outs = drive(ctrl, 2000)
    assert outs[-1].status == "done"
    assert not any(e.kind == "left_tunnel" for o in outs for e in o.events)


def test_follows_an_l_shaped_path_with_noise_inside_its_tunnels() -> None:
    pts = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (2.0, 2.0), (1.0, 2.0)]
    ctrl = _ctrl()
    ctrl.follow(node_path(pts, precision=0.6), SMALL_GRID)
    poses, outs = drive(ctrl, 1200, estimate_at=pose_noise(np.random.default_rng(11), 0.03, 0.03))
    assert outs[-1].status == "done"
    reached = [e.data["node"] for o in outs for e in o.events if e.kind == "node_reached"]
    assert reached == [1, 2, 3, 4, 5]
    end = poses[-1]
    assert math.hypot(end.x - 1.0, end.y - 2.0) < 0.5 * 0.3 + 3 * 0.03


def test_step_before_follow_is_an_error() -> None:
    with pytest.raises(RuntimeError):
        _ctrl().step(_est(0.0, 0.0, 0.0), None, 0.0)


def test_registry_builds_the_tunnel_controller() -> None:
    ctrl = registry.create("controller", {"type": "tunnel", "radius": 0.4}, context())
    assert isinstance(ctrl, TunnelController) and ctrl.params.radius == 0.4


@pytest.mark.parametrize(
    "params",
    [
        {"radius": 0.0},
        {"reach_fraction": 1.0},
        {"twist_rate_slow": 5.0},
        {"obstacle_checks": 0},
        {"radiu": 1},
    ],
)
def test_bad_parameters_name_the_field(params: dict) -> None:
    with pytest.raises(BadInput) as info:
        make_tunnel(params, context())
    assert next(iter(params)) in str(info.value)


def test_ignore_mapped_counts_only_points_off_the_known_walls() -> None:
    prob = np.zeros((40, 60))
    prob[25, :] = 1.0  # a known wall along y = 1.25 m (cells of 0.05 m, origin at 0)
    grid = OccupancyGrid(prob, 0.05)
    wall_pts = np.stack([np.linspace(-0.3, 0.3, 8), np.full(8, 0.375)], axis=-1)  # the wall, 0.375 m left
    for tol, expected in [(0.0, "replan"), (0.1, "active")]:
        ctrl = _ctrl(ignore_mapped_within=tol)
        ctrl.follow(node_path([(1.0, 0.9), (2.5, 0.9)]), grid)
        ctrl.step(_est(1.0, 0.9, 0.0), None, 0.0)
        assert ctrl.step(_est(1.1, 0.9, 0.0), _scan(wall_pts), 0.1).status == expected
    ctrl = _ctrl(ignore_mapped_within=0.1)
    ctrl.follow(node_path([(1.0, 0.9), (2.5, 0.9)]), grid)
    ctrl.step(_est(1.0, 0.9, 0.0), None, 0.0)
    box = np.stack([np.full(6, 0.3), np.linspace(-0.1, 0.1, 6)], axis=-1)  # a new obstacle ahead
    assert ctrl.step(_est(1.1, 0.9, 0.0), _scan(np.vstack([wall_pts, box])), 0.1).status == "replan"


class _Hooked(TunnelController):
    """The paper's controller whose pose hook returns ``script`` (set before each step), whatever step() is
    given."""

    script: Estimate

    def _control_pose(self, estimate: Estimate, anchor=None, ev=None) -> Estimate:
        return self.script


def _summary(out: ControlOutput) -> tuple:
    events = [(e.kind, e.message, e.level, repr(e.data)) for e in out.events]
    tunnel = None if out.tunnel is None else out.tunnel.tolist()
    return (out.command, out.status, out.reason, out.issued, events, tunnel)


def test_the_controller_reads_the_pose_only_through_its_hook() -> None:
    """A controller stepped with a decoy (far off, the opposite ``lost``, a huge covariance) whose hook
    returns the real estimate decides exactly as the plain controller stepped with the real estimate:
    through twists, a jump out of the tunnel, a lost spell, nodes, wall scans placed with the estimate and
    its std, and a new obstacle."""
    prob = np.zeros((40, 60))
    prob[25, :] = 1.0  # a known wall along y = 1.25 m (0.05 m cells)
    grid = OccupancyGrid(prob, 0.05)
    wall = np.stack([np.arange(0.0, 3.0, 0.05), np.full(60, 1.275)], axis=-1)
    params = {
        "ignore_mapped_within": 0.1,
        "ignore_std_factor": 1.0,
        "ignore_max": 1.0,
        "heading_std_factor": 4.0,
    }
    plain = _ctrl(**params)
    hooked = _Hooked(plain.params, context())
    path = node_path([(0.5, 0.5), (2.0, 0.5), (2.0, 0.9)])
    plain.follow(path, grid)
    hooked.follow(path, grid)
    rng = np.random.default_rng(3)
    pose, kinds = Pose2(0.5, 0.5, 1.2), set()
    for k in range(400):
        t = k * DT
        n = rng.normal(0.0, 0.02, 3)
        jump = 0.6 if k == 50 else 0.0  # one estimate far off the line: a tunnel exit
        seen = Pose2(pose.x + n[0], pose.y + n[1] + jump, pose.theta + n[2])
        std = 0.02 * (1 + k % 3)
        est = Estimate(t, seen, np.diag([std**2, std**2, (std / 2) ** 2]), 70 <= k < 80)
        scan = None
        if k % 2 == 0:
            c, s = math.cos(pose.theta), math.sin(pose.theta)
            d = wall - [pose.x, pose.y]
            pts = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=-1)
            pts = pts[np.hypot(pts[:, 0], pts[:, 1]) < 2.0]
            if plain.segment_index == 2 and plain.state == "forward":  # a new obstacle 0.3 m ahead
                pts = np.vstack([pts, np.stack([np.full(6, 0.3), np.linspace(-0.1, 0.1, 6)], axis=-1)])
            scan = _scan(pts, t)
        want = plain.step(est, scan, t)
        hooked.script = est
        decoy = Estimate(t, Pose2(-5.0, 7.0, -2.0), 4.0 * np.eye(3), not est.lost)
        got = hooked.step(decoy, scan, t)
        assert _summary(got) == _summary(want), f"step {k}"
        kinds.update(_kinds(want))
        if want.status != "active":
            break
        pose = integrate_unicycle(pose, want.command.v, want.command.omega, DT)
    assert want.status == "replan"
    assert {"twist", "left_tunnel", "localizer_lost", "localizer_recovered", "node_reached"} <= kinds
