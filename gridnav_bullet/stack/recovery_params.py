"""The parameters of the recoveries (:mod:`gridnav_bullet.stack.recovery`): one frozen dataclass per
recovery, its defaults and bounds; ``RECOVERY_PARAMS`` there maps each recovery's name to its class."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..params import require

# ----------------------------------------------------------------------------------------------------------
# Parameters
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class NoParams:
    """A recovery without parameters of its own."""


@dataclass(frozen=True)
class StartSnapParams:
    """sigmas (1): the snapped start lies within this many of the estimate's position std of the blocked one."""

    sigmas: float = 2.0

    def __post_init__(self) -> None:
        require(self.sigmas > 0.0, "sigmas", "must be positive")


@dataclass(frozen=True)
class WaitForStartParams:
    """patience (s): how long a blocked start is waited on (move_base's planner_patience, for the start
    only). period (s): one plan attempt every this long while waiting."""

    patience: float = 5.0
    period: float = 0.25

    def __post_init__(self) -> None:
        require(self.patience > 0.0, "patience", "must be positive (s; to not wait, leave the recovery out)")
        require(self.period > 0.0, "period", "must be positive (s)")


@dataclass(frozen=True)
class ReplanParams:
    """max_replans (1): more replans than this over a run end it as stuck, whatever the controller's bounds."""

    max_replans: int = 60

    def __post_init__(self) -> None:
        require(self.max_replans >= 1, "max_replans", "must be >= 1")


@dataclass(frozen=True)
class ClearMapParams:
    """keep_within (m): one clearing per value, in order, each keeping the newest scan's end points within
    that distance of the robot (0: the prior map alone), until a plan is found."""

    keep_within: tuple[float, ...] = (1.0, 0.0)

    def __post_init__(self) -> None:
        require(len(self.keep_within) >= 1, "keep_within", "needs at least one distance")
        require(all(d >= 0.0 for d in self.keep_within), "keep_within", "each must be >= 0 (m)")


@dataclass(frozen=True)
class ShrinkFarParams:
    """reach (m): obstacles of the planning map farther than this from the plan's start are shrunk by a cell
    (about the lidar's sure reach)."""

    reach: float = 3.5

    def __post_init__(self) -> None:
        require(math.isfinite(self.reach) and self.reach > 0.0, "reach", "must be positive (m)")


@dataclass(frozen=True)
class SafetyReplanParams:
    """after (s): a safety stop held this long (with a usable recent scan, the robot localized) becomes a stop
    for a replan: a static obstacle is gone around instead of waited for (a moving one has usually passed)."""

    after: float = 3.0

    def __post_init__(self) -> None:
        require(self.after >= 0.0, "after", "must be >= 0 (s)")


@dataclass(frozen=True)
class LostDriveParams:
    """distance (m): how far (odometry, straight line from where it was lost) the controller drives on its
    odometry track while the localizer is lost; beyond it, the controller's own stop and wait."""

    distance: float = 3.0

    def __post_init__(self) -> None:
        require(self.distance > 0.0, "distance", "must be positive (m)")


@dataclass(frozen=True)
class RelocalizeParams:
    """disagree (m): the estimate and the odometry track disagree when they are farther apart than this and
    than sigmas position std of the estimate. sigmas (1): see disagree. jump (m): farther apart than this (the
    wide match's reach) is a divergence, acted on at once; without a good match the localizer is reset on the
    track itself. min_shift (m): a good match resets the localizer only this far or farther from its estimate
    (nearer, the estimate is kept). period (s): at most one wide match this often (a jump: at once)."""

    disagree: float = 0.5
    sigmas: float = 3.0
    jump: float = 1.5
    min_shift: float = 0.25
    period: float = 1.0

    def __post_init__(self) -> None:
        for name in ("disagree", "sigmas", "jump", "min_shift", "period"):
            require(getattr(self, name) >= 0.0, name, "must be >= 0")
