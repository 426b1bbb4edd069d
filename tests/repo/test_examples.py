"""The example package (examples/, ``pip install -e examples/``): its entry points reach the registry, each
example runs a scene through the CLI or the runner and is named in the result line, the log's metadata and
its file name, its parameters are checked like a built-in's, and the matrix plugin tests it.

These tests install nothing: they use the examples when they are installed, skip when not and FAIL when not
under CI (the environment variable CI set; ``.ci/run`` installs them). The planner's and localizer's unit
tests run on synthetic maps and scans.
"""

from __future__ import annotations

import importlib.util
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers.box_room import box_room_scene

from gridnav_bullet import registry
from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid, rasterize_rects
from gridnav_bullet.interfaces import (
    KIND_PROTOCOLS,
    ComponentContext,
    GoalBlocked,
    MapAware,
    NoPathFound,
    Odometry,
    StartBlocked,
    UncertaintyAware,
)
from gridnav_bullet.localization.raycast import synthesize_scan
from gridnav_bullet.recording import read
from gridnav_bullet.run.runner import run
from gridnav_bullet.scene import load_scene

pytest_plugins = ["pytester"]

REPO = Path(__file__).resolve().parents[2]
#: what examples/pyproject.toml registers, by kind
EXAMPLES = {"controller": "go_to_goal", "planner": "visibility", "localizer": "scan_odometry"}
NOT_INSTALLED = "the example package is not installed (pip install -e examples/)"


def examples_installed() -> bool:
    return importlib.util.find_spec("gridnav_examples") is not None


@pytest.fixture(autouse=True)
def _needs_examples() -> None:
    if examples_installed():
        return
    if os.environ.get("CI"):
        pytest.fail(f"{NOT_INSTALLED}: under CI the examples must be installed", pytrace=False)
    pytest.skip(NOT_INSTALLED)


def ctx(**kw) -> ComponentContext:
    return ComponentContext(rng=np.random.default_rng(0), **kw)


# --- registration -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", sorted(EXAMPLES))
def test_the_entry_points_give_each_example_with_its_parameter_class(kind: str) -> None:
    name = EXAMPLES[kind]
    assert name in registry.names(kind)
    assert not registry.is_builtin(kind, name)
    make = registry.factory(kind, name)
    assert make.__module__.startswith("gridnav_examples.")
    assert make.params.__name__.endswith("Params")  # what the registry checks a scene's keys against
    component = registry.create(kind, {"type": name}, ctx())
    assert isinstance(component, KIND_PROTOCOLS[kind])


def test_the_package_lists_what_its_entry_points_register() -> None:
    from gridnav_examples import COMPONENTS

    assert COMPONENTS == EXAMPLES


@pytest.mark.parametrize(
    ("setting", "field", "words"),
    [
        ("controller.gain=3", "controller.gain", "unknown parameter"),
        ("controller.k_w=3", "controller.k_w", "did you mean 'k_v'"),
        ("controller.k_v=-1", "controller.k_v", "must be positive"),
        ("planner.margin=abc", "planner.margin", "expected a number"),
        ("localizer.gain=2", "localizer.gain", "must be in (0, 1]"),
    ],
)
def test_an_examples_parameters_are_checked_like_a_builtins(setting: str, field: str, words: str) -> None:
    kind = setting.partition(".")[0]
    with pytest.raises(BadInput) as err:
        load_scene("scene1", [f"{kind}.type={EXAMPLES[kind]}", setting])
    assert err.value.field == field, err.value.line()
    assert words in err.value.message, err.value.line()


# --- runs -------------------------------------------------------------------------------------------------


