"""Offline re-localization: the replay reproduces a real run's estimates bit for bit, runs other localizers,
keeps the runner's call order, and turns bad logs into BadInput (exit 2)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from gridnav_bullet import cli
from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2, wrap_angle
from gridnav_bullet.grid import OccupancyGrid
from gridnav_bullet.interfaces import Estimate, Odometry, Scan
from gridnav_bullet.offline.relocalize import (
    ErrorStats,
    LoggedReset,
    ReplayInputs,
    as_logged_heading,
    heading_from_quaternion,
    logged_robot,
    logged_scene,
    logged_seed,
    relocalize,
    replay,
    reproduces,
)
from gridnav_bullet.recording import read
from gridnav_bullet.recording.messages import yaw_quaternion
from gridnav_bullet.recording.reader import OdomSeries
from gridnav_bullet.run.runner import run
from gridnav_bullet.scene import load_scene


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An 8 s real run of scene1 (paper stack, particle filter), logged."""
    path = tmp_path_factory.mktemp("reloc") / "scene1.mcap"
    run(load_scene("scene1", ["time_limit=8"]), seed=3, log_path=path)
    return path


def test_replay_reproduces_the_recorded_estimates_exactly(short_run: Path) -> None:
    log = read(short_run)
    result = relocalize(log)
    assert result.localizer == "particle_filter" and result.seed == 3
    assert len(result.replay.t) == len(log.pose_estimate) > 100
    est = log.pose_estimate.xyt
    assert np.array_equal(result.replay.xyt[:, 0], est[:, 0])
    assert np.array_equal(result.replay.xyt[:, 1], est[:, 1])
    assert np.array_equal(as_logged_heading(result.replay.xyt[:, 2]), est[:, 2])
    assert np.array_equal(result.replay.covariance, log.covariance.covariance)
    assert result.identical
    # the errors printed for the replay are the run's own
    assert np.allclose(result.replay.position_error, log.localization_error.position, atol=1e-12)
    assert result.replay.stats.position_max == pytest.approx(result.recorded.position_max, abs=1e-12)


