"""World: wall meshes from rectangles and grids, obstacles, the clock, parameters (real pybullet)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.shared import shared_map_yamls

from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid, load_ros_map, rasterize_rects
from gridnav_bullet.registry import parse_params
from gridnav_bullet.sim import world as world_mod
from gridnav_bullet.sim.robot import DEFAULT_URDF, DriveParams, Robot
from gridnav_bullet.sim.world import ObstacleOverlap, World, WorldParams, box_mesh, grid_wall_rects

RAY_HEIGHT = 0.3  # m


def cast(world: World, start: tuple[float, float], angles: np.ndarray, length: float) -> np.ndarray:
    """(B,) distances (m) to the first hit along horizontal rays from start; inf for no hit."""
    s = np.array([[start[0], start[1], RAY_HEIGHT]] * len(angles))
    e = s + length * np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=-1)
    hits = world.client.rayTestBatch(s, e, collisionFilterMask=world.ray_mask)
    return np.array([h[2] * length if h[0] >= 0 else np.inf for h in hits])


def march(
    grid: OccupancyGrid, start: tuple[float, float], angle: float, length: float, threshold: float
) -> float:
    """Oracle: exact distance along a ray to where it enters the first grid cell with p >= threshold.

    The ray is cut at every crossing of a cell edge; each piece lies in one cell (its midpoint's), so a corner
    clipped by a fraction of a millimetre counts as it does for the wall mesh.
    """
    dx, dy = math.cos(angle), math.sin(angle)
    x0, y0 = grid.origin
    res = grid.resolution
    cuts = [np.array([0.0, length])]
    for o, s, d in ((x0, start[0], dx), (y0, start[1], dy)):
        if abs(d) > 1e-12:
            lo, hi = sorted((s, s + length * d))
            k = np.arange(math.ceil((lo - o) / res), math.floor((hi - o) / res) + 1)
            cuts.append((o + k * res - s) / d)
    t = np.unique(np.clip(np.concatenate(cuts), 0.0, length))
    mid = 0.5 * (t[:-1] + t[1:])
    rc = grid.world_to_cell(np.stack([start[0] + mid * dx, start[1] + mid * dy], axis=-1))
    inside = grid.in_bounds(rc)
    occ = np.zeros(len(mid), bool)
    occ[inside] = grid.prob[rc[inside, 0], rc[inside, 1]] >= threshold
    return float(t[:-1][np.argmax(occ)]) if occ.any() else math.inf


@pytest.fixture
def world():
    w = World([(2.0, -1.0, 3.0, 1.0)])
    yield w
    w.close()


def test_box_mesh_triangles_face_outwards() -> None:
    rects = np.array([[0.0, 0.0, 1.0, 2.0], [3.0, -1.0, 3.5, 0.5]])
    verts, idx = box_mesh(rects, 0.0, 0.6)
    assert verts.shape == (16, 3) and idx.shape == (60,)
    tri = verts[idx.reshape(-1, 3)]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    box = np.repeat(np.arange(2), 10)
    centre = np.stack([(rects[:, 0] + rects[:, 2]) / 2, (rects[:, 1] + rects[:, 3]) / 2, [0.3, 0.3]], -1)
    outward = np.einsum("ij,ij->i", normal, tri.mean(axis=1) - centre[box])
    assert np.all(outward > 0)
    # each box's faces cover its surface but the bottom exactly
    area = 0.5 * np.linalg.norm(normal, axis=1)
    w, d, h = rects[:, 2] - rects[:, 0], rects[:, 3] - rects[:, 1], 0.6
    np.testing.assert_allclose(np.bincount(box, area), w * d + 2 * (w * h + d * h))


def test_grid_wall_rects_cover_exactly_the_occupied_cells() -> None:
    rng = np.random.default_rng(3)
    prob = (rng.random((40, 60)) < 0.2).astype(np.float32) * rng.uniform(0.5, 1.0, (40, 60)).astype(
        np.float32
    )
    grid = OccupancyGrid(prob, 0.05, (-1.0, 2.0))
    rects = grid_wall_rects(grid, 0.65)
    back = rasterize_rects(rects, 0.05, (-1.0, 2.0, -1.0 + 60 * 0.05, 2.0 + 40 * 0.05))
    np.testing.assert_array_equal(back.prob >= 0.5, grid.occupied(0.65))


def test_rays_hit_wall_rectangles_at_analytic_distance(world: World) -> None:
    angles = np.linspace(-0.4, 0.4, 9)
    d = cast(world, (0.0, 0.0), angles, 8.0)
    np.testing.assert_allclose(d, 2.0 / np.cos(angles), atol=1e-4)
    assert np.all(np.isinf(cast(world, (0.0, 0.0), np.array([math.pi, math.pi / 2]), 8.0)))
    assert len(world.obstacle_ids) == 1 and world.floor_id not in world.obstacle_ids


def test_empty_world_has_no_wall_body() -> None:
    with World() as w:
        assert w.obstacle_ids == ()
        assert np.all(np.isinf(cast(w, (0.0, 0.0), np.linspace(-3, 3, 12), 8.0)))


def test_walls_are_split_only_beyond_the_mesh_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(world_mod, "MAX_BOXES_PER_MESH", 10)
    rects = [(2.0 + i, -0.5 + 2 * j, 2.5 + i, 0.5 + 2 * j) for i in range(5) for j in range(5)]
    with World(rects) as w:
        assert len(w.wall_ids) == 3
        # one ray through each row of boxes hits the first box of that row
        d = cast(w, (0.0, 0.0), np.arctan2(2.0 * np.arange(5), 2.0), 20.0)
        np.testing.assert_allclose(d, np.hypot(2.0, 2.0 * np.arange(5)), rtol=0.03)


@pytest.mark.parametrize("yaml_path", shared_map_yamls(), ids=lambda p: p.parent.name)
def test_rays_hit_grid_walls_where_the_grid_says(yaml_path) -> None:
    grid = load_ros_map(yaml_path)
    with World(truth_grid=grid, grid_threshold=0.65) as w:
        assert len(w.wall_ids) == 1
        # starts: known-free cells 0.4-1.5 m from the nearest wall, drawn with a fixed seed. (The cell farthest
        # from any wall is a poor start on a large map: in MIT CSAIL it lies 4.7 m from every wall and 32 of
        # 36 rays of 8 m hit nothing.)
        clearance = np.where(grid.prob == 0.0, grid.distance_field(0.65), 0.0)
        rows, cols = np.nonzero((clearance >= 0.4) & (clearance <= 1.5))
        pick = np.random.default_rng(0).choice(len(rows), size=4, replace=False)
        angles = np.linspace(-math.pi, math.pi, 36, endpoint=False)
        for r, c in zip(rows[pick], cols[pick], strict=True):
            start = tuple(grid.cell_to_world(np.array([r, c])))
            got = cast(w, start, angles, 8.0)
            want = np.array([march(grid, start, a, 8.0, 0.65) for a in angles])
            np.testing.assert_array_equal(np.isinf(got), np.isinf(want), err_msg=f"start {start}")
            hit = np.isfinite(want)
            assert hit.sum() >= 12, f"start {start}: only {hit.sum()} of 36 rays hit a wall within 8 m"
            np.testing.assert_allclose(got[hit], want[hit], atol=0.002, err_msg=f"start {start}")


def test_spawned_box_is_seen_at_once_and_removed(world: World) -> None:
    body = world.spawn_box((1.0, -0.2, 1.2, 0.2), height=0.5)
    assert world.obstacle_ids[-1] == body
    assert cast(world, (0.0, 0.0), np.array([0.0]), 8.0)[0] == pytest.approx(1.0, abs=1e-4)
    world.remove(body)
    assert body not in world.obstacle_ids
    assert cast(world, (0.0, 0.0), np.array([0.0]), 8.0)[0] == pytest.approx(2.0, abs=1e-4)
    with pytest.raises(KeyError):
        world.remove(world.wall_ids[0])


def test_spawn_inside_keep_clear_circle_raises_and_spawns_nothing(world: World) -> None:
    before = world.client.getNumBodies()
    with pytest.raises(ObstacleOverlap):
        world.spawn_box((0.9, 0.9, 1.5, 1.5), keep_clear=[(0.0, 0.0, 1.3)])  # corner at 1.27 m
    assert world.client.getNumBodies() == before
    world.spawn_box((0.95, 0.95, 1.5, 1.5), keep_clear=[(0.0, 0.0, 1.3)])  # corner at 1.34 m


def test_box_spawned_on_the_robot_raises(world: World) -> None:
    robot = Robot(world, DEFAULT_URDF, Pose2(0.0, 0.0, 0.0), DriveParams(), np.random.default_rng(0))
    before = world.client.getNumBodies()
    with pytest.raises(ObstacleOverlap):
        world.spawn_box((0.2, -0.1, 0.6, 0.1))  # overlaps the front of the 0.5 m base
    assert world.client.getNumBodies() == before
    world.step(10)
    assert robot.true_pose().distance_to(Pose2(0.0, 0.0)) < 1e-3
    world.spawn_box((0.3, -0.1, 0.6, 0.1))  # 5 cm in front of it: allowed


def test_moving_box_moves_at_its_velocity(world: World) -> None:
    body = world.spawn_moving_box((-3.0, -0.2, -2.6, 0.2), (0.5, -0.25))
    world.step(240)
    (x, y, _), _ = world.client.getBasePositionAndOrientation(body)
    assert (x, y) == pytest.approx((-2.8 + 0.5, -0.25), abs=1e-5)
    assert world.time == pytest.approx(1.0)


def test_clock_counts_steps() -> None:
    with World(params=WorldParams(timestep=0.01)) as w:
        w.step(3)
        w.step()
        assert w.time == 4 * 0.01


@pytest.mark.parametrize("iterations", [50, 7])
def test_solver_iterations_reach_pybullet(iterations: int) -> None:
    with World(params=WorldParams(solver_iterations=iterations)) as w:
        assert w.client.getPhysicsEngineParameters()["numSolverIterations"] == iterations


def test_gui_without_display_is_bad_input(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(BadInput) as exc:
        World(params=WorldParams(gui=True))
    assert exc.value.field == "--gui"


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("timestep", 0.0),
        ("timestep", 1.0),
        ("wall_height", -0.1),
        ("floor_friction", -1.0),
        ("solver_iterations", 0),
        ("solver_iterations", 2.5),
    ],
)
def test_bad_world_params_name_the_field(key: str, value: float) -> None:
    with pytest.raises(BadInput) as exc:
        parse_params(WorldParams, {key: value})
    assert exc.value.field == key


@pytest.mark.parametrize("rect", [(1.0, 0.0, 0.5, 1.0), (0.0, 0.0, 1.0), (0.0, 0.0, math.nan, 1.0)])
def test_bad_rectangles_are_bad_input(rect) -> None:
    with pytest.raises(BadInput):
        World([rect])
