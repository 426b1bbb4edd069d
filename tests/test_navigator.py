"""The Navigator: the whole stack behind one object, driven here by a kinematic toy world (no pybullet).

The behaviour of the Navigator inside real runs is held by the behaviour reference (sweeps/behaviour.yaml,
``gridnav diff``) and by every run test; these tests hold its API: the call protocol, the states, the
decisions, and that it needs neither the simulator nor the log nor matplotlib.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from typing import Any

import numpy as np
import pytest

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import rasterize_rects
from gridnav_bullet.interfaces import (
    Command,
    ComponentContext,
    ControlOutput,
    Estimate,
    Odometry,
    PathNode,
    RobotGeometry,
    Scan,
    StartBlocked,
)
from gridnav_bullet.interfaces import Path as PlanPath
from gridnav_bullet.localization.raycast import synthesize_scan
from gridnav_bullet.navigator import Decision, Navigator, NavigatorParams, NavStep
from gridnav_bullet.recovery import WaitForStartParams
from gridnav_bullet.recovery_list import parse_list, settings
from gridnav_bullet.registry import create
from gridnav_bullet.scene import STACKS, component_rng

GEOMETRY = RobotGeometry()
ROOM = [(0.0, 0.0, 6.0, 0.1), (0.0, 3.9, 6.0, 4.0), (0.0, 0.0, 0.1, 4.0), (5.9, 0.0, 6.0, 4.0)]
START, GOAL = Pose2(1.0, 1.0, 0.0), Pose2(5.0, 3.0, 0.0)
DT, SCAN_EVERY = 0.05, 2
BEAMS = np.linspace(-math.pi, math.pi, 180, endpoint=False)


def _grid(rects: list[tuple[float, float, float, float]] = ROOM) -> Any:
    return rasterize_rects(rects, 0.05, (0.0, 0.0, 6.0, 4.0))


#: the recoveries of the navigators these tests build: the paper's list without the wait on a blocked start
RECOVERY: list[Any] = ["replan", "safety_replan", "backup"]


def _stack(stack: str, localizer: dict[str, Any]) -> dict[str, Any]:
    """A stack preset's components as its scene builds them (with the parameters its recoveries set)."""
    section = {**STACKS[stack], "localizer": localizer}
    entries = parse_list(STACKS[stack]["recovery"])
    return {
        kind: create(
            kind,
            {**section[kind], **settings(entries, kind)},
            ComponentContext(rng=component_rng(0, kind), robot=GEOMETRY),
        )
        for kind in ("localizer", "planner", "controller", "refiner")
    }


def _navigator(
    comps: dict[str, Any], recovery: list[Any] = RECOVERY, register_map_updates: bool = False, **kw: Any
) -> Navigator:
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


def drive(nav: Navigator, world: Any, steps: int = 1200) -> tuple[list[NavStep], Pose2]:
    """The caller's loop of the module docstring, with a unicycle for the robot and a ray-cast lidar."""
    truth = START
    nav.reset(truth, world)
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
    return out, truth


def test_the_paper_stack_drives_a_toy_world_to_the_goal_through_the_navigator() -> None:
    steps, truth = drive(_navigator(_stack("paper", {"type": "truth"})), _grid())
    last = steps[-1]
    assert last.decision == Decision("arrived") and last.state == "finished"
    assert truth.distance_to(GOAL) <= 0.3
    assert steps[0].plan is not None and [e.kind for e in steps[0].events][:1] == ["plan"]
    assert all(s.plan is None for s in steps[1:] if s.state == "following")  # a plan only when it changes
    assert {s.state for s in steps[:-1]} == {"following"}


def test_step_before_reset_is_refused() -> None:
    with pytest.raises(RuntimeError, match="reset"):
        _navigator(_stack("paper", {"type": "truth"})).step(Odometry(0.0, START, 0.0, 0.0), None, 0.0)


