"""The working map's test room: 6 x 4 m with a 0.15 m wall all round, rasterized at 0.05 m, with and
without a new box 1.5 m ahead of the robot, and a 360-beam scan ray-cast from the robot's pose. Used by
tests/stack/test_map_update.py and tests/stack/test_robust_arrive.py."""

from __future__ import annotations

import math

import numpy as np

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid, rasterize_rects
from gridnav_bullet.interfaces import Scan
from gridnav_bullet.localization.raycast import synthesize_scan

#: the room's walls (x0, y0, x1, y1 in m); the new box stands 1.5 m ahead of the robot
WALLS = [(0.0, 0.0, 6.0, 0.15), (0.0, 3.85, 6.0, 4.0), (0.0, 0.0, 0.15, 4.0), (5.85, 0.0, 6.0, 4.0)]
BOX = (3.0, 1.7, 3.4, 2.3)
BOUNDS = (0.0, 0.0, 6.0, 4.0)
RES = 0.05  # m per cell
PRIOR = rasterize_rects(WALLS, RES, BOUNDS)
WITH_BOX = rasterize_rects([*WALLS, BOX], RES, BOUNDS)
ANGLES = np.linspace(-math.pi, math.pi, 360, endpoint=False)
POSE = Pose2(1.5, 2.0, 0.0)
INRADIUS = 0.25  # m, the default body's half width


def scan(world: OccupancyGrid, pose: Pose2 = POSE) -> Scan:
    """The noise-free 360-beam scan of ``world`` from ``pose`` (range_max 8 m)."""
    return synthesize_scan(world, pose, ANGLES, range_max=8.0)
