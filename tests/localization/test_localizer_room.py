"""The localizers' test room itself (tests/helpers/localizer_room.py): the route keeps its clearance and
the drifting odometry really drifts."""

from __future__ import annotations

import numpy as np
from helpers.localizer_room import ROUTE, drifting_odometry, room, route_poses


def test_route_keeps_half_a_metre_of_clearance() -> None:
    grid = room()
    xy = np.array([[p.x, p.y] for p in route_poses(ROUTE)])
    assert grid.clearance_at(xy).min() >= 0.45  # cell-centre distances: 0.5 m up to half a cell


def test_odometry_drifts_away_from_the_truth() -> None:
    truth = route_poses(ROUTE)
    odom = drifting_odometry(truth, np.random.default_rng(0))
    start = truth[0]
    end_in_map = start.compose(odom[-1].pose)
    assert len(odom) == len(truth)
    assert end_in_map.distance_to(truth[-1]) > 0.3
