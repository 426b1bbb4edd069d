"""The robust tunnel controller: the paper's tunnel tracked in the odometry frame between nodes. A jump of
the map estimate inside a segment changes neither the command nor the tunnel; the correction is taken
again where the next segment begins; without odometry it is the paper's controller, step for step; the
runner feeds it the odometry; an obstacle stop is confirmed on the scan registered on the map."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.unicycle import DT, SMALL_GRID, context, drive, node_path, shifted

from gridnav_bullet import registry
from gridnav_bullet.control.robust_tunnel import (
    RobustTunnelController,
    make_robust_tunnel,
    map_from_odom,
    mean_pose,
)
from gridnav_bullet.control.tunnel import make_tunnel
from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid
from gridnav_bullet.interfaces import ControlOutput, Estimate, Odometry, OdometryAware, Scan


def _robust(**params: object) -> RobustTunnelController:
    return make_robust_tunnel(params, context())


def _kinds(out: ControlOutput) -> list[str]:
    return [e.kind for e in out.events]


def test_it_is_odometry_aware_and_registered() -> None:
    ctrl = registry.create("controller", {"type": "robust_tunnel", "anchor_window": 0.5}, context())
    assert isinstance(ctrl, RobustTunnelController) and isinstance(ctrl, OdometryAware)
    assert ctrl.params.anchor_window == 0.5
    assert not isinstance(make_tunnel({}, context()), OdometryAware)
    with pytest.raises(BadInput) as err:
        make_robust_tunnel({"anchor_window": -1.0}, context())
    assert err.value.field == "anchor_window"


def test_a_jump_of_the_estimate_inside_a_segment_changes_neither_command_nor_tunnel() -> None:
    """At t = 2 s the estimate jumps 0.6 m sideways (outside the circles of r = 0.5 m) and stays there.
    The paper's controller leaves the tunnel, stops and twists; the robust one holds its command and its
    tunnel and drives on to the node along the odometry."""
    jump = lambda t: (0.0, 0.6) if t >= 2.0 else (0.0, 0.0)  # noqa: E731

    paper = make_tunnel({}, context())
    paper.follow(node_path([(0.0, 0.0), (4.0, 0.0)]), SMALL_GRID)
    _, p_outs = drive(paper, 60, estimate_at=shifted(jump))
    assert "left_tunnel" in [k for o in p_outs for k in _kinds(o)]

    ctrl = _robust()
    ctrl.follow(node_path([(0.0, 0.0), (4.0, 0.0)]), SMALL_GRID)
    poses, outs = drive(ctrl, 300, estimate_at=shifted(jump), odometry=True)
    first = outs[0]
    assert "forward" in _kinds(first) and first.tunnel is not None
    during = outs[1 : int(round(2.0 / DT)) + 20]
    assert all(o.command == first.command and not o.issued and o.tunnel is None for o in during)
    assert all("left_tunnel" not in _kinds(o) for o in outs)
    assert outs[-1].status == "done"
    # the robot drove along y = 0 to the node: the jumped estimate did not pull it sideways
    assert max(abs(p.y) for p in poses) < 1e-9
    assert math.hypot(poses[-1].x - 4.0, poses[-1].y) <= 0.25


def test_the_tunnel_stays_put_in_the_odometry_frame() -> None:
    """An estimate that drifts slowly sideways (0.1 m/s, as a correlated error does) while the wheels go
    straight: the paper's tunnel sees the estimate leave and re-anchors on it; the robust controller's
    tracked pose is correction (+) odometry and does not move off the line."""
    drift = lambda t: (0.0, 0.1 * t)  # noqa: E731
    ctrl = _robust()
    ctrl.follow(node_path([(0.0, 0.0), (5.0, 0.0)]), SMALL_GRID)
    poses, outs = drive(ctrl, 400, estimate_at=shifted(drift), odometry=True)
    assert sum(o.issued for o in outs) == 2  # forward, then the stop at the node
    assert [o.tunnel is not None for o in outs].count(True) == 1
    assert ctrl.correction == Pose2(0.0, 0.0, 0.0)
    assert outs[-1].status == "done" and abs(poses[-1].x - 5.0) <= 0.25

    paper = make_tunnel({}, context())
    paper.follow(node_path([(0.0, 0.0), (5.0, 0.0)]), SMALL_GRID)
    _, p_outs = drive(paper, 400, estimate_at=shifted(drift))
    assert sum(o.tunnel is not None for o in p_outs) > 1


def test_the_correction_is_taken_again_where_the_next_segment_begins() -> None:
    """The estimate is offset by 0.3 m in y from t = 1 s on. The first segment ends at (2, 0) by the
    odometry; the second segment is anchored on the (averaged) estimate: its tunnel starts at the
    estimate's position and the correction is the offset."""
    off = lambda t: (0.0, 0.3) if t >= 1.0 else (0.0, 0.0)  # noqa: E731
    ctrl = _robust(anchor_window=0.5)
    ctrl.follow(node_path([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)]), SMALL_GRID)
    poses, outs = drive(ctrl, 600, estimate_at=shifted(off), odometry=True)
    starts = [e for o in outs for e in o.events if e.kind == "segment_start"]
    assert len(starts) == 2
    assert starts[0].data["start"] == [0.0, 0.0]
    x_node = next(p for p, o in zip(poses, outs, strict=False) if "node_reached" in _kinds(o))
    assert x_node.y == pytest.approx(0.0, abs=1e-9) and abs(x_node.x - 2.0) <= 0.25
    assert starts[1].data["start"] == pytest.approx([x_node.x, x_node.y + 0.3], abs=1e-9)
    assert ctrl.correction is not None and ctrl.correction.y == pytest.approx(0.3, abs=1e-9)
    corrections = [e for o in outs for e in o.events if e.kind == "odom_correction"]
    assert len(corrections) == 2
    # the second leg is driven on the corrected pose: the truth ends 0.3 m short of the node's y
    assert outs[-1].status == "done"
    assert abs(poses[-1].x - 2.0) <= 0.15 and abs(poses[-1].y - 1.7) <= 0.25


