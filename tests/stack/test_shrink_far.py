"""The robust stack's ``shrink_far`` recovery: a first plan that finds no path because a gap beyond the
lidar's sure reach is too narrow on the prior map (its wall held 0.45 m into the gap) plans again with the
far obstacles shrunk by a cell; near the gap the replan's scan frees the prior's phantom
(``free_prior_after``) and the robot drives through the real, wider gap. Near obstacles are never shrunk,
and thin walls keep their width."""

from __future__ import annotations

import numpy as np
from helpers.navigator import GOAL, ROOM, START, build_stack, drive, make_navigator, room_grid

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.stack.navigator import Decision, NavigatorParams
from gridnav_bullet.stack.recovery import shrunk_beyond
from gridnav_bullet.stack.recovery_list import parse_list

#: a wall across the room, 0.25 m thick at x = 4.45-4.7, with a gap around y = 2.8-3.0: 0.9 m wide in the
#: world, 0.45 m on the prior (the wall's upper part held 0.45 m low); the body needs 2 x 0.3 m
WALL_X = (4.45, 4.7)
WORLD = room_grid([*ROOM, (WALL_X[0], 0.1, WALL_X[1], 2.55), (WALL_X[0], 3.45, WALL_X[1], 3.9)])
PRIOR = room_grid([*ROOM, (WALL_X[0], 0.1, WALL_X[1], 2.55), (WALL_X[0], 3.0, WALL_X[1], 3.9)])
RECOVERY = ["replan", "clear_map", "safety_replan", "backup"]


def run(recovery: list[str]) -> tuple[list, Pose2]:
    params = NavigatorParams(parse_list(recovery), False, free_prior_after=1)
    nav = make_navigator(build_stack("robust", {"type": "truth"}), recovery, params=params)
    return drive(nav, WORLD, prior=PRIOR)


def test_the_far_gap_a_cell_too_narrow_is_planned_through_and_driven() -> None:
    assert np.hypot(WALL_X[0] - START.x, 2.8 - START.y) > 3.5  # the gap lies beyond the reach
    plain, _ = run(RECOVERY)
    assert len(plain) == 1 and plain[0].decision is not None and plain[0].decision.outcome == "no_path"
    steps, truth = run([*RECOVERY, "shrink_far"])
    assert [e.kind for e in steps[0].events][:3] == ["no_path", "far_shrunk", "plan"]
    freed = [e.data.get("prior_freed", 0) for s in steps for e in s.events if e.kind == "map_updated"]
    assert freed and freed[0] > 0  # the replan in front of the gap frees the prior's phantom
    assert steps[-1].decision == Decision("arrived") and truth.distance_to(GOAL) <= 0.3


def test_only_obstacles_beyond_the_reach_are_shrunk_and_thin_ones_keep_every_cell() -> None:
    centre = Pose2(1.0, 1.0, 0.0)
    shrunk = shrunk_beyond(PRIOR, centre, reach=3.5)
    assert shrunk is not None
    occ, now = PRIOR.occupied(), shrunk.occupied()
    assert (now <= occ).all()  # only freed
    rows, cols = np.nonzero(occ & ~now)
    xy = PRIOR.cell_to_world(np.stack([rows, cols], axis=-1))
    assert len(xy) and (np.hypot(xy[:, 0] - centre.x, xy[:, 1] - centre.y) > 3.5).all()
    # the 0.25 m wall loses a cell on each face; a 0.1 m wall (two cells) keeps its width
    row = PRIOR.world_to_cell(np.array([4.6, 1.5]))[0]
    c0, c1 = (PRIOR.world_to_cell(np.array([x, 1.5]))[1] for x in (4.3, 4.9))
    assert occ[row, c0:c1].sum() - now[row, c0:c1].sum() == 2
    thin = room_grid([*ROOM, (4.5, 1.0, 4.6, 3.0)])
    moved = shrunk_beyond(thin, centre, reach=3.0)
    assert moved is not None  # the room's walls at the map's border lose their inner cell
    (r0, c0), (r1, c1) = (thin.world_to_cell(np.array(xy)) for xy in ((4.3, 0.5), (4.9, 3.5)))
    was, now = thin.occupied()[r0:r1, c0:c1], moved.occupied()[r0:r1, c0:c1]
    rows = np.nonzero(was.any(axis=1))[0]
    np.testing.assert_array_equal(now[rows[1:-1]], was[rows[1:-1]])  # its whole width, all along
    assert not now[rows[[0, -1]]].any()  # only its two ends shorten by a cell
    assert shrunk_beyond(PRIOR, centre, reach=100.0) is None  # nothing that far
