"""``gridnav replay``: the navigation stack run on a log's recorded odometry and scans, without the
simulator, reproduces the run's commands, estimates, events and decision bit for bit; a changed component
or a changed message shows as a named first difference; pybullet is never imported."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gridnav_bullet import cli
from gridnav_bullet.offline.replay import WORLD_EVENTS, compare, replay_log
from gridnav_bullet.recording import read
from gridnav_bullet.recording.reader import CommandSeries
from gridnav_bullet.run.runner import run
from gridnav_bullet.scene import load_scene


@pytest.fixture(scope="module")
def robust_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 20 s run of scene2 with the robust stack under the correlated noisy model (a TruthAware
    localizer, the controller's odometry track, safety stops), logged."""
    path = tmp_path_factory.mktemp("replay") / "scene2.mcap"
    scene = load_scene(
        "scene2", ["stack=robust", "localizer.type=noisy", "localizer.level=0.2", "time_limit=20"]
    )
    run(scene, seed=1, log_path=path)
    return path


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """scene1 to its goal with the paper stack and the particle filter: the stack decides (arrived)."""
    path = tmp_path_factory.mktemp("replay") / "scene1.mcap"
    run(load_scene("scene1"), seed=0, log_path=path)
    return path


def test_replay_reproduces_the_run_bit_for_bit(robust_run: Path) -> None:
    log = read(robust_run)
    report = replay_log(log)
    assert report.identical, report.lines()
    assert report.replay.steps == len(log.odom) > 300
    assert len(report.replay.commands) == len(log.cmd)
    assert np.array_equal(report.replay.commands[:, 1], log.cmd.v)
    assert np.array_equal(report.replay.issued, log.cmd.issued)
    stack_events = [e.kind for e in log.events if e.kind not in WORLD_EVENTS]
    assert [e.kind for e in report.replay.events] == stack_events and len(stack_events) > 5
    assert report.replay.decision is None  # the run ran out of time: the world's outcome, not the stack's


def test_replay_makes_the_runs_decision(finished_run: Path, capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["replay", str(finished_run)]) == 0
    out = capsys.readouterr().out
    assert "decision arrived; the run's outcome reached" in out and "identical to the log" in out
    assert cli.main(["replay", str(finished_run), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["identical"] and doc["decision"]["outcome"] == "arrived" and doc["differences"] == []


def test_another_component_shows_its_first_difference(
    finished_run: Path, capsys: pytest.CaptureFixture
) -> None:
    assert cli.main(["replay", str(finished_run), "--set", "controller.type=pure_pursuit"]) == 1
    out = capsys.readouterr().out
    assert "DIFFERENT from the log" in out and "commands: first difference at #" in out


def test_a_changed_logged_command_is_found_where_it_is(robust_run: Path) -> None:
    log = read(robust_run)
    report = replay_log(log)
    v = log.cmd.v.copy()
    v[137] += 1e-9
    tampered = dataclasses.replace(log, cmd=CommandSeries(log.cmd.t, v, log.cmd.omega, log.cmd.issued))
    _, diffs = compare(tampered, report.replay)
    assert [(d.what, d.index) for d in diffs] == [("commands", 137)]
    last = max(i for i, e in enumerate(log.events) if e.kind not in WORLD_EVENTS)
    cut = dataclasses.replace(log, events=log.events[:last] + log.events[last + 1 :])
    _, diffs = compare(cut, report.replay)
    assert [d.what for d in diffs] == ["events"]


def test_the_stack_runs_on_a_log_without_pybullet(robust_run: Path) -> None:
    code = (
        "import sys\n"
        "import gridnav_bullet.stack.navigator, gridnav_bullet.offline.replay\n"
        "heavy = [m for m in ('pybullet', 'matplotlib') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "from gridnav_bullet.recording import read\n"
        "from gridnav_bullet.offline.replay import replay_log\n"
        f"report = replay_log(read({str(robust_run)!r}))\n"
        "assert report.identical, report.lines()\n"
        "assert 'pybullet' not in sys.modules, 'the replay imported pybullet'\n"
        "print('ok', report.replay.steps)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("ok ")


def test_the_navigator_imports_neither_the_simulator_nor_the_log() -> None:
    code = (
        "import sys\n"
        "import gridnav_bullet.stack.navigator\n"
        "print(sorted(m for m in ('pybullet', 'mcap', 'matplotlib') if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--set", "robot.drive.max_speed=1"], "can only change its components"),
        (["--set", "planner.type=nope"], "unknown planner"),
        (["--seed", "-1"], "must be >= 0"),
    ],
)
def test_bad_arguments_exit_2(
    finished_run: Path, args: list[str], needle: str, capsys: pytest.CaptureFixture
) -> None:
    assert cli.main(["replay", str(finished_run), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


def test_not_a_log_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bad = tmp_path / "x.mcap"
    bad.write_text("hello")
    assert cli.main(["replay", str(bad)]) == 2
    assert "not an MCAP file" in capsys.readouterr().err
