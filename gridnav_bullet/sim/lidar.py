"""A planar 2D lidar: one pybullet rayTestBatch per revolution, with range noise, dropouts and faults.

Frames: beams are cast in the horizontal plane ``mount_height`` m above the floor from the laser frame,
which is ``frame_offset`` (x, y, yaw) in base_link. Bearings are in the laser frame, ranges in metres,
``inf`` = no return within range_max (nothing there: free space), ``nan`` = no reading (a beam lost to a
dropout or a blackout, or a return inside range_min; see :class:`~gridnav_bullet.interfaces.Scan`). Rays are cast with the world's ray mask, so they never hit the robot or the floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from operator import itemgetter

import numpy as np

from ..errors import BadInput
from ..geometry import Pose2
from ..interfaces import Scan
from ..robot_params import LidarParams
from .robot import Robot
from .world import World

_HIT_FRACTION = itemgetter(2)


@dataclass(frozen=True)
class LidarFaults:
    """Injected faults. blackout: no beam gives a reading (all nan). dropout: an extra probability that a
    beam gives no reading (nan). spurious: probability that a beam returns a false short range, uniform between
    range_min and the true range (or range_max)."""

    blackout: bool = False
    dropout: float = 0.0
    spurious: float = 0.0


def beam_angles(count: int) -> np.ndarray:
    """(count,) bearings evenly spaced over [-pi, pi): -pi + k * 2 pi / count (rad)."""
    return -math.pi + np.arange(count) * (2.0 * math.pi / count)


class Lidar:
    """A lidar mounted on ``robot`` in ``world``; ``rng`` draws the beam count, noise, dropouts and faults."""

    def __init__(self, world: World, robot: Robot, params: LidarParams, rng: np.random.Generator) -> None:
        self.world = world
        self.robot = robot
        self.params = params
        self.faults = LidarFaults()
        self._rng = rng
        self._offset = Pose2(*params.frame_offset)

    def set_fault(
        self, *, blackout: bool | None = None, dropout: float | None = None, spurious: float | None = None
    ) -> None:
        """Change the injected faults; arguments left at None keep their current value."""
        f = self.faults
        dropout = f.dropout if dropout is None else float(dropout)
        spurious = f.spurious if spurious is None else float(spurious)
        for name, value in (("dropout", dropout), ("spurious", spurious)):
            if not 0.0 <= value <= 1.0:
                raise BadInput(None, f"lidar fault {name}", f"must be within [0, 1], got {value}")
        self.faults = LidarFaults(f.blackout if blackout is None else bool(blackout), dropout, spurious)

    # --- the scan, step by step ---------------------------------------------------------------------------
    def scan(self, stamp: float) -> Scan:
        """One revolution at the robot's current true pose. stamp: simulated time (s)."""
        p = self.params
        count = int(self._rng.integers(p.beams_min, p.beams_max + 1))
        angles = beam_angles(count)
        true_ranges = self.cast(self.laser_pose(), angles)
        ranges = self._corrupt(true_ranges)
        return Scan(stamp, angles, ranges, p.range_min, p.range_max, self._offset)

    @property
    def sensor_offset(self) -> Pose2:
        """The laser frame in base_link (frame_offset)."""
        return self._offset

    def laser_pose(self) -> Pose2:
        """The laser frame in map, from the robot's true pose."""
        return self.robot.true_pose().compose(self._offset)

    def ray_endpoints(self, laser: Pose2, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B, 3) ray starts (the laser origin) and (B, 3) ends range_max away, in map (m)."""
        p = self.params
        bearings = laser.theta + angles
        starts = np.empty((len(angles), 3))
        starts[:] = (laser.x, laser.y, p.mount_height)
        ends = starts.copy()
        ends[:, 0] += p.range_max * np.cos(bearings)
        ends[:, 1] += p.range_max * np.sin(bearings)
        return starts, ends

    def cast(self, laser: Pose2, angles: np.ndarray) -> np.ndarray:
        """(B,) exact ranges (m) from ``laser`` along ``angles`` (laser frame); inf = no return. ONE
        rayTestBatch call."""
        starts, ends = self.ray_endpoints(laser, angles)
        hits = self.world.client.rayTestBatch(
            starts, ends, numThreads=1, collisionFilterMask=self.world.ray_mask
        )
        fraction = np.fromiter(map(_HIT_FRACTION, hits), dtype=float, count=len(angles))
        # a miss reports fraction 1.0 and object -1; a hit exactly at range_max is indistinguishable from it
        ranges = fraction * self.params.range_max
        ranges[fraction >= 1.0] = np.inf
        return ranges

    def _corrupt(self, ranges: np.ndarray) -> np.ndarray:
        """Noise, the blind zone, dropouts and injected faults. A beam without a return stays inf (free to
        range_max); the blind zone, dropouts and a blackout give nan (no reading). Draws the same random
        numbers whatever the parameters, so changing a fault does not shift the rest of the run's random
        stream."""
        p, f = self.params, self.faults
        b = len(ranges)
        noise = self._rng.standard_normal(b) * p.noise_std
        lost = self._rng.random(b)
        fake = self._rng.random(b)
        fake_at = self._rng.random(b)
        out = np.where(np.isfinite(ranges), np.clip(ranges + noise, p.range_min, p.range_max), np.inf)
        out[ranges < p.range_min] = np.nan
        spurious = fake < f.spurious
        ceiling = np.minimum(ranges, p.range_max)
        out[spurious] = p.range_min + fake_at[spurious] * (ceiling[spurious] - p.range_min)
        p_lost = 1.0 - (1.0 - p.dropout) * (1.0 - f.dropout)
        out[lost < p_lost] = np.nan
        if f.blackout:
            out[:] = np.nan
        return out
