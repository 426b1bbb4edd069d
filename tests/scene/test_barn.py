"""BARN Challenge worlds as scenes (scene/barn.py) and the benchmark scores (scoring.py): barn:<N> with the
challenge's protocol, a missing world naming where it looked, the score and SPL against hand-computed
values, and the scores only in the records of scenes that ask for them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gridnav_bullet.errors import BadInput
from gridnav_bullet.grid import OccupancyGrid
from gridnav_bullet.scene import load_scene, scene_from_dict
from gridnav_bullet.scene.barn import BARN_PATH_CELL, BARN_PATH_ORIGIN
from gridnav_bullet.scene.refs import load_scene_ref, scene_label
from gridnav_bullet.scoring import barn_score, path_length, shortest_route_length, spl

TINY_WORLD = """<sdf version='1.6'><world name='default'>
  <model name='unit_cylinder_0'><static>1</static><pose frame=''>-1.0 6.0 0 0 0 0</pose>
    <link name='link'><collision name='collision'><geometry><cylinder><radius>0.075</radius>
    <length>1</length></cylinder></geometry></collision></link></model>
</world></sdf>"""


# --- barn:<N> ------------------------------------------------------------------------------------------------


def test_barn_1_has_the_challenges_protocol(barn_dir):
    scene = load_scene_ref("barn:1")
    assert scene_label("barn:1") == "barn1" and scene.name == "barn1"
    assert scene.body.start == pytest.approx((-2.25, 3.0, 1.57))
    assert scene.body.goal[:2] == pytest.approx((-2.25, 13.0))
    assert scene.body.goal_tolerance == 1.0 and scene.body.time_limit == 100.0
    # the world's cylinders, built, and in the prior map (the full static world by default)
    solids = scene.world_solids()
    assert len(solids) > 100 and all(
        s.kind == "cylinder" and s.radius == pytest.approx(0.075) for s in solids
    )
    prior = scene.prior_map()
    xy = np.array([s.centre[:2] for s in solids])
    assert prior.occupied(0.5)[tuple(prior.world_to_cell(xy).T)].all()
    # the reference path: the start, path_1.npy's cells in world coordinates, the goal
    cells = np.load(barn_dir / "path_files" / "path_1.npy")
    route = np.array(scene.body.scoring.reference_path)
    assert route[0] == pytest.approx((-2.25, 3.0)) and route[-1] == pytest.approx((-2.25, 13.0))
    assert route[1:-1] == pytest.approx(cells * BARN_PATH_CELL + np.array(BARN_PATH_ORIGIN))
    assert scene.body.scoring.spl


def test_barn_1_runs_a_short_run_with_scores_in_the_record(barn_dir, tmp_path):
    from gridnav_bullet.recording import read
    from gridnav_bullet.run.runner import run

    scene = load_scene_ref("barn:1", ["time_limit=2", "localizer.type=truth"])
    result = run(scene, log_path=tmp_path / "barn1.mcap")
    assert result.outcome == "timeout", result.line()
    assert result.metrics.contacts == 0
    assert result.scores["barn_score"] == 0.0 and result.scores["spl"] == 0.0
    assert 9.0 < result.scores["shortest_length"] < 12.0
    assert result.scores["reference_length"] == pytest.approx(path_length(scene.body.scoring.reference_path))
    log = read(result.log_path)
    assert log.outcome["scores"]["barn_score"] == 0.0
    assert int(log.metadata["sdf_models"]) == len(scene.world_solids())


def test_a_missing_world_names_where_it_looked(tmp_path, monkeypatch):
    monkeypatch.setenv("GRIDNAV_BARN", str(tmp_path))
    with pytest.raises(BadInput) as err:
        load_scene_ref("barn:7")
    text = str(err.value)
    assert str(tmp_path / "worlds" / "world_7.world.gz") in text
    assert str(tmp_path / "worlds" / "world_7.world") in text
    assert "$GRIDNAV_BARN" in text
    with pytest.raises(BadInput, match="barn:<N>"):
        load_scene_ref("barn:seven")


def test_a_plain_world_without_a_path_file_loads_without_a_barn_score(tmp_path, monkeypatch):
    (tmp_path / "worlds").mkdir()
    (tmp_path / "worlds" / "world_3.world").write_text(TINY_WORLD, encoding="utf-8")
    monkeypatch.setenv("GRIDNAV_BARN", str(tmp_path))
    scene = load_scene_ref("barn:3")
    assert [s.centre[:2] for s in scene.world_solids()] == [pytest.approx((-1.0, 6.0))]
    assert scene.body.scoring.reference_path == () and scene.body.scoring.spl
    assert "no reference path" in scene.body.description


def test_the_path_file_sets_the_reference_path(tmp_path, monkeypatch):
    (tmp_path / "worlds").mkdir()
    (tmp_path / "path_files").mkdir()
    (tmp_path / "worlds" / "world_3.world").write_text(TINY_WORLD, encoding="utf-8")
    np.save(tmp_path / "path_files" / "path_3.npy", np.array([[15, 0], [15, 29]]))
    monkeypatch.setenv("GRIDNAV_BARN", str(tmp_path))
    route = np.array(load_scene_ref("barn:3").body.scoring.reference_path)
    # grid (i, j) -> (0.15 i - 4.575, 0.15 j + 5.075): (15, 0) -> (-2.325, 5.075), (15, 29) -> (-2.325, 9.425)
    want = np.array([(-2.25, 3.0), (-2.325, 5.075), (-2.325, 9.425), (-2.25, 13.0)])
    assert np.allclose(route, want, atol=1e-9)


# --- the scores ----------------------------------------------------------------------------------------------


def test_barn_score_matches_hand_computed_values():
    route = [(0.0, 0.0), (3.0, 4.0), (3.0, 10.0)]  # L = 5 + 6 = 11 m: optimal time 5.5 s at 2 m/s
    length = path_length(route)
    assert length == pytest.approx(11.0)
    assert barn_score(True, 20.0, length) == pytest.approx(5.5 / 20.0)  # within the clip [11, 44] s
    assert barn_score(True, 5.0, length) == pytest.approx(0.5)  # faster than 2 x optimal: clipped to 11 s
    assert barn_score(True, 100.0, length) == pytest.approx(0.125)  # slower than 8 x optimal: clipped to 44 s
    assert barn_score(False, 20.0, length) == 0.0


def test_spl_matches_hand_computed_values():
    assert spl(True, 12.0, 10.0) == pytest.approx(10.0 / 12.0)
    assert spl(True, 8.0, 10.0) == pytest.approx(1.0)  # shorter than the shortest: max(P, S) = S
    assert spl(False, 10.0, 10.0) == 0.0


def open_grid(w: int = 100, h: int = 60) -> OccupancyGrid:
    return OccupancyGrid(np.zeros((h, w), np.float32), 0.1, (0.0, 0.0))


def test_shortest_route_on_a_synthetic_map():
    g = open_grid()
    # along a row: exact
    assert shortest_route_length(g, (1.05, 1.05), (9.05, 1.05), 0.25) == pytest.approx(8.0)
    # (3, 4) m: the 16-connected optimum is 10 knight's moves and 20 diagonals, 10 sqrt(5) + 20 sqrt(2) cells
    want = (10 * math.sqrt(5) + 20 * math.sqrt(2)) * 0.1
    got = shortest_route_length(g, (1.05, 1.05), (4.05, 5.05), 0.25)
    assert got == pytest.approx(want) and 5.0 <= got <= 5.0 * 1.028
    # to within 1 m of the goal: the route stops at the first cell centre inside the disc
    assert shortest_route_length(g, (1.05, 1.05), (9.05, 1.05), 0.25, goal_radius=1.0) == pytest.approx(7.0)


def test_shortest_route_keeps_the_clearance_and_detours():
    prob = np.zeros((60, 100), np.float32)
    prob[:, 50] = 1.0  # a wall across the map at x = 5.0-5.1 m ...
    prob[40:46, 50] = 0.0  # ... with a 0.6 m gap at y = 4.0-4.6 m
    g = OccupancyGrid(prob, 0.1, (0.0, 0.0))
    through = shortest_route_length(g, (1.05, 4.25), (9.05, 4.25), 0.25)
    assert through == pytest.approx(8.0)
    # a body needing 0.35 m of clearance does not fit the gap: no route
    assert shortest_route_length(g, (1.05, 4.25), (9.05, 4.25), 0.35) == math.inf
    # from lower down the route bends through the gap: longer than straight, shorter than a box detour
    low = shortest_route_length(g, (1.05, 1.05), (9.05, 1.05), 0.25)
    straight_via_gap = 2 * math.hypot(4.0, 3.2)
    assert straight_via_gap <= low <= straight_via_gap * 1.03


def test_scenes_without_scoring_keep_their_outcome_record(tmp_path):
    from gridnav_bullet.recording import read
    from gridnav_bullet.run.runner import run

    result = run(
        load_scene("scene1", ["time_limit=0.5", "localizer.type=truth"]), log_path=tmp_path / "a.mcap"
    )
    assert result.scores == {}
    assert set(read(result.log_path).outcome) == {"outcome", "reason", "metrics"}


def test_run_scores_use_the_first_time_within_the_goal_tolerance():
    from gridnav_bullet.run.results import RunMetrics, run_scores

    data = {
        "name": "scored",
        "world": {"bounds": [0.0, 0.0, 12.0, 4.0]},
        "start": [1.0, 2.0, 0.0],
        "goal": [11.0, 2.0],
        "goal_tolerance": 1.0,
        "scoring": {"reference_path": [[1.0, 2.0], [11.0, 2.0]], "spl": True},
    }
    scene = scene_from_dict(data)
    track = [(1.0 + 0.5 * k, 2.0) for k in range(20)] + [(10.6, 2.0)] * 5  # within 1 m from k = 18
    metrics = RunMetrics(sim_time=1.2, path_length=9.6)
    got = run_scores(scene, "reached", metrics, track, 0.05, 0.25)
    assert got["time_to_goal"] == pytest.approx(18 * 0.05)
    # L = 10 m: optimal 5 s, the time 0.9 s clipped to 10 s
    assert got["barn_score"] == pytest.approx(0.5) and got["reference_length"] == pytest.approx(10.0)
    # the shortest route to within 1 m of the goal: 9 m (cell centres on the line y = 2.025)
    assert got["shortest_length"] == pytest.approx(9.0, abs=0.06)
    assert got["spl"] == pytest.approx(got["shortest_length"] / 9.6)
    failed = run_scores(scene, "timeout", metrics, track, 0.05, 0.25)
    assert failed["barn_score"] == 0.0 and failed["spl"] == 0.0 and "time_to_goal" not in failed


def test_sweep_tables_show_scores_only_when_runs_have_them():
    from gridnav_bullet.analysis.sweep_stats import columns, markdown, summarize
    from gridnav_bullet.experiments.spec import SweepSpec

    spec = SweepSpec(name="s", scenes=("barn:1",))
    base = {"scene": "barn:1", "seed": 0, "outcome": "reached", "contacts": 0, "sim_time": 30.0}
    rows = [
        {**base, "barn_score": 0.2, "spl": 0.9},
        {**base, "outcome": "timeout", "barn_score": 0.0, "spl": 0.0},
    ]
    g = summarize(rows, ("scene",))[0]
    assert g.mean_barn_score == pytest.approx(0.1) and g.mean_spl == pytest.approx(0.45)
    assert columns(spec, rows)[-3:] == ["barn_score", "spl", "log"]
    assert "BARN score (mean)" in markdown(spec, rows) and "SPL (mean)" in markdown(spec, rows)
    plain = [{k: v for k, v in r.items() if k not in ("barn_score", "spl")} for r in rows]
    assert "barn_score" not in columns(spec, plain) and "SPL" not in markdown(spec, plain)


def test_a_scene_file_may_ask_for_spl(tmp_path: Path):
    (tmp_path / "s.yaml").write_text(
        "name: s\nworld: {bounds: [0, 0, 6, 4]}\nstart: [1, 2, 0]\ngoal: [5, 2]\nscoring: {spl: true}\n",
        encoding="utf-8",
    )
    scene = load_scene(tmp_path / "s.yaml")
    assert scene.body.scoring.defined and scene.body.scoring.reference_path == ()
    with pytest.raises(BadInput, match="scoring.optimal_speed"):
        load_scene(tmp_path / "s.yaml", ["scoring.optimal_speed=0"])
