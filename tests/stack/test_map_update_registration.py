"""Map updates register the scan on the prior map before adding it (Navigator.registered): known walls seen
through a poor estimate do not come back as phantom walls, the new obstacle does get mapped."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid
from gridnav_bullet.interfaces import Estimate
from gridnav_bullet.localization.baselines import TruthLocalizer
from gridnav_bullet.recording import read
from gridnav_bullet.run.runner import run
from gridnav_bullet.scene import load_scene

SCENE = "scenes/faults/spawn_ahead.yaml"
#: the box the scene drops in front of the robot, and where
BOX = (8.0, 4.85, 8.5, 5.35)
TRIGGER = (7.3, 4.75)
OFFSET = (0.2, -0.2, 0.04)


class OffsetNearTheBox(TruthLocalizer):
    """The true pose until the robot is within 1.2 m of the box's trigger point, then off by OFFSET."""

    def __init__(self) -> None:
        super().__init__()
        self.off = False

    def observe_truth(self, pose: Pose2, stamp: float) -> None:
        super().observe_truth(pose, stamp)
        self.off = self.off or pose.distance_to(TRIGGER) < 1.2

    def estimate(self) -> Estimate:
        est = replace(super().estimate(), covariance=np.diag([0.02, 0.02, 0.002]))  # 0.14 m, 0.045 rad
        if not self.off:
            return est
        p = est.pose
        return replace(est, pose=Pose2(p.x + OFFSET[0], p.y + OFFSET[1], p.theta + OFFSET[2]))


def first_update(tmp: Path, register: bool):
    scene = load_scene(SCENE, {"time_limit": 60.0, "register_map_updates": register})
    result = run(scene, log_path=tmp / f"reg-{register}.mcap", components={"localizer": OffsetNearTheBox()})
    log = read(result.log_path)
    (_, refined), *_ = log.grids["/map/refined"]
    (t, updated), *_ = log.grids["/map/updated"]
    return log, t, refined, updated


def new_cells(refined: OccupancyGrid, updated: OccupancyGrid) -> np.ndarray:
    """(N, 2) centres of the cells the first update made occupied."""
    rc = np.argwhere(updated.occupied() & ~refined.occupied())
    return updated.cell_to_world(rc)


def distance_to_box(xy: np.ndarray) -> np.ndarray:
    dx = np.maximum.reduce([BOX[0] - xy[:, 0], np.zeros(len(xy)), xy[:, 0] - BOX[2]])
    dy = np.maximum.reduce([BOX[1] - xy[:, 1], np.zeros(len(xy)), xy[:, 1] - BOX[3]])
    return np.hypot(dx, dy)


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("registration")
    return {register: first_update(tmp, register) for register in (True, False)}


def test_the_update_is_registered_and_maps_the_box_where_it_is(runs) -> None:
    log, t, refined, updated = runs[True]
    (ev,) = [e for e in log.events if e.kind == "scan_registered" and abs(e.stamp - t) < 1e-6]
    dx, dy, dth = ev.data["shift"]
    assert (dx, dy, dth) == pytest.approx((-OFFSET[0], -OFFSET[1], -OFFSET[2]), abs=0.05)
    added = new_cells(refined, updated)
    near_box = distance_to_box(added) < 0.15
    assert near_box.sum() >= 5  # the box is mapped ...
    assert (~near_box).sum() <= 3  # ... and almost nothing else


def test_without_registration_the_same_update_adds_phantom_walls(runs) -> None:
    log, t, refined, updated = runs[False]
    assert not [e for e in log.events if e.kind == "scan_registered"]
    added = new_cells(refined, updated)
    phantom = distance_to_box(added) >= 0.15
    with_registration = new_cells(runs[True][2], runs[True][3])
    assert phantom.sum() >= 10
    assert phantom.sum() > 5 * max(1, int((distance_to_box(with_registration) >= 0.15).sum()))


def test_both_updates_are_made_at_the_same_moment_under_the_offset(runs) -> None:
    """The comparison is paired: the two runs are the same until their first update, which comes at the
    same simulated time, after the localizer went off by OFFSET (else neither test measures registration)."""
    log, t, _, _ = runs[False]
    assert t == runs[True][1]
    near = np.hypot(log.pose_true.xyt[:, 0] - TRIGGER[0], log.pose_true.xyt[:, 1] - TRIGGER[1]) < 1.2
    assert near.any(), "the robot never came near the box: the offset never started"
    assert t >= log.pose_true.t[np.argmax(near)]
