"""A kinematic toy world for the Navigator (no pybullet, no log, no matplotlib): a 6 x 4 m room, a stack
built from a preset, and the caller's loop of stack/navigator.py's docstring with a unicycle for the robot
and a ray-cast lidar. Used by tests/stack/test_navigator.py and tests/stack/test_robust_reseed.py."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid, rasterize_rects
from gridnav_bullet.interfaces import ComponentContext, Odometry, RobotGeometry
from gridnav_bullet.localization.raycast import synthesize_scan
from gridnav_bullet.registry import create
from gridnav_bullet.scene import STACKS, component_rng
from gridnav_bullet.stack.navigator import Navigator, NavigatorParams, NavStep
from gridnav_bullet.stack.recovery_list import parse_list, settings

GEOMETRY = RobotGeometry()
#: the room's four walls (x0, y0, x1, y1 in m)
ROOM = [(0.0, 0.0, 6.0, 0.1), (0.0, 3.9, 6.0, 4.0), (0.0, 0.0, 0.1, 4.0), (5.9, 0.0, 6.0, 4.0)]
START, GOAL = Pose2(1.0, 1.0, 0.0), Pose2(5.0, 3.0, 0.0)
#: the control period (s) and the control steps per scan
DT, SCAN_EVERY = 0.05, 2
BEAMS = np.linspace(-math.pi, math.pi, 180, endpoint=False)
#: the recoveries of the navigators these tests build: the paper's list without the wait on a blocked start
RECOVERY: list[Any] = ["replan", "safety_replan", "backup"]


def room_grid(rects: list[tuple[float, float, float, float]] = ROOM) -> OccupancyGrid:
    """The 6 x 4 m room (or other ``rects``) rasterized at 0.05 m."""
    return rasterize_rects(rects, 0.05, (0.0, 0.0, 6.0, 4.0))


def build_stack(stack: str, localizer: dict[str, Any]) -> dict[str, Any]:
    """The localizer, planner, controller and refiner of preset ``stack`` with ``localizer`` as its
    localizer section, each with the run seed 0's component stream."""
    section = {**STACKS[stack], "localizer": localizer}
    entries = parse_list(STACKS[stack]["recovery"])  # with the parameters the stack's recoveries set
    return {
        kind: create(
            kind,
            {**section[kind], **settings(entries, kind)},
            ComponentContext(rng=component_rng(0, kind), robot=GEOMETRY),
        )
        for kind in ("localizer", "planner", "controller", "refiner")
    }


def make_navigator(
    comps: dict[str, Any], recovery: list[Any] = RECOVERY, register_map_updates: bool = False, **kw: Any
) -> Navigator:
    """A Navigator of ``comps`` heading for GOAL (tolerance 0.3 m, no safety monitor) with the recovery list
    ``recovery``; ``kw`` overrides."""
    args: dict[str, Any] = dict(
        geometry=GEOMETRY,
        goal=GOAL,
        goal_tolerance=0.3,
        safety=None,
        braking=2.0,
        control_period=DT,
        scan_period=DT * SCAN_EVERY,
        params=NavigatorParams(parse_list(recovery), register_map_updates),
    )
    args.update(kw)
    return Navigator(comps["localizer"], comps["planner"], comps["controller"], comps["refiner"], **args)


def drive(
    nav: Navigator, world: Any, steps: int = 1200, prior: OccupancyGrid | None = None
) -> tuple[list[NavStep], Pose2]:
    """The caller's loop of the module docstring, with a unicycle for the robot and a ray-cast lidar:
    from START until a decision or ``steps`` control steps, the robot given ``prior`` (default: the world
    itself). Returns the steps and the true final pose."""
    truth = START
    nav.reset(truth, world if prior is None else prior)
    odom_pose = Pose2(0.0, 0.0, 0.0)
    out: list[NavStep] = []
    v = w = 0.0
    for k in range(steps):
        t = k * DT
        scan = synthesize_scan(world, truth, BEAMS, range_max=8.0, stamp=t) if k % SCAN_EVERY == 0 else None
        step = nav.step(Odometry(t, odom_pose, v, w), scan, t, truth=truth)
        out.append(step)
        if step.command is not None:
            v, w = step.command.v, step.command.omega
        if step.decision is not None:
            break
        move = Pose2(v * DT * math.cos(w * DT / 2), v * DT * math.sin(w * DT / 2), w * DT)
        truth, odom_pose = truth.compose(move), odom_pose.compose(move)
        if step.state == "stopping":
            out.append(nav.replan())
            if out[-1].decision is not None:
                break
    return out, truth
