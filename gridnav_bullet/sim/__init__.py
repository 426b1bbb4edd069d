"""The pybullet simulation: the world (floor, walls, obstacles, clock), the robot (URDF, drive, wheel
odometry, ground truth) and the lidar. Only :meth:`World.step` advances physics."""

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
