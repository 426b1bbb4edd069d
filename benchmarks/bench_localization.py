"""Benchmark the particle filter: one step = predict + correct + resample, N particles x B beams.

The vectorized filter (gridnav_bullet.localization.particle_filter) is timed against a naive version in
the same process: a Python loop over particles, each scored with numpy over its beams through
OccupancyGrid.world_to_cell, and filterpy's loop-based systematic_resample. Budgets: at most
1.0 ms for 1000 x 140 and 5.0 ms for 5000 x 140 on the project's 2-core machine.

With --accuracy it also measures what the tests bound (the room of tests/helpers/localizer_room.py,
no physics): the tracking error along the test route and the scans needed to recover a teleported robot,
over several seeds, and the EKF localizer's tracking error and NEES on the same route, as Markdown
tables for docs/localization.md.

With --cpu SCENE ... it runs each scene (closed loop, no log) once per seed with the particle filter and
once with the EKF localizer (``localizer.type=ekf``), interleaved in this process, and prints each
localizer's CPU per simulated second (time.process_time around every call the runner makes: predict,
correct, estimate, health, update_map) and their ratio, EKF / particle filter.

With --logs DIR ... it reads every run log below the folders and prints, per scene and localizer, the
outcomes and the pooled position and heading error (RMS, 95th percentile, max: what ``gridnav play LOG
--json`` prints per run) and the NEES of the logged covariance (3 dof: mean 3, 5 % of the steps above
7.81 when the covariance is consistent with the error), for docs/localization.md.

Run:  python benchmarks/bench_localization.py [--repeats 200] [--naive-repeats 5] [--accuracy]
      python benchmarks/bench_localization.py --cpu scene1 scene3 --seeds 2
      python benchmarks/bench_localization.py --logs out/ekf out/particle_filter
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from collections import Counter
from pathlib import Path

import filterpy.monte_carlo as fmc
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # run from a checkout, not installed
sys.path.insert(0, str(REPO / "tests"))

from helpers.localizer_room import (  # noqa: E402
    RESOLUTION,
    ROOM_RECTS,
    ROUTE,
    drifting_odometry,
    errors,
    lidar,
    room,
    route_poses,
)

from gridnav_bullet.geometry import Pose2, wrap_angle  # noqa: E402
from gridnav_bullet.grid import OccupancyGrid, rasterize_rects  # noqa: E402
from gridnav_bullet.interfaces import ComponentContext, Odometry, Scan  # noqa: E402
from gridnav_bullet.localization.kalman import make_ekf  # noqa: E402
from gridnav_bullet.localization.particle_filter import ParticleFilter, make_particle_filter  # noqa: E402
from gridnav_bullet.localization.raycast import synthesize_scan  # noqa: E402
from gridnav_bullet.recording import read  # noqa: E402
from gridnav_bullet.run.runner import run  # noqa: E402
from gridnav_bullet.scene import load_scene  # noqa: E402

BEAMS = 140
BUDGET_MS = {1000: 1.0, 5000: 5.0}
WALLS = [
    (0, 0, 20, 0.2),
    (0, 19.8, 20, 20),
    (0, 0, 0.2, 20),
    (19.8, 0, 20, 20),
    (6, 5, 8, 9),
    (12, 11, 16, 12),
]


def scene() -> tuple[OccupancyGrid, Pose2, Scan]:
    """A 20 x 20 m room at 5 cm (400 x 400 cells) and a 140-beam scan from its middle."""
    grid = rasterize_rects(WALLS, 0.05, (0.0, 0.0, 20.0, 20.0))
    pose = Pose2(10.0, 10.0, 0.3)
    angles = np.linspace(-math.pi, math.pi, BEAMS, endpoint=False)
    return grid, pose, synthesize_scan(grid, pose, angles, range_max=20.0, range_min=0.05)


def vectorized(n: int, model: str, grid: OccupancyGrid, pose: Pose2) -> ParticleFilter:
    # resample_threshold 1.0: every step resamples, so resampling is always in the timing; update_min_d 0:
    # every scan updates (the update gate would skip these 1 cm steps); max_beams 0: all B beams
    params = {"particles": n, "model": model, "resample_threshold": 1.0, "max_beams": 0, "update_min_d": 0.0}
    pf = make_particle_filter(params, ComponentContext(rng=np.random.default_rng(0)))
    pf.reset(pose, grid)
    return pf


def time_vectorized(pf: ParticleFilter, scan: Scan, repeats: int) -> list[float]:
    odoms = [Odometry(0.0, Pose2(0.01 * (k % 2), 0.0, 0.0), 0.0, 0.0) for k in range(2)]
    pf.predict(odoms[1])
    out = []
    for k in range(repeats):
        t0 = time.perf_counter()
        pf.predict(odoms[k % 2])
        pf.correct(scan)
        out.append(time.perf_counter() - t0)
    return out


def naive_step(
    particles: np.ndarray, grid: OccupancyGrid, scan: Scan, rng: np.random.Generator
) -> np.ndarray:
    """The same step written the obvious way: one particle at a time."""
    field = np.minimum(grid.distance_field(), 1.0)
    points = scan.points_in_base()
    weights = np.empty(particles.shape[0])
    for i in range(particles.shape[0]):
        x, y, th = particles[i]
        th += 0.01 * rng.standard_normal()
        x, y = x + 0.01 * math.cos(th), y + 0.01 * math.sin(th)
        particles[i] = (x, y, th)
        c, s = math.cos(th), math.sin(th)
        world = np.column_stack(
            [x + c * points[:, 0] - s * points[:, 1], y + s * points[:, 0] + c * points[:, 1]]
        )
        rc = grid.world_to_cell(world)
        inside = grid.in_bounds(rc)
        d = np.full(points.shape[0], 1.0)
        d[inside] = field[rc[inside, 0], rc[inside, 1]]
        weights[i] = 1.0 / (d.mean() + 0.025)
    weights /= weights.sum()
    return particles[fmc.systematic_resample(weights)]


def time_naive(n: int, pose: Pose2, grid: OccupancyGrid, scan: Scan, repeats: int) -> list[float]:
    rng = np.random.default_rng(0)
    particles = pose.as_array() + rng.normal(0, 0.1, (n, 3))
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        particles = naive_step(particles, grid, scan, rng)
        out.append(time.perf_counter() - t0)
    return out


#: two boxes the filter's map does not hold, 0.4 m beside the test route
UNMAPPED = [(3.0, 0.3, 3.5, 0.6), (0.5, 2.0, 1.0, 2.6)]


def tracking_row(
    model: str, seed: int, particles: int = 500, unmapped: bool = False
) -> tuple[float, float, float, float, int]:
    """The test route with drifting odometry, the start told 0.25 m / 0.1 rad off (told the truth when
    ``unmapped``, and the scans also see UNMAPPED). Returns, over the steps after the first 3 s: max and
    mean position error (m), max heading error (deg); the odometry-only final error (m); the steps lost."""
    grid, truth = room(), route_poses(ROUTE)
    world = rasterize_rects([*ROOM_RECTS, *UNMAPPED], RESOLUTION, (0.0, 0.0, 8.0, 6.0)) if unmapped else grid
    rng = np.random.default_rng(seed)
    odom = drifting_odometry(truth, rng)
    pf = make_particle_filter(
        {"model": model, "particles": particles}, ComponentContext(rng=np.random.default_rng(seed + 1))
    )
    pf.reset(truth[0].compose(Pose2(0.0, 0.0, 0.0) if unmapped else Pose2(0.2, -0.15, 0.1)), grid)
    err, lost = [], 0
    for k, (pose, o) in enumerate(zip(truth, odom, strict=True)):
        pf.predict(o)
        if k % 2 == 0:
            pf.correct(lidar(world, pose, o.stamp, rng))
        estimate = pf.estimate()
        err.append(errors(estimate.pose, pose))
        lost += estimate.lost
    e = np.array(err)[60:]
    odom_final = truth[0].compose(odom[-1].pose).distance_to(truth[-1])
    return float(e[:, 0].max()), float(e[:, 0].mean()), math.degrees(float(e[:, 1].max())), odom_final, lost


def ekf_tracking_row(seed: int, **params: object) -> tuple[float, float, float, float, float]:
    """tracking_row's route and start error with the EKF localizer. Returns, after the first 3 s: max
    and mean position error (m), max heading error (deg), mean NEES (3 dof) and the share of steps with
    NEES above 7.81 (chi-square 3 dof at 0.95)."""
    grid, truth = room(), route_poses(ROUTE)
    rng = np.random.default_rng(seed)
    odom = drifting_odometry(truth, rng)
    kf = make_ekf(dict(params), ComponentContext(rng=np.random.default_rng(seed + 1)))
    kf.reset(truth[0].compose(Pose2(0.2, -0.15, 0.1)), grid)
    err, nees = [], []
    for k, (pose, o) in enumerate(zip(truth, odom, strict=True)):
        kf.predict(o)
        if k % 2 == 0:
            kf.correct(lidar(grid, pose, o.stamp, rng))
        e = kf.estimate()
        err.append(errors(e.pose, pose))
        d = np.array([e.pose.x - pose.x, e.pose.y - pose.y, float(wrap_angle(e.pose.theta - pose.theta))])
        nees.append(float(d @ np.linalg.solve(e.covariance, d)))
    a, n = np.array(err)[60:], np.array(nees)[60:]
    return (
        float(a[:, 0].max()),
        float(a[:, 0].mean()),
        math.degrees(float(a[:, 1].max())),
        float(n.mean()),
        float((n > 7.81).mean()),
    )


def teleport_row(model: str, seed: int, particles: int = 1000, scans: int = 80) -> tuple[int | None, float]:
    """20 scans at a, then scans from b with odometry standing still. Returns the scans after the jump
    until the filter is not lost and within 0.15 m of b (None: not within ``scans``), and the final error."""
    grid = room()
    a, b = Pose2(1.0, 1.0, 0.0), Pose2(4.0, 3.3, 2.0)
    rng = np.random.default_rng(seed)
    pf = make_particle_filter(
        {"model": model, "particles": particles}, ComponentContext(rng=np.random.default_rng(seed + 1))
    )
    pf.reset(Pose2(1.2, 0.8, 0.1), grid)
    odom = Odometry(0.0, Pose2(0.0, 0.0, 0.0), 0.0, 0.0)
    recovered = None
    for k in range(20 + scans):
        pf.predict(odom)
        pf.correct(lidar(grid, a if k < 20 else b, 0.1 * k, rng))
        e = pf.estimate()
        if k >= 20 and recovered is None and not e.lost and e.pose.distance_to(b) < 0.15:
            recovered = k - 20
    return recovered, pf.estimate().pose.distance_to(b)


def ekf_accuracy(seeds: range) -> None:
    print("\nThe EKF localizer on the route (after 3 s), with and without the map-bias state:\n")
    print(
        "| variant | seed | max pos. error (m) | mean pos. error (m) | max heading error (deg) | NEES mean | NEES > 7.81 |"
    )
    print("|---|---|---|---|---|---|---|")
    for label, params in (("ekf", {}), ("ekf map_bias_length=0.001", {"map_bias_length": 1e-3})):
        for seed in seeds:
            mx, mean, head, nees, over = ekf_tracking_row(seed, **params)
            print(
                f"| {label} | {seed} | {mx:.3f} | {mean:.3f} | {head:.2f} | {nees:.2f} | {100 * over:.0f} % |"
            )


def accuracy(seeds: range) -> None:
    for unmapped in (False, True):
        print(f"\nTracking the route{' with two unmapped boxes in view' if unmapped else ''} (after 3 s):\n")
        print(
            "| model | seed | max pos. error (m) | mean pos. error (m) | max heading error (deg) "
            "| odometry only (m) | steps lost |"
        )
        print("|---|---|---|---|---|---|---|")
        for model in ("paper", "likelihood_field"):
            for seed in seeds:
                mx, mean, head, odo, lost = tracking_row(model, seed, unmapped=unmapped)
                print(f"| {model} | {seed} | {mx:.3f} | {mean:.3f} | {head:.2f} | {odo:.2f} | {lost} |")
    ekf_accuracy(seeds)
    print("\nTeleported robot (scans jump from a to b, odometry still):\n")
    print("| model | seed | scans to recover | final error (m) |")
    print("|---|---|---|---|")
    for model in ("paper", "likelihood_field"):
        for seed in seeds:
            rec, final = teleport_row(model, seed)
            print(f"| {model} | {seed} | {'not within 80' if rec is None else rec} | {final:.3f} |")


class TimedLocalizer:
    """Forwards every call to ``inner`` and sums its CPU time (time.process_time), reset excluded. Exposes
    exactly the inner's methods, so the runner's optional-protocol checks (ParticleSource, MapAware,
    health) see what they would see on the inner."""

    def __init__(self, inner: object) -> None:
        self.inner = inner
        self.cpu = 0.0

    def reset(self, *args: object) -> None:
        self.inner.reset(*args)  # type: ignore[attr-defined]

    def __getattr__(self, name: str) -> object:
        fn = getattr(self.inner, name)

        def timed(*args: object) -> object:
            t0 = time.process_time()
            out = fn(*args)
            self.cpu += time.process_time() - t0
            return out

        return timed


LOCALIZERS = ("particle_filter", "ekf")


def cpu_per_sim_second(scenes: list[str], seeds: range) -> None:
    """Each scene and seed with both localizers, interleaved; CPU ms per simulated second and the ratio."""
    print("| scene | seed | outcomes (PF / EKF) | PF ms / sim s | EKF ms / sim s | EKF / PF |")
    print("|---|---|---|---|---|---|")
    totals = {loc: [0.0, 0.0] for loc in LOCALIZERS}
    for name in scenes:
        for seed in seeds:
            cells = {}
            for loc in LOCALIZERS:
                scene = load_scene(name, [f"localizer.type={loc}"])
                probe = TimedLocalizer(scene.build("localizer", seed=seed))
                result = run(scene, seed=seed, record=False, components={"localizer": probe})
                sim = result.metrics.sim_time
                cells[loc] = (result.outcome, 1e3 * probe.cpu / sim)
                totals[loc][0] += probe.cpu
                totals[loc][1] += sim
            (o_pf, c_pf), (o_kf, c_kf) = cells["particle_filter"], cells["ekf"]
            print(f"| {name} | {seed} | {o_pf} / {o_kf} | {c_pf:.2f} | {c_kf:.2f} | {c_kf / c_pf:.2f} |")
    pf, kf = (1e3 * totals[loc][0] / totals[loc][1] for loc in LOCALIZERS)
    print(f"| all | | | {pf:.2f} | {kf:.2f} | {kf / pf:.2f} |")
    print("ratio = EKF CPU / particle filter CPU per simulated second, same scenes and seeds, same process")


def log_errors(path: Path) -> tuple[str, str, str, np.ndarray, np.ndarray, np.ndarray]:
    """(scene, localizer type, outcome, position error (m), |heading error| (rad), NEES) of one log."""
    log = read(path)
    scene = str(log.metadata.get("scene", path.parent.name))
    err = log.localization_error
    est, cov = log.pose_estimate.xyt, log.covariance.covariance
    truth = log.pose_true.xyt
    d = np.column_stack([est[:, :2] - truth[:, :2], wrap_angle(est[:, 2] - truth[:, 2])])
    nees = np.einsum("ni,ni->n", d, np.linalg.solve(cov, d[..., None])[..., 0])
    outcome = log.outcome["outcome"] if log.outcome else "unfinished"
    return scene, log.metadata.get("localizer", "?"), outcome, err.position, np.abs(err.heading), nees


def error_table(folders: list[str]) -> None:
    """Per scene and localizer: outcomes, pooled error and NEES of every log below ``folders``."""
    rows: dict[tuple[str, str], list] = {}
    for folder in folders:
        for path in sorted(Path(folder).rglob("*.mcap")):
            scene, loc, outcome, pos, head, nees = log_errors(path)
            rows.setdefault((scene, loc), []).append((outcome, pos, head, nees))
    print(
        "| scene | localizer | runs: outcomes | pos RMS (m) | pos p95 (m) | pos max (m) | heading RMS (deg) "
        "| heading p95 (deg) | heading max (deg) | NEES mean | NEES > 7.81 |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for (scene, loc), runs in sorted(rows.items()):
        outcomes = Counter(r[0] for r in runs)
        pos, head, nees = (np.concatenate([r[k] for r in runs]) for k in (1, 2, 3))
        deg = np.degrees(head)
        print(
            f"| {scene} | {loc} | {len(runs)}: {', '.join(f'{k} {v}' for k, v in sorted(outcomes.items()))} "
            f"| {math.sqrt(np.mean(pos**2)):.3f} | {np.percentile(pos, 95):.3f} | {pos.max():.3f} "
            f"| {math.sqrt(np.mean(deg**2)):.2f} | {np.percentile(deg, 95):.2f} | {deg.max():.2f} "
            f"| {nees.mean():.1f} | {100 * (nees > 7.81).mean():.0f} % |"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--naive-repeats", type=int, default=5)
    parser.add_argument(
        "--accuracy",
        nargs="?",
        const="all",
        choices=("all", "ekf"),
        help="also measure tracking and recovery (ekf: only the EKF localizer's table, without the timing)",
    )
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--cpu", nargs="+", metavar="SCENE", help="CPU per simulated second, EKF against PF")
    parser.add_argument(
        "--logs", nargs="+", metavar="DIR", help="error and NEES tables of the logs below DIR"
    )
    args = parser.parse_args()
    if args.logs:
        error_table(args.logs)
        return
    if args.cpu:
        cpu_per_sim_second(args.cpu, range(args.seeds))
        return
    if args.accuracy == "ekf":
        ekf_accuracy(range(args.seeds))
        return
    grid, pose, scan = scene()
    print(f"map {grid.width} x {grid.height} cells at {grid.resolution} m; B = {int(scan.valid.sum())} beams")
    print(
        f"{'model':>16} {'N':>5} {'B':>4} {'median ms':>10} {'min ms':>8} {'budget':>7} {'naive ms':>9} {'ratio':>7}"
    )
    naive_ms: dict[int, float] = {}
    for model in ("paper", "likelihood_field"):
        for n, budget in BUDGET_MS.items():
            times = time_vectorized(vectorized(n, model, grid, pose), scan, args.repeats)
            if n not in naive_ms:
                naive_ms[n] = 1e3 * statistics.median(time_naive(n, pose, grid, scan, args.naive_repeats))
            med, best = 1e3 * statistics.median(times), 1e3 * min(times)
            verdict = "ok" if med <= budget else "OVER"
            print(
                f"{model:>16} {n:>5} {BEAMS:>4} {med:>10.3f} {best:>8.3f} {budget:>5.1f} {verdict:<2}"
                f"{naive_ms[n]:>8.1f} {naive_ms[n] / med:>6.0f}x"
            )
    print(
        "ratio = naive per-particle loop (paper weight, filterpy resampling) / vectorized median, same process"
    )
    if args.accuracy:
        accuracy(range(args.seeds))


if __name__ == "__main__":
    main()
