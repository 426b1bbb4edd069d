"""The command line: help, exit codes, one-line errors for bad input (real subprocesses)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def gridnav(*args: str, cwd: Path = REPO, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    env.pop("DISPLAY", None)
    return subprocess.run(
        [sys.executable, "-m", "gridnav_bullet", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


def test_help_lists_every_command():
    r = gridnav("--help")
    assert r.returncode == 0
    for cmd in ("run",):
        assert cmd in r.stdout
    r = gridnav("run", "--help")
    assert r.returncode == 0 and "--set" in r.stdout and "--seed" in r.stdout


def _assert_one_line_error(r: subprocess.CompletedProcess, *needles: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    err = r.stderr.strip().splitlines()
    assert len(err) == 1, r.stderr
    assert "Traceback" not in r.stderr
    for n in needles:
        assert n in err[0], err[0]


def test_missing_scene_is_one_line_exit_2(tmp_path):
    _assert_one_line_error(gridnav("run", str(tmp_path / "nope.yaml")), "nope.yaml", "does not exist")


def test_unknown_component_names_choices(tmp_path):
    r = gridnav("run", "scene1", "--set", "planner.type=latice", "--out", str(tmp_path))
    _assert_one_line_error(r, "planner.type", "available:")
    assert not list(tmp_path.rglob("*.mcap")), "bad input must not leave a log"


def test_unknown_set_path_is_bad_input(tmp_path):
    r = gridnav("run", "scene1", "--set", "robot.drive.max_sped=1", "--out", str(tmp_path))
    _assert_one_line_error(r, "--set", "max_sped")


def test_gui_without_display_says_so():
    r = gridnav("run", "scene1", "--gui", "--no-log")
    _assert_one_line_error(r, "--gui", "display")


def test_bad_seed_and_argparse_errors():
    _assert_one_line_error(gridnav("run", "scene1", "--seed", "-1", "--no-log"), "--seed")
    r = gridnav("run", "--seed", "abc")
    assert r.returncode == 2 and "Traceback" not in r.stderr


@pytest.mark.parametrize("text", ["name: [unclosed\n", "\xff\xfe garbage", "- just\n- a list\n"])
def test_malformed_scene_files(tmp_path, text):
    p = tmp_path / "bad.yaml"
    p.write_bytes(text.encode("latin-1"))
    _assert_one_line_error(gridnav("run", str(p), "--no-log"), str(p))


def test_run_takes_a_generated_office(tmp_path):
    r = gridnav("run", "office:3", "--set", "time_limit=2", "--out", str(tmp_path))
    assert r.returncode in (0, 1), r.stderr
    assert "scene office3" in r.stdout and "seed" in r.stdout
    assert len(list(tmp_path.rglob("*.mcap"))) == 1
    _assert_one_line_error(gridnav("run", "office:x", "--no-log"), "office:x", "integer seed")


def test_bad_solver_iterations_is_one_line(tmp_path):
    r = gridnav("run", "scene1", "--set", "world.solver_iterations=0", "--out", str(tmp_path))
    _assert_one_line_error(r, "world.solver_iterations", ">= 1")
    assert not list(tmp_path.rglob("*.mcap"))
