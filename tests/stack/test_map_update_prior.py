"""The working map with ``free_prior_after`` (the robust stack's): prior obstacles the lidar sees through in
that many updates are freed (an outdated map's moved or removed furniture), the faces of real obstacles are
not, even through a poor estimate, and a moved box is mapped where it stands once its phantom is gone."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.map_room import BOUNDS, BOX, INRADIUS, POSE, PRIOR, RES, WALLS, WITH_BOX, scan

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import rasterize_rects
from gridnav_bullet.stack.map_update import WorkingMap

#: the box 0.4 m to the left of where the prior map holds it (an outdated map's furniture)
MOVED = (BOX[0], BOX[1] + 0.4, BOX[2], BOX[3] + 0.4)
WITH_MOVED = rasterize_rects([*WALLS, MOVED], RES, BOUNDS)


def cells_of(rect: tuple[float, float, float, float]) -> np.ndarray:
    """(rows, cols) bool: the cells of ``rect`` alone."""
    return rasterize_rects([rect], RES, BOUNDS).occupied()


def test_a_box_the_world_no_longer_has_is_freed_after_the_given_number_of_updates() -> None:
    wm = WorkingMap(WITH_BOX, INRADIUS, free_prior_after=2)
    empty = scan(PRIOR)  # the world without the box
    first = wm.update(empty, POSE, position_std=0.0)
    assert first.prior_freed == 0 and not wm.prior_freed.any()  # seen through once: kept
    second = wm.update(empty, POSE, position_std=0.0)
    box = cells_of(BOX)
    assert second.prior_freed == int(box.sum())  # every cell of the box: the beams crossed all of it
    np.testing.assert_array_equal(wm.prior_freed, box)
    np.testing.assert_array_equal(wm.grid.occupied(), PRIOR.occupied())  # the walls all kept
    np.testing.assert_array_equal(wm.base.occupied(), PRIOR.occupied())


def test_without_free_prior_after_the_prior_is_kept_whatever_the_scans_see() -> None:
    wm = WorkingMap(WITH_BOX, INRADIUS)
    for _ in range(4):
        assert wm.update(scan(PRIOR), POSE, position_std=0.0).prior_freed == 0
    np.testing.assert_array_equal(wm.grid.prob, WITH_BOX.prob)


def test_a_moved_box_is_mapped_where_it_stands_once_its_phantom_is_freed() -> None:
    """Kept, the phantom blocks the floor below the real box for good. With two updates the phantom's part
    away from the real box is freed, and the real face is mapped: each of its points lies in or within the
    re-observation tolerance of an occupied cell (the part of the phantom its end points protect, or the
    points the update added), so no gap opens where the box stands."""
    kept = WorkingMap(WITH_BOX, INRADIUS)
    for _ in range(3):
        kept.update(scan(WITH_MOVED), POSE, position_std=0.1)
    real_face = np.stack([np.full(13, MOVED[0]), np.linspace(MOVED[1], MOVED[3], 13)], axis=1)
    wm = WorkingMap(WITH_BOX, INRADIUS, free_prior_after=2)
    for _ in range(3):
        wm.update(scan(WITH_MOVED), POSE, position_std=0.1)
    phantom_low = cells_of((BOX[0], BOX[1], BOX[2], MOVED[1] - 0.3))  # 0.3 m and more from the real box
    assert phantom_low.any() and kept.grid.occupied()[phantom_low].all()
    assert not wm.grid.occupied()[phantom_low].any()  # the phantom's free part is gone
    assert (wm.grid.clearance_at(real_face) <= 0.3).all()  # the real face is mapped
    assert wm.grid.occupied()[wm.added].all() and wm.added.any()  # partly by the points the update added
    assert (wm.grid.occupied() | ~PRIOR.occupied()).all()  # no wall cell freed


@pytest.mark.parametrize("error", [Pose2(0.0, 0.0, 0.05), Pose2(0.15, 0.0, 0.0), Pose2(0.0, -0.12, 0.03)])
def test_walls_seen_through_a_poor_estimate_are_not_eroded(error: Pose2) -> None:
    """The scan of the room placed from an estimate off by a few degrees or 0.12-0.15 m: its beams cross the
    walls' faces where the walls seem to stand elsewhere, but their own end points lie beside those faces."""
    truth = scan(PRIOR)
    wrong = Pose2(POSE.x + error.x, POSE.y + error.y, POSE.theta + error.theta)
    wm = WorkingMap(PRIOR, INRADIUS, free_prior_after=1)
    for _ in range(3):
        assert wm.update(truth, wrong, position_std=0.1).prior_freed == 0
    assert (wm.grid.occupied() | ~PRIOR.occupied()).all()


def test_an_end_point_beside_a_counted_cell_starts_its_count_again() -> None:
    wm = WorkingMap(WITH_BOX, INRADIUS, free_prior_after=2)
    wm.update(scan(PRIOR), POSE, position_std=0.0)  # the box seen through once
    wm.update(scan(WITH_BOX), POSE, position_std=0.0)  # back again: its face re-observed, counts reset
    done = wm.update(scan(PRIOR), POSE, position_std=0.0)  # seen through once more: not yet twice in a row
    face = cells_of((BOX[0], BOX[1], BOX[0] + 0.1, BOX[3]))
    assert not wm.prior_freed[face].any()
    assert done.prior_freed < int(cells_of(BOX).sum())


def test_clearing_the_added_cells_keeps_the_freed_prior_cells_free() -> None:
    wm = WorkingMap(WITH_BOX, INRADIUS, free_prior_after=1)
    wm.update(scan(PRIOR), POSE, position_std=0.0)
    freed = wm.prior_freed.copy()
    assert freed.any()
    wm.clear(scan(PRIOR), POSE, position_std=0.0, within=1.0)
    assert not wm.grid.occupied()[freed].any()


def test_a_negative_count_is_refused() -> None:
    with pytest.raises(ValueError, match="free_prior_after"):
        WorkingMap(PRIOR, INRADIUS, free_prior_after=-1)


def test_the_points_that_held_a_stop_are_mapped_though_they_reobserve_a_known_obstacle() -> None:
    """The box stands 0.2 m nearer than the prior map says: its face re-observes the box's cells within the
    tolerance (0.3 m at std 0.1), so the scan alone adds nothing; the points of its face that held a safety
    stop are added where they stand."""
    nearer = (BOX[0] - 0.2, BOX[1], BOX[2] - 0.2, BOX[3])
    world = rasterize_rects([*WALLS, nearer], RES, BOUNDS)
    face_y = np.linspace(BOX[1] + 0.05, BOX[3] - 0.05, 7)
    held = np.stack([np.full(7, nearer[0] - POSE.x + 0.01), face_y - POSE.y], axis=1)  # base_link
    alone = WorkingMap(WITH_BOX, INRADIUS)
    assert alone.update(scan(world), POSE, position_std=0.1).points == 0
    wm = WorkingMap(WITH_BOX, INRADIUS)
    done = wm.update(scan(world), POSE, position_std=0.1, held=held)
    assert done.points == 7
    at = held + [POSE.x, POSE.y]
    assert (wm.grid.clearance_at(at) == 0.0).all() and wm.added.sum() == 7
