"""Simulation benchmark: world build time, physics step cost, lidar scan cost against a bare rayTestBatch
of the same rays, and the odometry track calibration of urdf/diffbot.urdf.

Run: python benchmarks/bench_sim.py [--repeats 5]
Needs ../shared/maps (the largest shared map is tiled to 1000 x 1700 cells). Prints medians and ratios
against baselines run in the same process.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

from helpers.shared import shared_map_yamls  # noqa: E402

from gridnav_bullet.geometry import Pose2, wrap_angle  # noqa: E402
from gridnav_bullet.grid import OccupancyGrid, load_ros_map  # noqa: E402
from gridnav_bullet.interfaces import Command  # noqa: E402
from gridnav_bullet.sim.lidar import Lidar, LidarParams, beam_angles  # noqa: E402
from gridnav_bullet.sim.robot import DEFAULT_URDF, DriveParams, Robot  # noqa: E402
from gridnav_bullet.sim.world import World, grid_wall_rects  # noqa: E402

BIG_SHAPE = (1700, 1000)  # cells (rows, cols), the brief's 1000 x 1700 map


def median_time(fn: Callable[[], object], repeats: int, inner: int = 1) -> float:
    """Median over ``repeats`` of the mean wall time (s) of ``inner`` calls."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - t0) / inner)
    return statistics.median(times)


def largest_shared_map() -> OccupancyGrid:
    yamls = shared_map_yamls()
    if not yamls:
        raise SystemExit("../shared/maps is absent (set GRIDNAV_SHARED)")
    return max((load_ros_map(y) for y in yamls), key=lambda g: g.prob.size)


def tiled(grid: OccupancyGrid, shape: tuple[int, int]) -> OccupancyGrid:
    reps = (math.ceil(shape[0] / grid.height), math.ceil(shape[1] / grid.width))
    return grid.with_prob(np.tile(grid.prob, reps)[: shape[0], : shape[1]])


def speckled(grid: OccupancyGrid, fraction: float, seed: int = 0) -> OccupancyGrid:
    """The grid with ``fraction`` of its cells set occupied at random (a worst case for merging)."""
    rng = np.random.default_rng(seed)
    return grid.with_prob(np.where(rng.random(grid.shape) < fraction, 1.0, grid.prob).astype(np.float32))


def bench_build(big: OccupancyGrid, repeats: int) -> None:
    print(f"## world build, {big.width} x {big.height} cells at {big.resolution} m")
    for grid, name in ((big, "tiled map"), (speckled(big, 0.01), "tiled map + 1 % random occupied cells")):
        bench_build_one(grid, name, repeats)


def bench_build_one(big: OccupancyGrid, name: str, repeats: int) -> None:
    print(f"### {name}")
    rects = grid_wall_rects(big, 0.65)
    t_merge = median_time(lambda: grid_wall_rects(big, 0.65), repeats)

    def build() -> None:
        World(truth_grid=big).close()

    with World(truth_grid=big) as world:
        meshes = len(world.wall_ids)

    def bare_client() -> None:
        BulletClient(connection_mode=pybullet.DIRECT).disconnect()

    t_build, t_client = median_time(build, repeats), median_time(bare_client, repeats)
    print(f"rectangles: {len(rects)} from {int(big.occupied(0.65).sum())} occupied cells")
    print(f"merge cells -> rects: {t_merge * 1e3:8.1f} ms")
    print(f"World(truth_grid):    {t_build * 1e3:8.1f} ms (limit 1000 ms), {meshes} wall mesh(es)")
    print(f"bare DIRECT client:   {t_client * 1e3:8.1f} ms (ratio build/client {t_build / t_client:.1f})")


def bench_step(big: OccupancyGrid, repeats: int) -> None:
    print("## physics step (robot driving, 240 Hz)")
    with World() as empty, World(truth_grid=big) as walls:
        start = free_start(big)
        rows = []
        for name, world, pose in (("empty floor", empty, Pose2(0, 0, 0)), ("tiled map", walls, start)):
            robot = Robot(world, DEFAULT_URDF, pose, DriveParams(), np.random.default_rng(0))
            robot.apply(Command(0.3, 0.2), 1.0)
            world.step(240)
            rows.append((name, median_time(world.step, repeats, inner=240)))
        base = rows[0][1]
        for name, t in rows:
            print(
                f"{name:12s}: {t * 1e6:7.1f} us/step  ratio {t / base:.2f}  ({1 / (240 * t):.0f}x real time)"
            )


