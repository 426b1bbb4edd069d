"""The working map of a run (map_update.py): a new obstacle is added, a known wall seen through a poor
estimate is not, an added obstacle that went away is freed by the beams that now pass through it, the
robot's own disc is freed, and the prior map's obstacles are never freed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers.map_room import BOX, INRADIUS, POSE, PRIOR, RES, WITH_BOX, scan

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.stack.map_update import REOBSERVED_MAX, WorkingMap, reobserved_tolerance


def added_centres(wm: WorkingMap) -> np.ndarray:
    return wm.grid.cell_to_world(np.argwhere(wm.added))


def near_box(xy: np.ndarray, slack: float) -> np.ndarray:
    x0, y0, x1, y1 = BOX
    return (
        (xy[:, 0] > x0 - slack) & (xy[:, 0] < x1 + slack) & (xy[:, 1] > y0 - slack) & (xy[:, 1] < y1 + slack)
    )


def test_a_new_obstacle_is_added_and_the_known_walls_are_not() -> None:
    wm = WorkingMap(PRIOR, INRADIUS)
    done = wm.update(scan(WITH_BOX), POSE, position_std=0.0)
    assert done.points > 10 and done.cleared == 0
    centres = added_centres(wm)
    assert len(centres) > 5 and near_box(centres, RES).all()  # the box's face, nothing else
    assert wm.grid.occupied()[wm.added].all()
    assert (wm.grid.occupied() | ~PRIOR.occupied()).all()  # every prior obstacle is still there


def test_a_wall_seen_through_a_poor_estimate_is_reobserved_within_the_widened_tolerance() -> None:
    """Placed from an estimate 0.15 m off, the walls land 0.15 m beside themselves: with the estimate's
    std (0.1 m) the tolerance is 0.3 m and nothing is added; at std 0 (0.1 m) a phantom wall is."""
    truth_scan = scan(PRIOR)
    wrong = Pose2(POSE.x + 0.15, POSE.y, POSE.theta)
    assert reobserved_tolerance(0.1) == pytest.approx(0.3)
    assert reobserved_tolerance(10.0) == REOBSERVED_MAX
    honest = WorkingMap(PRIOR, INRADIUS)
    assert honest.update(truth_scan, wrong, position_std=0.1).points == 0
    overconfident = WorkingMap(PRIOR, INRADIUS)
    assert overconfident.update(truth_scan, wrong, position_std=0.0).points > 10


def test_an_added_obstacle_that_went_away_is_freed_by_the_beams_through_it() -> None:
    wm = WorkingMap(PRIOR, INRADIUS)
    wm.update(scan(WITH_BOX), POSE, position_std=0.0)
    before = int(wm.added.sum())
    done = wm.update(scan(PRIOR), POSE, position_std=0.0)  # the box has gone: the beams reach the wall
    assert done.cleared == before and not wm.added.any()
    np.testing.assert_array_equal(wm.grid.prob, PRIOR.prob)  # back to the prior, walls included


def test_beams_without_a_reading_free_nothing_and_no_return_beams_free_to_range_max() -> None:
    wm = WorkingMap(PRIOR, INRADIUS)
    wm.update(scan(WITH_BOX), POSE, position_std=0.0)
    before = wm.added.copy()
    gone = scan(PRIOR)  # the box has gone, but this scan's beams gave no reading (a blackout)
    blind = dataclasses.replace(gone, ranges=np.full_like(gone.ranges, np.nan))
    assert wm.clear_seen_through(blind, POSE, short=0.0) == 0
    np.testing.assert_array_equal(wm.added, before)
    open_space = dataclasses.replace(gone, ranges=np.full_like(gone.ranges, np.inf))  # free to range_max
    assert wm.clear_seen_through(open_space, POSE, short=0.0) == int(before.sum())


def test_a_surface_seen_again_is_not_eroded() -> None:
    wm = WorkingMap(PRIOR, INRADIUS)
    wm.update(scan(WITH_BOX), POSE, position_std=0.0)
    before = wm.added.copy()
    done = wm.update(scan(WITH_BOX), POSE, position_std=0.0)
    assert done.cleared == 0 and done.points == 0  # the same points re-observe the cells they made
    np.testing.assert_array_equal(wm.added, before)


def test_added_cells_under_the_robot_are_freed_and_the_others_kept() -> None:
    wm = WorkingMap(PRIOR, INRADIUS)
    wm.update(scan(WITH_BOX), POSE, position_std=0.0)
    centres = added_centres(wm)
    on_box = Pose2(BOX[0], BOX[1] + 0.1, 0.0)  # over the lower part of the box's face
    within = np.hypot(centres[:, 0] - on_box.x, centres[:, 1] - on_box.y) <= INRADIUS + RES
    assert within.any() and not within.all()
    assert wm.clear_footprint(on_box) == int(within.sum())
    assert int(wm.added.sum()) == int((~within).sum())
    assert wm.clear_footprint(Pose2(0.3, 0.3, 0.0)) == 0  # beside the prior's corner walls: nothing added
    assert (wm.grid.occupied() | ~PRIOR.occupied()).all()  # and the prior's walls are never freed


def test_added_is_read_only() -> None:
    wm = WorkingMap(PRIOR, INRADIUS)
    with pytest.raises(ValueError):
        wm.added[0, 0] = True
