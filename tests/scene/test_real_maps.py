"""Real maps as scenes (real:<map>:<k>, scene/real.py): the pair rule checked by oracles that share no code
with it (scipy's distance transform, scikit-image's minimum-cost path), the scenes, the bad references, and a
plan on ACES3. Tests that read ../shared skip without it and fail under CI (conftest.py)."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers.shared import shared_map_yamls
from scipy import ndimage
from skimage.graph import MCP_Geometric

from gridnav_bullet.errors import BadInput
from gridnav_bullet.grid import load_ros_map, resample
from gridnav_bullet.scene import load_scene_ref
from gridnav_bullet.scene import real as real_mod
from gridnav_bullet.scene.refs import scene_label
from gridnav_bullet.testing.matrix import Case

#: maps too small for four pairs 10-40 m apart, with the count they give (docs/scenes.md says why)
FEWER = {"tb3_world": 0}
#: m: the rule's route clearance (the 0.5 m body's circumradius plus one 0.05 m cell) and the endpoints' (0.1 more)
ROUTE = math.hypot(0.25, 0.25) + 0.05
ENDS = ROUTE + 0.1


def _map_params() -> list:
    """The shared maps' folder names for parametrize (one skipping parameter without ../shared)."""
    return [
        p if not isinstance(p, Path) else pytest.param(p.parent.name, id=p.parent.name)
        for p in shared_map_yamls()
    ]


class _Oracle:
    """The map at 0.05 m with clearance by scipy's Euclidean distance transform (unknown and occupied are
    obstacles, the border too) and 8-connected geodesics by scikit-image."""

    def __init__(self, name: str) -> None:
        path = real_mod.map_yaml(name)
        self.grid = resample(load_ros_map(path), 0.05)
        self.walls = self.grid.prob > float(yaml.safe_load(path.read_text())["occupied_thresh"])
        free = np.pad(self.grid.prob < 0.1, 1, constant_values=False)
        self.clear = ndimage.distance_transform_edt(free)[1:-1, 1:-1] * 0.05
        labels, _ = ndimage.label(self.clear >= ROUTE, structure=np.ones((3, 3), bool))
        self.labels = labels

    def cell(self, xy) -> tuple[int, int]:
        r, c = self.grid.world_to_cell(np.asarray(xy[:2], dtype=float))
        return int(r), int(c)

    def geodesic8(self, a, b) -> tuple[float, np.ndarray]:
        """The 8-connected shortest path on the route region (m) and its cells (K, 2)."""
        cost = np.where(self.labels == self.labels[self.cell(a)], 1.0, np.inf)
        mcp = MCP_Geometric(cost)
        dist, _ = mcp.find_costs([self.cell(a)], [self.cell(b)])
        return float(dist[self.cell(b)]) * 0.05, np.array(mcp.traceback(self.cell(b)))


@pytest.mark.parametrize("name", _map_params())
def test_every_map_yields_four_pairs_or_the_documented_fewer(name: str) -> None:
    pairs = real_mod.real_pairs(name)
    if name in FEWER:
        assert len(pairs) == FEWER[name]
    else:
        assert len(pairs) >= 4
    assert [p.index for p in pairs] == list(range(len(pairs)))


@pytest.mark.parametrize("name", _map_params())
def test_each_pair_is_free_connected_apart_and_out_of_the_start_room(name: str) -> None:
    pairs = real_mod.real_pairs(name)
    if not pairs:
        pytest.skip(f"{name} has no pairs (test_every_map_yields_four_pairs_or_the_documented_fewer)")
    o = _Oracle(name)
    for p in pairs:
        s, g = o.cell(p.start), o.cell(p.goal)
        for what, rc in (("start", s), ("goal", g)):
            assert o.clear[rc] >= ENDS - 1e-9, f"pair {p.index}: {what} {o.clear[rc]:.3f} m"
        assert o.labels[s] != 0 and o.labels[s] == o.labels[g], f"pair {p.index}: not connected"
        straight = math.hypot(p.goal[0] - p.start[0], p.goal[1] - p.start[1])
        assert 10.0 <= straight <= 40.0 and straight == pytest.approx(p.straight, abs=2e-3)
        geo8, route = o.geodesic8(p.start, p.goal)
        # the rule's 16-connected geodesic is at most the 8-connected one, which overestimates the shortest
        # path by at most 1 / cos(22.5 deg) (8.2 %)
        assert p.geodesic <= geo8 + 1e-6 and geo8 <= 1.083 * p.geodesic + 0.1, (p.index, p.geodesic, geo8)
        assert 10.0 <= p.geodesic <= 40.0
        xs = np.linspace(0.0, 1.0, 2000)
        seg = np.array(p.start[:2]) + xs[:, None] * (np.array(p.goal) - np.array(p.start[:2]))
        rc = o.grid.world_to_cell(seg)
        crossed = bool(o.walls[rc[:, 0], rc[:, 1]].any())
        assert crossed == p.wall_between
        assert p.geodesic / p.straight >= 1.3 or crossed, f"pair {p.index}: same room"
        # the start faces its route: within 60 deg of the 8-connected route's point 1 m along (that route
        # may leave at 45 deg to the shortest one in open space)
        pts = o.grid.cell_to_world(route)
        along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        ahead = pts[np.searchsorted(along, 1.0)]
        want = math.atan2(ahead[1] - p.start[1], ahead[0] - p.start[0])
        off = abs((p.start[2] - want + math.pi) % (2 * math.pi) - math.pi)
        assert off < math.radians(60), f"pair {p.index}: heading {p.start[2]:.2f}, route leaves at {want:.2f}"
        assert p.time_limit == 10 * math.ceil((30 + 12 * p.geodesic) / 10)


