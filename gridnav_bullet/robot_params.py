"""The robot's parameters a scene sets, without the simulator: the drive (``robot.drive``: limits and the
wheel-odometry error model) and the lidar (``robot.lidar``). The navigation stack and an offline replay read
the drive's limits (speed, turn rate, braking) from here; the simulated robot and lidar
(:mod:`gridnav_bullet.sim`) take the rest. Nothing here imports pybullet."""

from __future__ import annotations

from dataclasses import dataclass

from .interfaces import RobotGeometry
from .params import require

# Effective track / URDF track, measured for urdf/diffbot.urdf on square drives at 0.5 to 2 rad/s
# (docs/simulation.md): 0.9999 to 1.0000. The implicit-cylinder wheels touch the floor at one point, so
# there is no measurable tyre scrub and the nominal track is the calibrated one.
CALIBRATED_TRACK_SCALE = 1.0


@dataclass(frozen=True)
class DriveParams:
    """Drive limits and the wheel-odometry error model.

    max_speed (m/s), max_omega (rad/s): command limits. max_accel (m/s^2), max_alpha (rad/s^2): how fast the
    wheel targets follow a new command. encoder_noise: std of a multiplicative error on each wheel's angle
    increment. slip: std of an extra multiplicative slip on each increment (odometry only). track_scale:
    effective track / URDF track used by the odometry (scrub calibration). left_joint, right_joint: URDF
    joint names of the wheels.
    """

    max_speed: float = 0.6
    max_omega: float = 2.0
    max_accel: float = 1.0
    max_alpha: float = 3.0
    encoder_noise: float = 0.0
    slip: float = 0.0
    track_scale: float = CALIBRATED_TRACK_SCALE
    left_joint: str = "left_wheel_joint"
    right_joint: str = "right_wheel_joint"

    def __post_init__(self) -> None:
        for name in ("max_speed", "max_omega", "max_accel", "max_alpha"):
            value = getattr(self, name)
            require(value > 0.0, name, f"must be positive, got {value}")
        require(
            0.0 <= self.encoder_noise < 0.5,
            "encoder_noise",
            f"must be within [0, 0.5), got {self.encoder_noise}",
        )
        require(0.0 <= self.slip < 0.5, "slip", f"must be within [0, 0.5), got {self.slip}")
        require(
            0.5 <= self.track_scale <= 2.0, "track_scale", f"must be within [0.5, 2], got {self.track_scale}"
        )
        require(self.left_joint != self.right_joint, "right_joint", "must differ from left_joint")


def robot_geometry(half_extent: tuple[float, float], drive: DriveParams) -> RobotGeometry:
    """What the components know of the body: its footprint (m, from the URDF) and the drive's limits."""
    return RobotGeometry(
        half_extent=half_extent,
        max_speed=drive.max_speed,
        max_omega=drive.max_omega,
        max_accel=drive.max_accel,
        max_alpha=drive.max_alpha,
    )


#: pybullet's largest usable rayTestBatch (a batch of 16384 returns nothing, without an error).
MAX_RAYS_PER_BATCH = 16383


@dataclass(frozen=True)
class LidarParams:
    """beams_min, beams_max: beams per revolution, drawn uniformly per scan (the paper: 120 to 140).
    range_min, range_max (m): returns closer than range_min are lost (blind zone: no reading, nan), nothing
    beyond range_max is seen (no return: inf). noise_std (m): Gaussian noise on each range. dropout:
    probability that a beam gives no reading (nan).
    rate (Hz): checked but not read (the scans follow the scene's rates.lidar). frame_offset: laser pose in base_link (x m,
    y m, yaw rad). mount_height (m): height of the scan plane above the floor."""

    beams_min: int = 120
    beams_max: int = 140
    range_min: float = 0.05
    range_max: float = 8.0
    noise_std: float = 0.01
    dropout: float = 0.0
    rate: float = 10.0
    frame_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_height: float = 0.3

    def __post_init__(self) -> None:
        require(self.beams_min >= 1, "beams_min", f"must be >= 1, got {self.beams_min}")
        require(
            self.beams_min <= self.beams_max <= MAX_RAYS_PER_BATCH,
            "beams_max",
            f"must be within [beams_min, {MAX_RAYS_PER_BATCH}], got {self.beams_max}",
        )
        require(self.range_min >= 0.0, "range_min", f"must be >= 0, got {self.range_min}")
        require(self.range_max > self.range_min, "range_max", f"must exceed range_min, got {self.range_max}")
        require(self.noise_std >= 0.0, "noise_std", f"must be >= 0, got {self.noise_std}")
        require(0.0 <= self.dropout <= 1.0, "dropout", f"must be within [0, 1], got {self.dropout}")
        require(self.rate > 0.0, "rate", f"must be positive, got {self.rate}")
        require(self.mount_height > 0.0, "mount_height", f"must be positive, got {self.mount_height}")