@pytest.fixture(scope="module")
def short_ekf_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An 8 s real run of scene1 with the EKF localizer, logged."""
    path = tmp_path_factory.mktemp("reloc_ekf") / "scene1_ekf.mcap"
    run(load_scene("scene1", ["time_limit=8", "localizer.type=ekf"]), seed=3, log_path=path)
    return path


def test_replay_reproduces_the_ekf_estimates_exactly(short_ekf_run: Path) -> None:
    log = read(short_ekf_run)
    result = relocalize(log)
    assert result.localizer == "ekf" and len(result.replay.t) == len(log.pose_estimate) > 100
    est = log.pose_estimate.xyt
    assert np.array_equal(result.replay.xyt[:, :2], est[:, :2])
    assert np.array_equal(as_logged_heading(result.replay.xyt[:, 2]), est[:, 2])
    assert np.array_equal(result.replay.covariance, log.covariance.covariance)
    assert result.identical
    # the check can fail: the same filter with another map-bias length gives other estimates
    other = relocalize(log, overrides=["localizer.map_bias_length=0.5"])
    assert not other.identical and other.replay.stats.position_max < 0.2


def test_another_seed_is_not_identical(short_run: Path) -> None:
    """The exactness check can fail: the same filter with another RNG stream differs."""
    result = relocalize(read(short_run), seed=4)
    assert not result.identical
    assert not np.array_equal(result.replay.xyt[:, :2], read(short_run).pose_estimate.xyt[:, :2])
    assert result.replay.stats.position_max < 0.5  # still tracking on the same data


def test_cli_replays_another_localizer_and_reports(short_run: Path, capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["relocalize", str(short_run), "--set", "localizer.particles=500", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["parameters"]["particles"] == 500 and doc["identical_to_recorded"] is False
    assert doc["steps"] == doc["recorded"]["n"] == doc["replayed"]["n"] > 100
    rep = doc["replayed"]
    assert 0 < rep["position_rms"] <= rep["position_p95"] * 1.5 and rep["position_p95"] <= rep["position_max"]
    assert rep["position_max"] < 0.5
    assert cli.main(["relocalize", str(short_run), "--localizer", "odometry"]) == 0
    out = capsys.readouterr().out
    assert (
        "| replayed |" in out and "| recorded |" in out and "identical to the recorded estimates: no" in out
    )


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--set", "planner.type=grid_astar"], "only change the localizer"),
        (["--localizer", "nope"], "unknown localizer"),
        (["--seed", "-1"], "must be >= 0"),
        (["--set", "localizer.particles=0"], "particles"),
    ],
)
def test_bad_arguments_exit_2(
    short_run: Path, args: list[str], needle: str, capsys: pytest.CaptureFixture
) -> None:
    assert cli.main(["relocalize", str(short_run), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


def test_bad_logs_exit_2(tmp_path: Path, short_run: Path, capsys: pytest.CaptureFixture) -> None:
    text = tmp_path / "not_a_log.mcap"
    text.write_text("hello")
    assert cli.main(["relocalize", str(text)]) == 2
    assert "not an MCAP file" in capsys.readouterr().err
    assert cli.main(["relocalize", str(tmp_path / "missing.mcap")]) == 2
    log = read(short_run)
    no_odom = dataclasses.replace(log, odom=OdomSeries(*(np.zeros((0,) + s) for s in [(), (), (3,), (), ()])))
    with pytest.raises(BadInput, match="no odometry"):
        relocalize(no_odom)
    with pytest.raises(BadInput, match="no refined map"):
        relocalize(dataclasses.replace(log, grids={}))
    with pytest.raises(BadInput, match="no scene attachment"):
        relocalize(dataclasses.replace(log, scene_text=""))


def test_heading_is_recovered_exactly_from_its_quaternion() -> None:
    """Oracle: the heading the quaternion was made of. Near 0 (every scene's start) the reader's
    2 atan2(z, w) is almost never bit-exact; the search always is."""
    rng = np.random.default_rng(0)
    for theta in np.concatenate([rng.normal(0.0, 1e-3, 500), rng.uniform(-0.1, 0.1, 500), [0.0]]):
        q = yaw_quaternion(float(theta))
        assert heading_from_quaternion(q["z"], q["w"]) == theta
    assert sum(float(wrap_angle(2.0 * math.atan2(*_zw(t)))) == t for t in rng.normal(0.0, 1e-3, 500)) < 50


def _zw(theta: float) -> tuple[float, float]:
    q = yaw_quaternion(float(theta))
    return q["z"], q["w"]


class _Recorder:
    """A fake MapAware localizer that records the calls it gets."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, float]] = []
        self.t = 0.0

    def reset(self, initial: Pose2, grid: OccupancyGrid, stamp: float = 0.0) -> None:
        self.calls.append(("reset", initial.x))

    def predict(self, odom: Odometry) -> None:
        self.t = odom.stamp
        self.calls.append(("predict", odom.stamp))

    def correct(self, scan: Scan) -> None:
        self.calls.append(("correct", scan.stamp))

    def estimate(self) -> Estimate:
        self.calls.append(("estimate", self.t))
        return Estimate(self.t, Pose2(self.t, 0.0, 0.0))

    def update_map(self, grid: OccupancyGrid) -> None:
        self.calls.append(("update_map", float(grid.prob[0, 0])))


def test_replay_keeps_the_runners_call_order() -> None:
    grid = OccupancyGrid(np.zeros((4, 4), np.float32), 0.5, (0.0, 0.0))
    updated = OccupancyGrid(np.ones((4, 4), np.float32), 0.5, (0.0, 0.0))
    stamps = [0.0, 0.05, 0.1, 0.15]
    scans = {s: Scan(s, np.array([0.0]), np.array([1.0]), 0.1, 5.0, Pose2(0.0, 0.0, 0.0)) for s in (0.0, 0.1)}
    inputs = ReplayInputs(
        start=Pose2(7.0, 0.0, 0.0),
        refined=grid,
        updates=((0.05, updated),),
        odometry=tuple(Odometry(s, Pose2(0.0, 0.0, 0.0), 0.0, 0.0) for s in stamps),
        step_times=np.array(stamps),
        scans=scans,
        truth=np.column_stack([stamps, np.zeros(4), np.zeros(4)]),
    )
    fake = _Recorder()
    result = replay(fake, inputs)  # type: ignore[arg-type]
    assert fake.calls == [
        ("reset", 7.0),
        ("predict", 0.0),
        ("correct", 0.0),
        ("estimate", 0.0),
        ("predict", 0.05),
        ("estimate", 0.05),
        ("update_map", 1.0),
        ("predict", 0.1),
        ("correct", 0.1),
        ("estimate", 0.1),
        ("predict", 0.15),
        ("estimate", 0.15),
    ]
    assert np.array_equal(result.position_error, np.zeros(4))  # the fake's estimate is the truth


class _ResetRecorder(_Recorder):
    """The fake, recording also which map a reset got (its first cell)."""

    def reset(self, initial: Pose2, grid: OccupancyGrid, stamp: float = 0.0) -> None:
        self.calls.append(("reset", initial.x))
        self.calls.append(("reset_map", float(grid.prob[0, 0])))


def test_a_logged_reset_comes_after_the_steps_estimate_and_before_its_map_update() -> None:
    """The relocalize recovery's order: the step's localize, then reset(pose, map in use, t) and the estimate the
    step logs; the replan's map update after it. The map in use is the one updated at an earlier step."""
    maps = [OccupancyGrid(np.full((4, 4), v, np.float32), 0.5, (0.0, 0.0)) for v in (0.0, 1.0, 0.5)]
    stamps = [0.0, 0.05, 0.1]
    inputs = ReplayInputs(
        start=Pose2(7.0, 0.0, 0.0),
        refined=maps[0],
        updates=((0.05, maps[1]), (0.1, maps[2])),
        odometry=tuple(Odometry(s, Pose2(0.0, 0.0, 0.0), 0.0, 0.0) for s in stamps),
        step_times=np.array(stamps),
        scans={},
        truth=np.zeros((3, 3)),
        resets={0.1: LoggedReset(Pose2(9.0, 0.0, 0.0), (0.0, 0.0, 0.0))},
    )
    fake = _ResetRecorder()
    replay(fake, inputs)  # type: ignore[arg-type]
    assert fake.calls[-6:] == [
        ("predict", 0.1),
        ("estimate", 0.1),
        ("reset", 9.0),
        ("reset_map", 1.0),
        ("estimate", 0.1),
        ("update_map", 0.5),
    ]


def test_a_reset_without_a_logged_pose_is_the_estimate_moved_by_the_shift() -> None:
    """Logs from before the event carried its pose: the reset pose is the step's estimate plus the shift."""
    old = LoggedReset(None, (0.5, -0.25, 0.5))
    assert old.pose_from(Pose2(1.0, 2.0, 3.0)) == Pose2(1.5, 1.75, float(wrap_angle(3.5)))
    assert LoggedReset(Pose2(4.0, 5.0, 0.1), (0.5, -0.25, 0.5)).pose_from(Pose2(1.0, 2.0, 3.0)) == Pose2(
        4.0, 5.0, 0.1
    )


@pytest.fixture(scope="module")
def relocalized_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """12 s of the kidnap fault with the robust stack and the particle filter: carried off at 10 s, the
    filter is re-localized by the stack itself (event relocalized)."""
    path = tmp_path_factory.mktemp("reloc_reseed") / "kidnap_robust.mcap"
    overrides = ["stack=robust", "localizer.type=particle_filter", "time_limit=12"]
    run(load_scene("faults/kidnap", overrides), seed=0, log_path=path)
    return path


def test_replay_applies_the_runs_own_relocalizations(relocalized_run: Path) -> None:
    """The logged resets are made where the run made them: bit for bit over the whole run; skipping them
    (the replay of before) reproduces the run only up to the first reset."""
    log = read(relocalized_run)
    events = [e for e in log.events if e.kind == "relocalized"]
    assert events and all(len(e.data["pose"]) == 3 for e in events)
    result = relocalize(log)
    assert result.identical and len(result.replay.t) == len(log.pose_estimate) > 200
    scene = logged_scene(log)
    inputs = ReplayInputs.from_log(log)
    assert sorted(inputs.resets) == [e.stamp for e in events]
    build = lambda: scene.build("localizer", robot=logged_robot(log), seed=logged_seed(log))  # noqa: E731
    skipped = replay(build(), dataclasses.replace(inputs, resets={}))
    assert not reproduces(log, skipped)
    first = int(np.searchsorted(skipped.t, events[0].stamp))
    assert np.array_equal(skipped.xyt[:first], result.replay.xyt[:first])
    assert skipped.position_error[first:].max() > 1.0  # without the reset the filter stays lost


def test_gridnav_replay_of_a_relocalized_run_is_identical(
    relocalized_run: Path, capsys: pytest.CaptureFixture
) -> None:
    assert cli.main(["replay", str(relocalized_run)]) == 0
    assert "identical to the log" in capsys.readouterr().out
    assert cli.main(["relocalize", str(relocalized_run), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["identical_to_recorded"] is True


def test_error_stats_against_a_direct_computation() -> None:
    pos = np.array([0.1, 0.2, 0.3, 0.4])
    s = ErrorStats.of(pos, -pos)
    assert s.position_rms == pytest.approx(math.sqrt(0.075))
    assert s.position_max == 0.4 and s.heading_max == 0.4
    assert s.position_p95 == pytest.approx(0.385)
    assert ErrorStats.of(np.zeros(0), np.zeros(0)).n == 0


@pytest.mark.parametrize(
    "sets", [["localizer.model=paper_hits"], ["localizer.preset=degraded"]], ids=["paper_hits", "degraded"]
)
def test_replay_reproduces_the_filter_regimes_exactly(
    sets: list[str], tmp_path_factory: pytest.TempPathFactory
) -> None:
    path = tmp_path_factory.mktemp("regime") / "run.mcap"
    run(load_scene("scene1", ["time_limit=6", *sets]), seed=2, log_path=path)
    log = read(path)
    result = relocalize(log)
    assert len(result.replay.t) == len(log.pose_estimate) > 100
    assert result.identical
    assert result.replay.stats.position_rms > 0.005  # the filter's own error, not the truth


@pytest.mark.parametrize(
    "sets",
    [
        ["localizer.type=noisy", "localizer.level=0.2", "localizer.jump_rate=0.05"],
        ["localizer.type=noisy_white", "localizer.level=0.2"],
    ],
    ids=["noisy", "noisy_white"],
)
def test_replay_of_the_error_models_is_bit_for_bit(
    sets: list[str], tmp_path_factory: pytest.TempPathFactory
) -> None:
    """The error models add their error to the TRUE pose; the log holds the exact true heading beside the
    quaternion (/localization/error's true_heading), so the replay shows them the same floats and every
    estimate and covariance replays bit for bit."""
    path = tmp_path_factory.mktemp("noisy") / "run.mcap"
    run(load_scene("scene1", ["time_limit=6", *sets]), seed=2, log_path=path)
    log = read(path)
    assert np.isfinite(log.localization_error.true_heading).all()
    result = relocalize(log)
    est = log.pose_estimate.xyt
    assert len(result.replay.t) == len(est) > 100
    assert np.array_equal(result.replay.xyt[:, :2], est[:, :2])
    assert np.array_equal(result.replay.covariance, log.covariance.covariance)
    assert np.array_equal(as_logged_heading(result.replay.xyt[:, 2]), est[:, 2])
    assert result.identical
    assert result.replay.stats.position_rms > 0.05  # the model's error (level 0.2 m), not the truth