def test_the_first_aces_pair_is_pinned(shared_dir: Path) -> None:
    """A pure function of the map file: the same ACES3 map gives the same pair 0, on every machine."""
    p = real_mod.real_pairs("freiburg_aces")[0]
    assert p.start == (16.075, 51.075, -2.944) and p.goal == (8.675, 34.225)
    assert (p.straight, p.geodesic, p.time_limit) == (18.403, 22.511, 310.0)
    real_mod._pairs_cached.cache_clear()
    assert real_mod.real_pairs("freiburg_aces")[0] == p


def test_real_aces_0_loads_and_the_paper_planner_finds_a_path(shared_dir: Path) -> None:
    t0 = time.perf_counter()
    scene = load_scene_ref("real:freiburg_aces:0")
    assert scene.name == "real_freiburg_aces_0" and scene.body.stack == "paper"
    assert scene.body.world.map == "shared:maps/freiburg_aces/aces.yaml"
    assert scene.body.goal_tolerance == 0.3 and scene.body.time_limit == 310.0
    assert scene.body.prior.resolution == 0.05
    refined = scene.build("refiner").refine(scene.prior_map())
    planner = scene.build("planner")
    assert planner.name == "lattice"
    path = planner.plan(refined, scene.start, scene.goal)
    elapsed = time.perf_counter() - t0
    xy = path.xy()
    assert np.hypot(*(xy[0] - (scene.start.x, scene.start.y))) < 1e-6
    assert np.hypot(*(xy[-1] - (scene.goal.x, scene.goal.y))) <= scene.body.goal_tolerance
    assert 22.5 * 0.95 <= path.length <= 22.5 * 1.3
    assert elapsed < 10.0, f"{elapsed:.1f} s to load and plan"


def test_bad_real_refs_are_one_clear_error(shared_dir: Path) -> None:
    with pytest.raises(BadInput) as exc:
        load_scene_ref("real:nomap:0")
    msg = exc.value.line()
    assert "no map 'nomap'" in msg and all(n in msg for n in ("freiburg_aces", "freiburg_csail", "tb4_maze"))
    n = len(real_mod.real_pairs("freiburg_aces"))
    with pytest.raises(BadInput, match=rf"'freiburg_aces' has {n} pairs: k = 0-{n - 1}"):
        load_scene_ref("real:freiburg_aces:99")
    with pytest.raises(BadInput, match="holds no start/goal pair 10-40 m apart.*other maps: aws_small_house"):
        load_scene_ref("real:tb3_world:0")


def test_real_refs_parse_label_and_need_the_shared_folder() -> None:
    assert real_mod.parse_real_ref("real:tb4_maze:12") == ("tb4_maze", 12)
    assert real_mod.parse_real_ref("office:3") is None
    for bad in ("real:tb4_maze", "real:tb4_maze:x", "real::1"):
        with pytest.raises(BadInput, match=r"real:<map>:<k>"):
            real_mod.parse_real_ref(bad)
    assert scene_label("real:freiburg_aces:3") == "real_freiburg_aces_3"
    assert Case("real:tb4_maze:0", "paper", "pf").needs_shared()
    assert Case("real:tb4_maze:0", "paper", "pf").id == "real_tb4_maze_0-paper-pf-seed0"


def test_without_the_shared_folder_a_real_ref_says_so(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(real_mod.paths, "shared_dir", lambda: None)
    with pytest.raises(BadInput, match=r"needs the shared maps folder"):
        load_scene_ref("real:freiburg_aces:0")


def test_the_real_maps_sweep_declares_its_held_out_part_and_expands() -> None:
    from gridnav_bullet.experiments.spec import expand, load_spec

    path = Path(__file__).resolve().parents[2] / "sweeps" / "real_maps.yaml"
    text = path.read_text()
    assert "held out" in text.lower()
    spec = load_spec(path)
    maps = {real_mod.parse_real_ref(s)[0] for s in spec.scenes}
    assert maps == {"aws_small_house", "aws_small_warehouse", "freiburg_aces", "freiburg_csail", "tb4_maze"}
    assert {real_mod.parse_real_ref(s)[1] for s in spec.scenes} == {0, 1, 2, 3}
    assert spec.seed_list() == [0, 1, 2, 3] and spec.grid["stack"] == ["paper", "robust", "baseline"]
    assert len(expand(spec, Path("out"))) == 20 * 4 * 3 * 3
