"""``gridnav map``: the refinement figure from a ROS map or a scene, and its bad-input paths."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from gridnav_bullet import cli
from gridnav_bullet.analysis.map_figure import render_refinement
from gridnav_bullet.grid import OccupancyGrid, save_ros_map
from gridnav_bullet.refine import HopfieldRefiner, MorphologyRefiner, ThresholdRefiner


@pytest.fixture()
def ros_map(tmp_path):
    prob = np.zeros((60, 90), np.float32)
    prob[[0, -1], :] = prob[:, [0, -1]] = 1.0
    prob[20:40, 30:32] = 1.0
    prob[30, 60] = 1.0  # a lone speckle, > 0.5 m from everything
    return save_ros_map(OccupancyGrid(prob, 0.05, (-1.0, -2.0)), tmp_path / "room.yaml")


def test_render_refinement_writes_one_panel_per_map_and_returns_the_refined_grids(tmp_path):
    prior = OccupancyGrid(np.random.default_rng(0).random((40, 60)).astype(np.float32) * 0.2, 0.05)
    out = tmp_path / "fig.png"
    refined = render_refinement(
        prior, {"threshold": ThresholdRefiner(), "hopfield": HopfieldRefiner(), "m": MorphologyRefiner()}, out
    )
    assert list(refined) == ["threshold", "hopfield", "m"]
    assert np.array_equal(refined["threshold"].prob > 0.5, prior.occupied())
    with Image.open(out) as im:
        assert im.width > 3 * im.height  # four panels side by side


def test_map_command_on_a_ros_map(ros_map, tmp_path, capsys):
    out = tmp_path / "room.png"
    assert (
        cli.main(["map", str(ros_map), "-o", str(out), "--refiner", "hopfield", "--refiner", "morphology"])
        == 0
    )
    text = capsys.readouterr().out
    assert "threshold:" in text and "hopfield:" in text and "morphology:" in text and out.is_file()
    assert "-1 cells vs threshold" in text.splitlines()[1]  # hopfield removed the lone speckle, nothing else
    assert cli.main(["map", str(ros_map), "-o", str(out)]) == 2  # exists
    assert cli.main(["map", str(ros_map), "-o", str(out), "--overwrite"]) == 0


def test_map_command_on_a_scene(tmp_path, capsys):
    out = tmp_path / "scene.png"
    code = cli.main(["map", "scene1", "-o", str(out), "--set", "prior.noise.speckles=0.01"])
    assert code == 0 and out.is_file()
    assert "threshold:" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["map", "no-such-scene.yaml", "-o", "{tmp}/x.png"], "does not exist"),
        (["map", "{map}", "-o", "{tmp}/x.png", "--refiner", "hopfeld"], "did you mean 'hopfield'"),
        (["map", "{map}", "-o", "{tmp}/x.png", "--set", "a=1"], "scene files only"),
        (["map", "{map}", "-o", "{tmp}/x.gif"], ".png, .pdf or .svg"),
    ],
)
def test_map_command_bad_input_is_one_line_and_exit_2(argv, message, ros_map, tmp_path, capsys):
    argv = [a.format(tmp=tmp_path, map=ros_map) for a in argv]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
