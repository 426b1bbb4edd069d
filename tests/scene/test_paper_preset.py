"""The ``paper`` stack preset is the paper's Table 3: R = 0.5 m, theta_m = 45 deg, K_d = 1, K_r = 0.05,
K_o = 1, K_h = 0.1, S_max = 0.5 m/s, N_s = 4, N_c = 1. Checked on the components a paper-stack scene
builds (preset, package defaults and all), so a changed default anywhere on the way shows here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gridnav_bullet.grid import OccupancyGrid
from gridnav_bullet.interfaces import RobotGeometry
from gridnav_bullet.scene import STACKS, load_scene

#: Table 3 of the paper
TABLE_3 = {
    "R": 0.5,
    "theta_m": 45.0,
    "K_d": 1.0,
    "K_r": 0.05,
    "K_o": 1.0,
    "K_h": 0.1,
    "S_max": 0.5,
    "N_s": 4,
    "N_c": 1,
}


@pytest.fixture(scope="module")
def built() -> tuple:
    scene = load_scene("scene1", {"stack": "paper"})
    return scene.build("planner"), scene.build("controller")


def test_the_paper_stack_is_lattice_tunnel_hopfield() -> None:
    paper = STACKS["paper"]
    assert (paper["planner"]["type"], paper["controller"]["type"], paper["refiner"]["type"]) == (
        "lattice",
        "tunnel",
        "hopfield",
    )


def test_the_planner_has_table_3s_values(built: tuple) -> None:
    p = built[0].params
    got = {"R": p.robot_size, "theta_m": p.theta_m, "K_d": p.k_d, "K_r": p.k_r, "K_o": p.k_o, "K_h": p.k_h}
    assert got == {k: TABLE_3[k] for k in got}
    assert math.isclose(p.s_max, TABLE_3["S_max"])


def test_the_controller_has_table_3s_values(built: tuple) -> None:
    planner, controller = built
    c = controller.params
    assert (c.radius, c.obstacle_points, c.obstacle_checks) == (TABLE_3["R"], TABLE_3["N_s"], TABLE_3["N_c"])
    assert c.radius == planner.params.robot_size  # one R for the plan's circles and the tunnel


@pytest.mark.parametrize("half_extent", [(0.25, 0.25), (0.35, 0.2)])
def test_one_r_for_planner_controller_and_refiner_from_the_robot(half_extent: tuple[float, float]) -> None:
    """R is the robot's size, defined once (RobotGeometry.size) and read by all three components."""
    robot = RobotGeometry(half_extent=half_extent)
    scene = load_scene("scene1", {"stack": "paper"})
    planner, controller = scene.build("planner", robot=robot), scene.build("controller", robot=robot)
    r = 2.0 * max(half_extent)
    assert planner.params.robot_size == controller.params.radius == robot.size == r
    grid = OccupancyGrid(np.zeros((40, 40), np.float32), 0.05)
    assert scene.build("refiner", robot=robot).block_size(grid) == round(r / 0.05)


def test_an_explicit_r_still_wins() -> None:
    scene = load_scene("scene1", {"stack": "paper", "planner.robot_size": 0.6, "controller.radius": 0.7})
    assert (scene.build("planner").params.robot_size, scene.build("controller").params.radius) == (0.6, 0.7)
