"""The Navigator: the whole stack behind one object, driven here by a kinematic toy world (no pybullet).

The behaviour of the Navigator inside real runs is held by the behaviour reference (sweeps/behaviour.yaml,
``gridnav diff``) and by every run test; these tests hold its API: the call protocol, the states, the
decisions, and that it needs neither the simulator nor the log nor matplotlib.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import pytest
from helpers.navigator import BEAMS, DT, GOAL, RECOVERY, START, build_stack, drive, make_navigator, room_grid

from gridnav_bullet.geometry import Pose2
from gridnav_bullet.interfaces import (
    Command,
    ComponentContext,
    ControlOutput,
    Estimate,
    Odometry,
    PathNode,
    Scan,
    StartBlocked,
)
from gridnav_bullet.interfaces import Path as PlanPath
from gridnav_bullet.localization.raycast import synthesize_scan
from gridnav_bullet.registry import create
from gridnav_bullet.scene import component_rng
from gridnav_bullet.stack.navigator import Decision, Navigator, NavStep
from gridnav_bullet.stack.recovery import WaitForStartParams


def test_the_paper_stack_drives_a_toy_world_to_the_goal_through_the_navigator() -> None:
    steps, truth = drive(make_navigator(build_stack("paper", {"type": "truth"})), room_grid())
    last = steps[-1]
    assert last.decision == Decision("arrived") and last.state == "finished"
    assert truth.distance_to(GOAL) <= 0.3
    assert steps[0].plan is not None and [e.kind for e in steps[0].events][:1] == ["plan"]
    assert all(s.plan is None for s in steps[1:] if s.state == "following")  # a plan only when it changes
    assert {s.state for s in steps[:-1]} == {"following"}


def test_step_before_reset_is_refused() -> None:
    with pytest.raises(RuntimeError, match="reset"):
        make_navigator(build_stack("paper", {"type": "truth"})).step(
            Odometry(0.0, START, 0.0, 0.0), None, 0.0
        )


def test_a_navigator_runs_without_pybullet_mcap_or_matplotlib() -> None:
    code = textwrap.dedent(
        """
        import json, sys
        sys.path.insert(0, {tests!r})
        from helpers import navigator as toy
        nav = toy.make_navigator(toy.build_stack("baseline", {{"type": "noisy", "level": 0.05}}))
        steps, truth = toy.drive(nav, toy.room_grid())
        heavy = sorted(m for m in sys.modules if m.split(".")[0] in ("pybullet", "mcap", "matplotlib"))
        print(json.dumps({{"decision": steps[-1].decision.outcome, "heavy": heavy, "n": len(steps)}}))
        """
    ).format(tests=str(Path(__file__).resolve().parents[1]))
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
    comps = build_stack("paper", {"type": "truth"})
    threshold = create("refiner", {"type": "threshold"}, ComponentContext(rng=component_rng(0, "refiner")))
    comps.update(planner=planner, controller=controller, refiner=threshold)
    return make_navigator(comps, **kw)


def _steps(nav: Navigator, n: int) -> list[NavStep]:
    """A robot standing at START with a scan every step."""
    world = room_grid()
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