def test_the_correction_averages_the_estimates_of_the_window() -> None:
    """White jitter of +-0.2 m in y, alternating each step: the correction over a 1 s window is its
    mean (0 for an even count of samples), not the last sample."""
    jitter = lambda t: (0.0, 0.2 if int(round(t / DT)) % 2 else -0.2)  # noqa: E731
    ctrl = _robust(anchor_window=1.0)
    ctrl.follow(node_path([(0.0, 0.0), (2.0, 0.0)]), SMALL_GRID)
    for k in range(20):  # stand still for 1 s before following (the window fills)
        t = k * DT
        ctrl.observe_odometry(Odometry(t, Pose2(0.0, 0.0, 0.0), 0.0, 0.0))
        ctrl._recent.append(
            tuple(map_from_odom(Pose2(0.0, jitter(t)[1], 0.0), Pose2(0.0, 0.0, 0.0)).as_array())
        )
    drive(ctrl, 1, estimate_at=shifted(jitter), odometry=True)
    assert ctrl.correction is not None and abs(ctrl.correction.y) <= 0.2 / 21 + 1e-12


def test_without_odometry_it_is_the_paper_controller_step_for_step() -> None:
    rng = np.random.default_rng(3)
    noise = rng.normal(0.0, 0.05, (400, 2))
    wobble = lambda t: tuple(noise[int(round(t / DT))])  # noqa: E731
    path = node_path([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.5, 2.5)])
    a, b = make_tunnel({}, context()), _robust()
    a.follow(path, SMALL_GRID)
    b.follow(path, SMALL_GRID)
    _, outs_a = drive(a, 400, estimate_at=shifted(wobble))
    _, outs_b = drive(b, 400, estimate_at=shifted(wobble))
    assert [(o.command, o.status, _kinds(o)) for o in outs_a] == [
        (o.command, o.status, _kinds(o)) for o in outs_b
    ]
    assert outs_a[-1].status == "done"