def test_gridnav_run_drives_scene1_with_the_example_controller(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    env["MPLBACKEND"] = "Agg"
    proc = subprocess.run(
        [sys.executable, "-m", "gridnav_bullet", "run", "scene1", "--set", "controller.type=go_to_goal"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.startswith("reached | scene scene1 | stack paper+controller=go_to_goal |"), proc.stdout
    (log,) = (tmp_path / "logs" / "scene1").glob("*.mcap")
    assert log.name.startswith("seed0-paper+controller=go_to_goal-"), log.name
    md = read(log).metadata
    assert md["stack"] == "paper+controller=go_to_goal"
    assert md["controller"] == "go_to_goal"


@pytest.mark.parametrize("kind", ["planner", "localizer"])
def test_the_example_planner_and_localizer_reach_scene1(kind: str, tmp_path: Path) -> None:
    name = EXAMPLES[kind]
    scene = load_scene("scene1", [f"{kind}.type={name}"])
    result = run(scene, out_dir=tmp_path)
    assert result.reached, result.line()
    assert result.metrics.contacts == 0
    assert result.stack == f"paper+{kind}={name}"
    assert result.components[kind] == name
    assert result.log_path is not None and result.log_path.name.startswith(f"seed0-paper+{kind}={name}-")
    assert read(result.log_path).metadata["stack"] == f"paper+{kind}={name}"


MATRIX_SCENE = box_room_scene("exampleroom")


def test_the_matrix_plugin_tests_each_example(pytester: pytest.Pytester, monkeypatch) -> None:
    """examples/tests (a conftest giving each example in turn) through the plugin, on a small room."""
    (pytester.path / "exampleroom.yaml").write_text(MATRIX_SCENE)
    for name in ("conftest.py", "test_matrix.py"):
        (pytester.path / name).write_text((REPO / "examples" / "tests" / name).read_text())
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(REPO), str(pytester.path)]))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    result = pytester.runpytest_subprocess(
        "-v",
        "-p",
        "no:cacheprovider",
        "--gridnav-scenes=exampleroom.yaml",
        "--gridnav-stack=paper",
        "--gridnav-localizers=truth",
        "--gridnav-seeds=0",
    )
    result.assert_outcomes(passed=3)
    for name in EXAMPLES.values():
        result.stdout.fnmatch_lines([f"*test_matrix?{name}-exampleroom-paper-truth-seed0? PASSED*"])


# --- the planner on synthetic maps ------------------------------------------------------------------------


def room(*inner: tuple[float, float, float, float], size: tuple[float, float] = (8.0, 5.0)) -> OccupancyGrid:
    """An empty walled room of ``size`` (m) at 0.05 m with the rectangles ``inner``."""
    w, h = size
    walls = [(0.0, 0.0, w, 0.1), (0.0, h - 0.1, w, h), (0.0, 0.0, 0.1, h), (w - 0.1, 0.0, w, h)]
    return rasterize_rects(walls + list(inner), 0.05, (0.0, 0.0, w, h))


def planner(**params):
    return registry.create("planner", {"type": "visibility", **params}, ctx())


def clearance_along(grid: OccupancyGrid, xy: np.ndarray) -> float:
    """The least distance field value (m) on the polyline ``xy``, sampled every 1 cm."""
    low = math.inf
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        n = max(int(np.hypot(*(b - a)) / 0.01), 1) + 1
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        low = min(low, float(grid.clearance_at(pts, 0.5).min()))
    return low


def test_the_planner_takes_the_straight_line_when_it_is_clear() -> None:
    path = planner().plan(room(), Pose2(1.0, 2.5, 0.0), Pose2(7.0, 2.5))
    assert len(path.nodes) == 2 and path.length == pytest.approx(6.0)
    assert path.nodes[-1].heading == pytest.approx(0.0)


def test_the_planners_detour_keeps_its_clearance_at_every_point() -> None:
    grid = room((3.5, 0.1, 4.0, 3.6))  # a wall from the south, a 1.3 m gap in the north
    p = planner()
    path = p.plan(grid, Pose2(1.0, 1.0, 0.0), Pose2(7.0, 1.0))
    xy = path.xy()
    assert len(xy) > 2  # around the wall, not through it
    assert xy[:, 1].max() > 3.6  # through the gap
    assert clearance_along(grid, xy) >= p.radius
    assert path.clearance_radius == pytest.approx(p.radius)
    assert path.length == pytest.approx(float(np.sum(np.hypot(*np.diff(xy, axis=0).T))))
    # no path is shorter than the two straight lines to and from the top of the wall with the clearance;
    # the taut path is close to that (an 8-connected cell route is 4-8 % longer)
    top = 3.6 + p.radius - 1.0
    bound = math.hypot(3.5 - 1.0, top) + 0.5 + math.hypot(7.0 - 4.0, top)
    assert bound <= path.length <= bound + 0.25