def test_a_navigator_runs_without_pybullet_mcap_or_matplotlib() -> None:
    code = textwrap.dedent(
        """
        import json, sys
        sys.path.insert(0, "tests")
        import test_navigator as tn
        steps, truth = tn.drive(tn._navigator(tn._stack("baseline", {"type": "noisy", "level": 0.05})), tn._grid())
        heavy = sorted(m for m in sys.modules if m.split(".")[0] in ("pybullet", "mcap", "matplotlib"))
        print(json.dumps({"decision": steps[-1].decision.outcome, "heavy": heavy, "n": len(steps)}))
        """
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["heavy"] == []
    assert result["decision"] == "arrived" and result["n"] > 20


class _BlockedOnce:
    """A planner whose start is blocked for its first ``blocked`` attempts, then plans a straight line."""

    def __init__(self, blocked: int) -> None:
        self.blocked, self.calls = blocked, 0

    def plan(self, grid: Any, start: Pose2, goal: Pose2) -> PlanPath:
        self.calls += 1
        if self.calls <= self.blocked:
            raise StartBlocked("start in the margin")
        nodes = (PathNode(start.x, start.y, 0.0), PathNode(goal.x, goal.y, 0.0))
        return PlanPath(nodes, start.distance_to(goal))


class _Still:
    """A controller that stands still and says "replan" on its step number ``replan_at``."""

    def __init__(self, replan_at: int = -1) -> None:
        self.steps, self.replan_at, self.followed = 0, replan_at, 0

    def follow(self, path: PlanPath, grid: Any) -> None:
        self.followed += 1

    def step(self, est: Estimate, scan: Scan | None, t: float) -> ControlOutput:
        self.steps += 1
        status = "replan" if self.steps == self.replan_at else "active"
        return ControlOutput(Command(0.0, 0.0), status, "seen something")  # type: ignore[arg-type]


def _toy(planner: Any, controller: Any, **kw: Any) -> Navigator:
    comps = _stack("paper", {"type": "truth"})
    threshold = create("refiner", {"type": "threshold"}, ComponentContext(rng=component_rng(0, "refiner")))
    comps.update(planner=planner, controller=controller, refiner=threshold)
    return _navigator(comps, **kw)


def _steps(nav: Navigator, n: int) -> list[NavStep]:
    """A robot standing at START with a scan every step."""
    world = _grid()
    nav.reset(START, world)
    out = []
    for k in range(n):
        scan = synthesize_scan(world, START, BEAMS, range_max=8.0, stamp=k * DT)
        s = nav.step(Odometry(k * DT, Pose2(0, 0, 0), 0.0, 0.0), scan, k * DT, truth=START)
        out.append(s)
        if s.state == "stopping":
            out.append(nav.replan())
        if s.decision is not None:
            break
    return out


def test_a_blocked_start_waits_and_retries_every_retry_period_within_patience() -> None:
    planner = _BlockedOnce(blocked=3)
    steps = _steps(_toy(planner, _Still(), recovery=[{"wait_for_start": {"patience": 2.0}}, *RECOVERY]), 20)
    states = [s.state for s in steps]
    every = round(WaitForStartParams().period / DT)
    assert states[: 3 * every] == ["waiting_for_start"] * (3 * every)
    assert states[3 * every] == "following" and planner.calls == 4
    events = [e.kind for s in steps for e in s.events]
    assert events == ["plan_retry", "plan_retry_done", "plan"]
    assert all(s.command is not None and s.command.v == 0.0 for s in steps[: 3 * every])


def test_without_patience_a_blocked_start_is_a_no_path_decision_with_no_command() -> None:
    steps = _steps(_toy(_BlockedOnce(blocked=1), _Still()), 5)
    assert len(steps) == 1 and steps[0].command is None
    assert steps[0].decision is not None and steps[0].decision.outcome == "no_path"
    assert steps[0].decision.reason.startswith("StartBlocked")


def test_a_replan_is_a_stop_then_a_map_update_and_a_plan() -> None:
    nav = _toy(_BlockedOnce(blocked=0), _Still(replan_at=3))
    steps = _steps(nav, 6)
    kinds = [s.state for s in steps]
    assert kinds[:4] == ["following", "following", "stopping", "following"]
    assert steps[2].command is not None and steps[2].command.v == 0.0
    replanned = steps[3]
    assert replanned.command is None and replanned.map is not None and replanned.plan is not None
    assert [e.kind for e in replanned.events] == ["map_updated", "replan"]
    assert (nav.replans, nav.stops) == (1, 1)
    with pytest.raises(RuntimeError, match="replan"):
        nav.replan()
