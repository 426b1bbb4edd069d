"""The wait_for_start recovery (move_base's planner_patience): a start that the estimate puts inside the
planner's margin is retried, standing still, instead of ending the run at once (recovery.WaitForStart)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.interfaces import Estimate
from gridnav_bullet.localization.baselines import TruthLocalizer
from gridnav_bullet.recording import read
from gridnav_bullet.run.runner import run
from gridnav_bullet.scene import load_scene
from gridnav_bullet.stack.recovery import WaitForStartParams

#: scene1's start is (1.2, 1.2); this offset puts the estimate 0.15 m from the west wall's face
OFFSET = (-0.9, 0.0)


class OffsetUntil(TruthLocalizer):
    """The true pose, shifted by OFFSET until ``free_at`` (s; math.inf: for ever)."""

    def __init__(self, free_at: float) -> None:
        super().__init__()
        self.free_at = free_at

    def estimate(self) -> Estimate:
        est = replace(super().estimate(), covariance=np.diag([1e-4, 1e-4, 1e-4]))
        if est.stamp >= self.free_at - 1e-9:
            return est
        p = est.pose
        return replace(est, pose=Pose2(p.x + OFFSET[0], p.y + OFFSET[1], p.theta))


def run_with(tmp: Path, free_at: float, **overrides: object):
    scene = load_scene("scene1", {"stack": "baseline", "time_limit": 30.0, **overrides})
    result = run(scene, log_path=tmp / "run.mcap", components={"localizer": OffsetUntil(free_at)})
    return result, read(result.log_path)


def event_times(log, kind: str) -> list[float]:
    return [e.stamp for e in log.events if e.kind == kind]


def test_a_start_blocked_by_the_estimate_is_retried_until_it_is_free(tmp_path: Path) -> None:
    result, log = run_with(tmp_path, free_at=1.0)
    assert result.outcome == "reached"
    assert event_times(log, "plan_retry") == [0.0]
    (done,) = [e for e in log.events if e.kind == "plan_retry_done"]
    assert done.stamp == pytest.approx(1.0, abs=1e-6)
    period = WaitForStartParams().period
    assert done.data["attempts"] == round(1.0 / period)  # attempts at 0, 0.25, 0.5, 0.75 failed
    assert event_times(log, "plan") == [pytest.approx(1.0, abs=1e-6)]
    # the robot stood still while it waited
    waiting = log.pose_true.t < 1.0 - 1e-9
    assert waiting.sum() >= 19
    moved = np.hypot(*(log.pose_true.xyt[waiting, :2] - log.pose_true.xyt[0, :2]).T)
    assert moved.max() < 0.005
    assert np.all(log.cmd.v[log.cmd.t < 1.0 - 1e-9] == 0.0)


def test_a_start_that_stays_blocked_ends_no_path_after_the_patience(tmp_path: Path) -> None:
    result, log = run_with(tmp_path, free_at=math.inf, **{"recovery.wait_for_start.patience": 2.0})
    assert result.outcome == "no_path"
    assert "StartBlocked" in result.reason
    assert "still blocked after 2.00 s" in result.reason
    assert result.metrics.sim_time == pytest.approx(2.0, abs=0.06)
    assert event_times(log, "plan_retry") == [0.0]
    assert not event_times(log, "plan")
    assert log.outcome is not None and log.outcome["outcome"] == "no_path"


def test_without_the_wait_the_run_ends_at_the_first_blocked_start(tmp_path: Path) -> None:
    result, log = run_with(tmp_path, free_at=1.0, **{"recovery.wait_for_start": False})
    assert result.outcome == "no_path"
    assert "waiting" not in result.reason
    assert result.metrics.sim_time < 0.06
    assert not event_times(log, "plan_retry")


@pytest.mark.parametrize("bad", [-1.0, 0.0, float("nan"), "soon"])
def test_the_patience_is_validated(bad: object) -> None:
    with pytest.raises(BadInput, match="recovery.wait_for_start.patience"):
        load_scene("scene1", {"recovery.wait_for_start.patience": bad})


def test_the_scene_key_planner_patience_points_to_the_recovery() -> None:
    with pytest.raises(BadInput, match="wait_for_start") as err:
        load_scene("scene1", {"planner_patience": 2.0})
    assert err.value.field == "planner_patience"