def test_the_planner_raises_the_typed_failures() -> None:
    p = planner()
    grid = room((3.5, 0.1, 4.0, 4.9))  # a wall across the room
    with pytest.raises(NoPathFound) as err:
        p.plan(grid, Pose2(1.0, 2.5, 0.0), Pose2(7.0, 2.5))
    assert err.value.outcome == "no_path" and err.value.expansions > 0
    # 0.05 m from the wall's face: free cells start 0.35 m away, beyond the 0.3 m tolerance
    with pytest.raises(StartBlocked):
        p.plan(room(), Pose2(0.15, 2.5, 0.0), Pose2(7.0, 2.5))
    with pytest.raises(GoalBlocked):
        p.plan(room(), Pose2(1.0, 2.5, 0.0), Pose2(7.0, 4.85))


def test_a_start_just_inside_the_clearance_is_joined_to_free_space() -> None:
    p = planner()
    start = Pose2(0.42, 2.5, 0.0)  # 0.32 m from the wall's face: inside the clearance, within the tolerance
    path = p.plan(room(), start, Pose2(7.0, 2.5))
    assert (path.nodes[0].x, path.nodes[0].y) == (start.x, start.y)
    assert path.nodes[1].x > start.x  # first away from the wall


def test_the_planner_widens_its_clearance_with_the_localizers_std() -> None:
    p = planner(std_factor=2.0)
    assert isinstance(p, UncertaintyAware)
    before = p.radius
    p.set_uncertainty(0.15, 0.05)
    assert p.radius == pytest.approx(before + 0.3)
    grid = room((3.5, 0.1, 4.0, 3.6))  # the 1.3 m gap fits 0.37 m but not 0.67 m of clearance each side
    with pytest.raises(NoPathFound):
        p.plan(grid, Pose2(1.0, 1.0, 0.0), Pose2(7.0, 1.0))


# --- the localizer on synthetic scans ---------------------------------------------------------------------


def test_the_localizer_corrects_biased_odometry_with_the_map() -> None:
    grid = room((2.0, 1.0, 2.6, 1.6), (5.0, 3.2, 5.5, 4.0), (6.5, 0.8, 7.0, 1.4))
    loc = registry.create("localizer", {"type": "scan_odometry"}, ctx())
    assert isinstance(loc, MapAware)
    start = Pose2(1.0, 2.5, 0.0)
    loc.reset(start, grid, 0.0)
    angles = np.linspace(-math.pi, math.pi, 180, endpoint=False)
    truth, odom = start, Pose2(0.0, 0.0, 0.0)
    dead_reckoned = start
    worst = 0.0
    for k in range(1, 121):  # 6 m east at 0.5 m/s, 20 Hz, a scan every second step
        truth = Pose2(truth.x + 0.025, truth.y, 0.02 * math.sin(k / 20))
        step = Pose2(0.025 * 1.1, 0.002, 0.0)  # the wheels read 10 % long and drift left
        odom = odom.compose(step)
        dead_reckoned = dead_reckoned.compose(step)
        loc.predict(Odometry(k / 20, odom, 0.5, 0.0))
        if k % 2 == 0:
            loc.correct(synthesize_scan(grid, truth, angles, range_max=8.0, stamp=k / 20))
        est = loc.estimate()
        assert not est.lost
        worst = max(worst, est.pose.distance_to(truth))
    assert dead_reckoned.distance_to(truth) > 0.35  # what odometry alone would be off by
    assert worst < 0.1
    assert est.position_std < 0.1


def test_the_localizer_says_lost_when_the_scans_stop_fitting_the_map() -> None:
    grid = room((2.0, 1.0, 2.6, 1.6))
    other = room((5.0, 0.1, 5.2, 3.0), size=(6.0, 6.0))  # scans of another place
    loc = registry.create("localizer", {"type": "scan_odometry", "lost_scans": 3}, ctx())
    loc.reset(Pose2(1.0, 2.5, 0.0), grid, 0.0)
    angles = np.linspace(-math.pi, math.pi, 180, endpoint=False)
    for k in range(3):
        assert not loc.estimate().lost
        loc.correct(synthesize_scan(other, Pose2(3.0, 4.5, 2.0), angles, range_max=8.0, stamp=k * 0.1))
    assert loc.estimate().lost