def test_map_from_odom_and_mean_pose() -> None:
    est, odom = Pose2(3.0, 1.0, 0.5), Pose2(1.0, -2.0, -0.3)
    c = map_from_odom(est, odom)
    back = c.compose(odom)
    assert (back.x, back.y, back.theta) == pytest.approx((3.0, 1.0, 0.5))
    m = mean_pose(np.array([[0.0, 1.0, math.pi - 0.1], [2.0, 3.0, -math.pi + 0.1]]))
    assert (m.x, m.y) == (1.0, 2.0) and abs(abs(m.theta) - math.pi) < 1e-9


def test_the_runner_feeds_the_odometry_to_an_odometry_aware_controller() -> None:
    """A run of scene 1 with the robust stack and the truth as the localizer: the controller got one
    odometry message per control step before each step, and the run reaches the goal."""
    from gridnav_bullet.run.runner import run
    from gridnav_bullet.scene import load_scene

    calls: list[str] = []

    class Spy(RobustTunnelController):
        def observe_odometry(self, odom: Odometry) -> None:
            calls.append("odom")
            super().observe_odometry(odom)

        def step(self, estimate, scan, t):
            calls.append("step")
            return super().step(estimate, scan, t)

    scene = load_scene("scene1", {"stack": "robust", "localizer.type": "truth"})
    params = scene.component("controller")  # with the parameters the recovery list sets (lost_drive)
    spy = Spy(
        make_robust_tunnel({k: v for k, v in params.items() if k != "type"}, context()).params, context()
    )
    result = run(scene, seed=0, record=False, components={"controller": spy})
    assert result.outcome == "reached", result.reason
    steps = calls.count("step")
    assert steps > 100 and calls.count("odom") >= steps
    assert all(calls[i - 1] == "odom" for i, c in enumerate(calls) if c == "step")


def _room() -> OccupancyGrid:
    """A 6 m x 4 m room (0.05 m cells) with walls 0.1 m thick and a post, so that a scan fits one place."""
    prob = np.zeros((80, 120))
    prob[:2, :] = prob[-2:, :] = prob[:, :2] = prob[:, -2:] = 1.0
    prob[50:60, 80:86] = 1.0  # a post at x 4.0-4.3, y 2.5-3.0
    return OccupancyGrid(prob, 0.05)


def _scan_from(grid: OccupancyGrid, pose: Pose2, stamp: float = 0.0) -> Scan:
    """The occupied cells' centres within 5 m of ``pose`` as a scan seen from it (every 3rd cell)."""
    rows, cols = np.nonzero(grid.prob > 0.5)
    xy = np.stack([(cols + 0.5) * grid.resolution, (rows + 0.5) * grid.resolution], axis=-1)[::3]
    d = xy - [pose.x, pose.y]
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    base = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=-1)
    base = base[np.hypot(base[:, 0], base[:, 1]) < 5.0]
    order = np.argsort(np.arctan2(base[:, 1], base[:, 0]))
    base = base[order]
    return Scan(stamp, np.arctan2(base[:, 1], base[:, 0]), np.hypot(base[:, 0], base[:, 1]), 0.05, 8.0)


@pytest.mark.parametrize("register", [True, False])
def test_the_correction_at_a_segment_start_is_registered_on_the_scan(register: bool) -> None:
    """The estimate is 0.2 m and 0.1 m off the truth; the scan seen from the truth fits the map there. With
    register_anchor the correction puts the tracked pose on the truth (within a few cm), without it on the
    estimate."""
    grid = _room()
    truth = Pose2(2.0, 2.0, 0.0)
    ctrl = _robust(register_anchor=register)
    ctrl.follow(node_path([(2.2, 2.1), (4.5, 1.5)]), grid)
    ctrl.observe_odometry(Odometry(0.0, truth, 0.0, 0.0))  # odom = map here
    cov = np.diag([0.2**2, 0.2**2, 0.05**2])
    ctrl.step(Estimate(0.0, Pose2(2.2, 2.1, 0.0), cov), _scan_from(grid, truth), 0.0)
    c = ctrl.correction
    assert c is not None
    if register:
        assert math.hypot(c.x, c.y) < 0.03 and abs(c.theta) < 0.02
    else:
        assert (c.x, c.y, c.theta) == pytest.approx((0.2, 0.1, 0.0))


