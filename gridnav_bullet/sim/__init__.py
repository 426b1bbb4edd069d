"""The pybullet simulation: world, robot and lidar, one run's session, and the scheduled events and faults.

:mod:`.world` (floor, walls, obstacles, clock), :mod:`.robot` (URDF, drive, wheel odometry, ground truth),
:mod:`.lidar`; :mod:`.session` (the simulated side of one run), :mod:`.events` and :mod:`.faults` (what a
scene schedules). Only :meth:`World.step` advances physics."""

from . import _quiet  # noqa: F401  (must come first: imports pybullet without its banner)
from .lidar import Lidar, LidarFaults, LidarParams, beam_angles
from .robot import DEFAULT_URDF, DriveParams, Robot
from .world import ObstacleOverlap, World, WorldParams

__all__ = [
    "DEFAULT_URDF",
    "DriveParams",
    "Lidar",
    "LidarFaults",
    "LidarParams",
    "ObstacleOverlap",
    "Robot",
    "World",
    "WorldParams",
    "beam_angles",
]
