"""Every fault type of docs/scenes.md really changes the simulation and is announced on /events.

Each test runs scene1 (baseline stack, a few simulated seconds) with one event, records the log and reads it
back; where a property needs an oracle the same seed is run without the fault (the lidar draws the same
random numbers whatever its faults, so both runs are identical up to the fault).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.recording import read
from gridnav_bullet.recording.reader import RunLog
from gridnav_bullet.run.runner import run
from gridnav_bullet.scene import load_scene
from gridnav_bullet.stack.safety import SafetyParams

TIME_LIMIT = 6.0  # s of simulated time per run: the robot is in the open first room throughout


def run_log(tmp: Path, name: str, events: list[dict[str, Any]], **overrides: Any) -> RunLog:
    scene = load_scene(
        "scene1", {"stack": "baseline", "time_limit": TIME_LIMIT, "events": events, **overrides}
    )
    result = run(scene, seed=0, log_path=tmp / f"{name}.mcap", overwrite=True)
    log = read(result.log_path)
    assert not log.truncated and log.finished
    return log


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> RunLog:
    return run_log(tmp_path_factory.mktemp("ref"), "reference", [])


def kinds(log: RunLog) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for e in log.events:
        out.setdefault(e.kind, []).append(e.stamp)
    return out


def valid_share(log: RunLog, t0: float, t1: float) -> np.ndarray:
    """(S,) share of returning beams of the scans stamped in [t0, t1)."""
    return np.array([np.mean(s.valid) for s in log.scans if t0 <= s.stamp < t1 - 1e-9])


def true_pose_at(log: RunLog, t: float) -> Pose2:
    i = int(np.argmin(np.abs(log.pose_true.t - t)))
    return Pose2(*log.pose_true.xyt[i])


def announced(log: RunLog, t_start: float, t_end: float | None) -> None:
    k = kinds(log)
    assert k["fault"] == [pytest.approx(t_start)]
    if t_end is not None:
        assert k["fault_end"] == [pytest.approx(t_end)]


def test_lidar_blackout_blinds_every_beam_and_the_robot_stops_in_bounded_time(tmp_path: Path) -> None:
    log = run_log(tmp_path, "blackout", [{"type": "lidar_blackout", "at_time": 2.0, "duration": 1.5}])
    announced(log, 2.0, 3.5)
    during = valid_share(log, 2.0, 3.5)
    assert len(during) == 15 and np.all(during == 0.0)
    assert np.all(valid_share(log, 0.0, 2.0) > 0.9) and np.all(valid_share(log, 3.5, TIME_LIMIT) > 0.9)
    p = SafetyParams()
    (timeout,) = kinds(log)["sensor_timeout"]
    assert 2.0 < timeout <= 2.0 + p.blind_timeout + 0.1
    # from 0.5 m/s at 1 m/s^2 the base is still within half a second of the timeout (plus one period)
    m = log.metrics
    late = (m.t > timeout + 0.55) & (m.t < 3.5)
    assert late.any() and np.all(m.speed[late] < 0.05)
    assert np.all(log.cmd.v[(log.cmd.t >= timeout) & (log.cmd.t < 3.5)] == 0.0)
    assert kinds(log)["safety_resume"][0] >= 3.5


def test_beam_dropout_loses_about_its_share_of_beams(tmp_path: Path) -> None:
    log = run_log(
        tmp_path, "dropout", [{"type": "beam_dropout", "at_time": 2.0, "value": 0.5, "duration": 2.0}]
    )
    announced(log, 2.0, 4.0)
    normal = np.concatenate([valid_share(log, 0.0, 2.0), valid_share(log, 4.0, TIME_LIMIT)])
    assert normal.min() > 0.9  # indoors nearly every beam returns (a few go beyond range_max)
    assert 0.4 < valid_share(log, 2.0, 4.0).mean() / normal.mean() < 0.6


def test_spurious_returns_only_shorten_ranges(tmp_path: Path, reference: RunLog) -> None:
    log = run_log(
        tmp_path, "spurious", [{"type": "spurious_returns", "at_time": 2.0, "value": 0.3, "duration": 1.0}]
    )
    announced(log, 2.0, None)  # the run may end early: the controller maps false points and replans
    before = [(a, b) for a, b in zip(log.scans, reference.scans, strict=False) if a.stamp < 2.0]
    assert before and all(np.array_equal(a.ranges, b.ranges) for a, b in before)
    first = next(i for i, s in enumerate(log.scans) if s.stamp >= 2.0 - 1e-9)
    a, b = log.scans[first].ranges, reference.scans[first].ranges
    assert len(a) == len(b)
    both = np.isfinite(a) & np.isfinite(b)
    assert np.all(
        a[both] <= b[both] + 0.05
    )  # false ranges lie below the true range; the reference is noisy (1 cm)
    shorter = np.mean(a[both] < b[both] - 1e-6)
    assert 0.15 < shorter < 0.45


def test_odometry_bias_integrates_into_the_reported_heading(tmp_path: Path) -> None:
    bias, t0, dur = 0.3, 2.0, 2.0
    log = run_log(
        tmp_path, "bias", [{"type": "odometry_bias", "at_time": t0, "value": bias, "duration": dur}]
    )
    announced(log, t0, t0 + dur)

    def drift(ta: float, tb: float) -> float:
        io = [int(np.argmin(np.abs(log.odom.t - t))) for t in (ta, tb)]
        it = [int(np.argmin(np.abs(log.pose_true.t - t))) for t in (ta, tb)]
        d_odom = log.odom.xyt[io[1], 2] - log.odom.xyt[io[0], 2]
        d_true = log.pose_true.xyt[it[1], 2] - log.pose_true.xyt[it[0], 2]
        return math.remainder(d_odom - d_true, 2 * math.pi)

    assert abs(drift(0.0, t0)) < 0.02
    assert drift(t0 - 0.05, t0 + dur + 0.5) == pytest.approx(bias * dur, abs=0.06)

    # dead reckoning with the drifted heading: a robot driving forward moves along its reported heading
    # (a pose with only its heading turned would move sideways, up to 0.6 rad off by the fault's end)
    xyt, v = log.odom.xyt, log.odom.v
    moving = (v[1:] > 0.1) & (np.hypot(*np.diff(xyt[:, :2], axis=0).T) > 1e-3)
    direction = np.arctan2(np.diff(xyt[:, 1]), np.diff(xyt[:, 0]))
    off = np.abs(np.remainder(direction - xyt[1:, 2] + np.pi, 2 * np.pi) - np.pi)
    late = moving & (log.odom.t[1:] > t0 + 0.5)
    assert late.sum() >= 10
    assert np.median(off[late]) < 0.05


def test_kidnap_moves_the_truth_not_the_estimate(tmp_path: Path) -> None:
    target = (3.0, 3.0, 0.5)
    log = run_log(tmp_path, "kidnap", [{"type": "kidnap", "at_time": 3.0, "pose": list(target)}])
    announced(log, 3.0, None)
    i = int(np.searchsorted(log.pose_true.t, 3.0 - 1e-9))
    jump = np.hypot(*(log.pose_true.xyt[i + 1, :2] - log.pose_true.xyt[i - 1, :2]))
    assert jump > 1.0
    after = log.pose_true.xyt[i + 1]
    assert np.hypot(after[0] - target[0], after[1] - target[1]) < 0.05
    est = log.pose_estimate.xyt
    assert np.hypot(*(est[i + 1, :2] - est[i - 1, :2])) < 0.1


def test_push_moves_the_robot(tmp_path: Path, reference: RunLog) -> None:
    log = run_log(
        tmp_path, "push", [{"type": "push", "at_time": 2.0, "velocity": [-200.0, 200.0], "duration": 0.3}]
    )
    announced(log, 2.0, 2.3)
    assert true_pose_at(log, 1.95).distance_to(true_pose_at(reference, 1.95)) < 1e-6
    assert true_pose_at(log, 2.6).distance_to(true_pose_at(reference, 2.6)) > 0.05


def test_wheel_slip_changes_how_the_base_moves(tmp_path: Path, reference: RunLog) -> None:
    log = run_log(tmp_path, "slip", [{"type": "wheel_slip", "at_time": 0.0, "value": 0.0, "duration": 2.0}])
    announced(log, 0.0, 2.0)
    # without grip the wheels spin and the base hardly moves, while the encoders report the wheels' travel
    moved = true_pose_at(log, 1.9).distance_to(true_pose_at(log, 0.0))
    moved_ref = true_pose_at(reference, 1.9).distance_to(true_pose_at(reference, 0.0))
    assert moved < 0.5 * moved_ref
    odo = np.hypot(*(log.odom.xyt[int(np.argmin(np.abs(log.odom.t - 1.9))), :2] - log.odom.xyt[0, :2]))
    assert odo > moved + 0.1


def _points_in(log: RunLog, t: float, rect: tuple[float, float, float, float], grow: float = 0.05) -> int:
    scan = min(log.scans, key=lambda s: abs(s.stamp - t))
    pts = scan.points_in_map(true_pose_at(log, scan.stamp))
    x0, y0, x1, y1 = rect
    inside = (
        (pts[:, 0] > x0 - grow) & (pts[:, 0] < x1 + grow) & (pts[:, 1] > y0 - grow) & (pts[:, 1] < y1 + grow)
    )
    return int(inside.sum())


def test_spawned_obstacle_is_seen_from_its_time_on(tmp_path: Path) -> None:
    rect = (4.0, 1.0, 4.5, 1.5)
    log = run_log(tmp_path, "spawn", [{"type": "spawn_obstacle", "at_time": 1.0, "rect": list(rect)}])
    assert kinds(log)["obstacle_spawned"] == [pytest.approx(1.0)]
    assert _points_in(log, 0.5, rect) == 0
    assert _points_in(log, 1.5, rect) >= 3


def test_moving_obstacle_is_seen_where_it_has_moved(tmp_path: Path) -> None:
    rect, v = (4.5, 0.3, 5.0, 0.8), (0.0, 0.25)
    log = run_log(
        tmp_path,
        "moving",
        [{"type": "moving_obstacle", "at_time": 0.5, "rect": list(rect), "velocity": list(v)}],
    )
    assert kinds(log)["obstacle_spawned"] == [pytest.approx(0.5)]

    def moved(t: float) -> tuple[float, float, float, float]:
        dy = v[1] * (t - 0.5)
        return (rect[0], rect[1] + dy, rect[2], rect[3] + dy)

    assert _points_in(log, 1.0, moved(1.0)) >= 3
    assert _points_in(log, 4.0, moved(4.0)) >= 3
    assert _points_in(log, 4.0, rect, grow=0.0) == 0  # it has left where it started (moved 0.875 m)