def test_robust_runs_are_bit_identical_from_their_seed(tmp_path) -> None:
    """Scene 1 with the robust stack under the correlated noisy model at 0.3 m, twice with seed 2: the
    same true and estimated poses, commands and events (the corrections included)."""
    from gridnav_bullet.recording import read
    from gridnav_bullet.run.runner import run
    from gridnav_bullet.scene import load_scene

    scene = load_scene("scene1", {"stack": "robust", "localizer.type": "noisy", "localizer.level": 0.3})
    a = run(scene, seed=2, log_path=tmp_path / "a.mcap")
    b = run(scene, seed=2, log_path=tmp_path / "b.mcap")
    la, lb = read(a.log_path), read(b.log_path)
    assert np.array_equal(la.pose_true.xyt, lb.pose_true.xyt)
    assert np.array_equal(la.pose_estimate.xyt, lb.pose_estimate.xyt)
    assert np.array_equal(la.cmd.v, lb.cmd.v) and np.array_equal(la.cmd.omega, lb.cmd.omega)
    assert [(e.stamp, e.kind, e.message) for e in la.events] == [
        (e.stamp, e.kind, e.message) for e in lb.events
    ]
    assert any(e.kind == "odom_correction" for e in la.events)
    assert a.outcome == b.outcome and a.metrics.goal_distance == b.metrics.goal_distance


def test_a_replan_starts_from_the_registered_correction() -> None:
    """planning_pose: the pose a new correction gives, registered on the newest scan: the truth, not the
    estimate 0.2 m and 0.1 m off it; None with replan_from_correction off (the runner then uses the
    estimate)."""
    grid = _room()
    truth = Pose2(2.0, 2.0, 0.0)
    cov = np.diag([0.2**2, 0.2**2, 0.05**2])
    poses = {}
    for on in (True, False):
        ctrl = _robust(replan_from_correction=on)
        ctrl.follow(node_path([(2.2, 2.1), (4.5, 1.5)]), grid)
        ctrl.observe_odometry(Odometry(0.0, truth, 0.0, 0.0))
        ctrl.step(Estimate(0.0, Pose2(2.2, 2.1, 0.0), cov), _scan_from(grid, truth), 0.0)
        poses[on] = ctrl.planning_pose()
    assert poses[False] is None
    p = poses[True]
    assert p is not None and math.hypot(p.x - 2.0, p.y - 2.0) < 0.03 and abs(p.theta) < 0.02


def test_the_runner_replans_from_a_plan_start_source() -> None:
    """Scene 2 (a box appears on the path: a replan) with the truth as the localizer: the runner asks the
    controller for the replan's start once per replan and plans from it."""
    from gridnav_bullet.interfaces import PlanStartSource
    from gridnav_bullet.run.runner import run
    from gridnav_bullet.scene import load_scene

    asked: list[Pose2 | None] = []

    class Spy(RobustTunnelController):
        def planning_pose(self) -> Pose2 | None:
            asked.append(pose := super().planning_pose())
            return pose

    scene = load_scene("scene2", {"stack": "robust", "localizer.type": "truth"})
    params = {k: v for k, v in scene.component("controller").items() if k != "type"}
    spy = Spy(make_robust_tunnel(params, context()).params, context())
    assert isinstance(spy, PlanStartSource)
    result = run(scene, seed=0, record=False, components={"controller": spy})
    assert result.outcome == "reached", result.reason
    assert result.metrics.replans >= 1 and len(asked) >= result.metrics.replans
    assert all(p is not None for p in asked)


