"""The planners' test bed: a planner built by registry name, the rooms-with-doorways and walled-off maps,
and the independent oracle of what the 0.5 m square body physically does along a path (every segment
swept, every node's twist turned, against the occupied cells). Used by tests/planning/ and
tests/stack/test_robust_arrive.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gridnav_bullet import registry
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid, rasterize_rects
from gridnav_bullet.interfaces import ComponentContext, Path, Planner, RobotGeometry
from gridnav_bullet.planning.fields import guaranteed_clearance

ROBOT = RobotGeometry()


def make_planner(name: str, **params: object) -> Planner:
    """The registered planner ``name`` with ``params``, for the default robot, its rng seeded 0."""
    ctx = ComponentContext(rng=np.random.default_rng(0), robot=ROBOT)
    return registry.create("planner", {"type": name, **params}, ctx)


def rooms_map(door: float = 1.0, size: float = 10.0, res: float = 0.05) -> OccupancyGrid:
    """A size x size m square cut into four rooms by two 0.1 m walls, each wall with one doorway of ``door`` m
    in each half (so every room connects to its two neighbours)."""
    s, t = size, 0.1
    m = s / 2
    rects = [(0, 0, s, t), (0, s - t, s, s), (0, 0, t, s), (s - t, 0, s, s)]
    for lo, hi in ((0.0, m), (m, s)):
        c = 0.5 * (lo + hi)
        rects += [(m - t / 2, lo, m + t / 2, c - door / 2), (m - t / 2, c + door / 2, m + t / 2, hi)]
        rects += [(lo, m - t / 2, c - door / 2, m + t / 2), (c + door / 2, m - t / 2, hi, m + t / 2)]
    return rasterize_rects(rects, res, (0.0, 0.0, s, s))


def occupied_at(grid: OccupancyGrid, xy: np.ndarray) -> np.ndarray:
    """(N,) bool: the point lies in an occupied cell or off the map."""
    rc = grid.world_to_cell(xy)
    inside = grid.in_bounds(rc)
    r = np.clip(rc[:, 0], 0, grid.height - 1)
    c = np.clip(rc[:, 1], 0, grid.width - 1)
    return ~inside | grid.occupied()[r, c]


def body_points(inflate: float, step: float) -> np.ndarray:
    """(M, 2) points covering the robot's rectangle inflated by ``inflate`` (m; may be negative), every
    ``step`` m, its outline included, in the body frame."""
    hx, hy = ROBOT.half_extent[0] + inflate, ROBOT.half_extent[1] + inflate
    u, v = np.meshgrid(
        np.linspace(-hx, hx, int(2 * hx / step) + 2), np.linspace(-hy, hy, int(2 * hy / step) + 2)
    )
    return np.stack([u.ravel(), v.ravel()], axis=-1)


def posed(body: np.ndarray, x: float, y: float, th: float) -> np.ndarray:
    """Body-frame points ``body`` (M, 2) placed at (x, y) (m) with heading th (rad)."""
    c, s = math.cos(th), math.sin(th)
    return body @ np.array([[c, s], [-s, c]]) + (x, y)


def body_collisions(
    grid: OccupancyGrid, path: Path, inflate: float, start_heading: float | None = None
) -> list[str]:
    """Independent oracle of what the body physically does: sample the robot's rectangle (inflated by
    ``inflate``) every quarter cell along every segment, heading along the segment, and at every node turn it
    in place through every heading between the segment into the node and the segment out of it (the
    shorter way; at the start from ``start_heading``, when given)."""
    step = grid.resolution / 4
    body = body_points(inflate, step)
    problems = []
    xy = path.xy()
    d = np.diff(xy, axis=0)
    seg_heads = np.arctan2(d[:, 1], d[:, 0])
    for k, (x, y) in enumerate(xy):
        before = start_heading if k == 0 else seg_heads[k - 1]
        after = seg_heads[k] if k < len(seg_heads) else None
        if before is None or after is None:
            continue
        turn = math.atan2(math.sin(after - before), math.cos(after - before))
        reach = np.hypot(*ROBOT.half_extent)
        n = max(2, int(abs(turn) * reach / step) + 2)
        for th in before + np.linspace(0.0, turn, n):
            if occupied_at(grid, posed(body, x, y, th)).any():
                problems.append(
                    f"node {k} at ({x:.2f}, {y:.2f}): the body turning {turn:+.2f} rad hits an obstacle"
                )
                break
    for k in range(len(xy) - 1):
        a = xy[k]
        length = float(np.hypot(*d[k]))
        for t in np.linspace(0, 1, max(2, int(length / step) + 1)):
            if occupied_at(grid, posed(body, *(a + t * d[k]), seg_heads[k])).any():
                problems.append(f"segment {k}: body hits an obstacle at t={t:.2f}")
                break
    return problems


def body_inflation(grid: OccupancyGrid, margin: float = 0.0) -> float:
    """What the clearance rule guarantees beyond the body on this grid (m; negative: the lookup's
    discretization may let the body come that much closer than its outline, see fields.guaranteed_clearance):
    a lookup requirement of half width + one cell + margin."""
    return guaranteed_clearance(grid, ROBOT.inradius + grid.resolution + margin) - ROBOT.inradius


def assert_valid(grid: OccupancyGrid, path: Path, start: Pose2, goal: Pose2) -> None:
    """The invariants every planner keeps: the path starts at ``start``, ends in the goal region, its
    length is its polyline's, every node has a precision in (0, 1] and a speed, and the body passes."""
    assert path.nodes[0].x == pytest.approx(start.x) and path.nodes[0].y == pytest.approx(start.y)
    end = path.nodes[-1]
    goal_radius = path.info.get("goal_radius", 0.0)
    assert math.hypot(end.x - goal.x, end.y - goal.y) <= goal_radius + 1e-9
    xy = path.xy()
    assert path.length == pytest.approx(float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1))))
    assert path.length >= math.hypot(goal.x - start.x, goal.y - start.y) - goal_radius - 1e-9
    assert len(path.nodes) >= 2
    for n in path.nodes:
        assert 0.0 < n.precision <= 1.0 and n.speed > 0.0
    assert body_collisions(grid, path, body_inflation(grid), start.theta) == []


def walled_off_goal_map() -> OccupancyGrid:
    """A 10 m room whose corner (x, y > 6 m) is closed: a goal there is free but unreachable."""
    rects = [
        (0, 0, 10, 0.1),
        (0, 9.9, 10, 10),
        (0, 0, 0.1, 10),
        (9.9, 0, 10, 10),
        (6, 6, 10, 6.1),
        (6, 6, 6.1, 10),
    ]
    return rasterize_rects(rects, 0.05, (0.0, 0.0, 10.0, 10.0))