def free_start(grid: OccupancyGrid) -> Pose2:
    dist = np.where(grid.prob == 0.0, grid.distance_field(0.65), 0.0)
    r, c = np.unravel_index(np.argmax(dist), dist.shape)
    x, y = grid.cell_to_world(np.array([r, c]))
    return Pose2(float(x), float(y), 0.0)


def bench_scan(big: OccupancyGrid, repeats: int) -> tuple[float, float]:
    """Print and return (bare rayTestBatch, Lidar.scan) median seconds of 130 beams in a world of ``big``."""
    print("## lidar scan vs a bare rayTestBatch of the same rays (tiled map, 130 beams, 8 m)")
    with World(truth_grid=big) as world:
        robot = Robot(world, DEFAULT_URDF, free_start(big), DriveParams(), np.random.default_rng(0))
        params = LidarParams(beams_min=130, beams_max=130)
        lidar = Lidar(world, robot, params, np.random.default_rng(1))
        starts, ends = lidar.ray_endpoints(lidar.laser_pose(), beam_angles(130))
        starts_l, ends_l = starts.tolist(), ends.tolist()
        mask = world.ray_mask

        def bare() -> None:
            world.client.rayTestBatch(starts_l, ends_l, numThreads=1, collisionFilterMask=mask)

        # interleave the two so that load from other processes hits both alike
        pairs = [
            (median_time(bare, 1, inner=200), median_time(lambda: lidar.scan(0.0), 1, inner=200))
            for _ in range(2 * repeats)
        ]
        t_bare = statistics.median(p[0] for p in pairs)
        t_scan = statistics.median(p[1] for p in pairs)
        hits = int(np.isfinite(lidar.scan(0.0).ranges).sum())
        print(f"bare rayTestBatch: {t_bare * 1e6:7.1f} us")
        print(
            f"Lidar.scan:        {t_scan * 1e6:7.1f} us  ratio {t_scan / t_bare:.2f}  ({hits} of 130 beams hit)"
        )
        return t_bare, t_scan


def calibrate_track(omegas: tuple[float, ...] = (0.5, 1.0, 2.0)) -> None:
    print("## effective track (odometry) on a 4 x (1 m side, quarter turn) square")
    for omega in omegas:
        with World() as world:
            robot = Robot(world, DEFAULT_URDF, Pose2(0, 0, 0), DriveParams(), np.random.default_rng(0))
            wheels0 = robot.wheel_angles()
            turned = square_drive(world, robot, omega)
            d_left, d_right = (robot.wheel_angles() - wheels0) * robot.wheel_radius
            ratio = (d_right - d_left) / turned / robot.track
            odom = robot.read_odometry(world.time).pose
            truth = robot.true_pose()
            print(
                f"omega {omega:3.1f} rad/s: effective/URDF track {ratio:.5f}; odometry error "
                f"{odom.distance_to(truth) * 1e3:5.1f} mm, "
                f"{math.degrees(abs(wrap_angle(odom.theta - truth.theta))):.3f} deg"
            )


def square_drive(world: World, robot: Robot, omega: float) -> float:
    """Drive a square at the 20 Hz control rate; returns the total true heading change (rad, unwrapped)."""
    per, dt = 12, 1.0 / 20.0
    turned, prev = 0.0, robot.true_pose().theta

    def go(cmd: Command, seconds: float) -> None:
        nonlocal turned, prev
        for _ in range(int(round(seconds / dt))):
            robot.apply(cmd, dt)
            world.step(per)
            robot.read_odometry(world.time)
            theta = robot.true_pose().theta
            turned += float(wrap_angle(theta - prev))
            prev = theta

    for _ in range(4):
        go(Command(0.4, 0.0), 2.5)
        go(Command.stop(), 0.5)
        go(Command(0.0, omega), math.pi / 2 / omega)
        go(Command.stop(), 0.5)
    return turned


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    source = largest_shared_map()
    big = tiled(source, BIG_SHAPE)
    print(f"source map: {source.width} x {source.height} cells, tiled to {big.width} x {big.height}")
    bench_build(big, args.repeats)
    bench_step(big, args.repeats)
    bench_scan(big, args.repeats)
    calibrate_track()


if __name__ == "__main__":
    main()