@pytest.mark.parametrize("pass_nodes", [False, True])
def test_a_node_passed_inside_its_circle_is_reached(pass_nodes: bool) -> None:
    """A heading 0.18 rad off, inside a wide E (0.2 rad): the straight run passes node 1 (P = 0.5, circle
    0.25 m) 0.18 m to its side, outside the reach circle (0.125 m). The paper's rule drives on, leaves the
    tunnel and turns back to the node; pass_nodes takes the node as reached once the robot is past it
    inside its circle, and goes on to the next without turning back."""
    ctrl = _robust(heading_tolerance=0.2, heading_tolerance_min=0.2, pass_nodes=pass_nodes)
    ctrl.follow(node_path([(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)], precision=0.5), SMALL_GRID)
    poses, outs = drive(ctrl, 400, Pose2(0.0, 0.0, 0.18), odometry=True)
    node1 = next(
        k
        for k, out in enumerate(outs)
        if any(e.kind == "node_reached" and e.data["node"] == 1 for e in out.events)
    )
    before = [e for out in outs[: node1 + 1] for e in out.events]
    exits = [e for e in before if e.kind == "left_tunnel"]
    turned_back = [e for e in before if e.kind == "twist" and abs(e.data["error"]) > math.pi / 2]
    at = poses[node1]
    if pass_nodes:
        reach = ctrl.params.reach_fraction * 0.25
        assert reach < math.hypot(at.x - 1.0, at.y) <= 0.25 and at.x >= 1.0
        assert not exits and not turned_back
    else:
        assert exits and turned_back  # the paper's rule: past the node, out of the tunnel, back
    assert outs[-1].status == "done"


def test_the_last_node_is_not_passed() -> None:
    """The goal keeps its reach circle: passing it to the side does not finish the run."""
    ctrl = _robust(heading_tolerance=0.2, heading_tolerance_min=0.2, pass_nodes=True)
    ctrl.follow(node_path([(0.0, 0.0), (1.0, 0.0)], precision=0.5), SMALL_GRID)
    poses, outs = drive(ctrl, 400, Pose2(0.0, 0.0, 0.18), odometry=True)
    done = next(k for k, out in enumerate(outs) if out.status == "done")
    assert math.hypot(poses[done].x - 1.0, poses[done].y) <= ctrl.params.reach_fraction * 0.25 + 1e-9


@pytest.mark.parametrize("register", [True, False])
def test_an_obstacle_stop_is_confirmed_on_the_registered_scan(register: bool) -> None:
    """The robot drives 0.4 m above the room's bottom wall, its estimate 0.25 m higher (std 0.25 m): the
    scan of the wall, placed from the estimate, lands 0.25 m off the wall, more than the check's 0.1 m, and
    counts as an obstacle. register_stops places the scan where it fits the map (the truth): the wall is a
    known wall, the robot drives on; a new box ahead still stops it."""
    grid = _room()
    truth = Pose2(1.0, 0.45, 0.0)
    cov = np.diag([0.25**2, 0.25**2, 0.05**2])
    box = np.stack([np.full(6, 0.3), np.linspace(-0.1, 0.1, 6)], axis=-1)  # base_link, 0.3 m ahead
    statuses = []
    for extra in (np.zeros((0, 2)), box):
        ctrl = _robust(ignore_mapped_within=0.1, register_stops=register)
        ctrl.follow(node_path([(1.0, 0.7), (3.0, 0.7)]), grid)
        assert _kinds(ctrl.step(Estimate(0.0, Pose2(1.0, 0.7, 0.0), cov), None, 0.0))[-1] == "forward"
        wall = _scan_from(grid, truth, DT)
        pts = np.vstack([wall.points_in_base(), extra])
        scan = Scan(DT, np.arctan2(pts[:, 1], pts[:, 0]), np.hypot(pts[:, 0], pts[:, 1]), 0.05, 8.0)
        statuses.append(ctrl.step(Estimate(DT, Pose2(1.0, 0.7, 0.0), cov), scan, DT).status)
    assert statuses == (["active", "replan"] if register else ["replan", "replan"])
