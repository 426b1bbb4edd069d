"""The one benchmark of gridnav_bullet: every figure with a ratio against a baseline run in the same process.

Sections (all by default, or one with --only):
  run       full run of scene1 (paper stack, particle filter 1000) against bare physics stepping of the same
            World and Robot for the same simulated time; stack overhead / physics; recording on and off
  lidar     Lidar.scan against a bare rayTestBatch of the same rays (benchmarks/bench_sim.py)
  pf        particle filter step, 1000 and 5000 particles x 140 beams, against a per-particle loop
            (benchmarks/bench_localization.py)
  refine    refiners on 400 x 400 and 1000 x 1700 maps against the plain threshold (benchmarks/bench_refine.py)
  planning  lattice and grid_astar against scikit-image's route_through_array; length / geodesic limit
            (benchmarks/bench_planning.py)
  sweep     run_sweep throughput with 2 workers against 1 (target >= 1.7x)

Times are process CPU seconds (time.process_time: steadier than wall time while others load the machine)
unless a column says wall; the ratios are the portable part. Results go to docs/performance.md.

Run:  /work/venv/bin/python benchmarks/benchmark.py [--quick] [--only SECTION]
"""

from __future__ import annotations

import argparse
import io
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

import numpy as np

BENCH_DIR = Path(__file__).resolve().parent
REPO = BENCH_DIR.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(BENCH_DIR))

from gridnav_bullet import recording, runner  # noqa: E402,F401  (imported once here, not inside a timed run)
from gridnav_bullet.interfaces import Command  # noqa: E402
from gridnav_bullet.scene import Scene, load_scene  # noqa: E402

SECTIONS = ("run", "lidar", "pf", "refine", "planning", "sweep")
#: the sweep's speed-up target with 2 workers (issue 8)
SWEEP_TARGET = 1.7
#: the full run's real-time target (issue 8)
RTF_TARGET = 30.0


# --- the machine ---------------------------------------------------------------------------------------------


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> None:
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    print("## Machine\n")
    print(f"- CPU: {cpu_model()}, {os.cpu_count()} cores; load average {load} (1, 5, 15 min)")
    print(
        f"- Python {platform.python_version()}, numpy {np.__version__}, pybullet {metadata.version('pybullet')}, "
        f"mcap {metadata.version('mcap')}\n"
    )


# --- run: the whole stack against bare physics -------------------------------------------------------------


def bench_scene(quick: bool) -> Scene:
    """scene1 as `gridnav run` runs it (paper stack, particle filter); --quick stops it after 8 s."""
    return load_scene("scene1", {"time_limit": 8} if quick else {})


def timed_run(scene: Scene, record: bool, log_dir: Path) -> tuple[runner.RunResult, float]:
    """One full run; returns the result and its CPU seconds (set-up, logging and all)."""
    t0 = time.process_time()
    result = runner.run(scene, log_path=log_dir / f"run-{record}.mcap", record=record, overwrite=True)
    return result, time.process_time() - t0


def bare_physics(scene: Scene, sim_time: float) -> float:
    """CPU seconds of stepSimulation alone in the same World and Robot (built by the runner's own set-up
    code), for ``sim_time`` simulated seconds with the robot driving a constant arc."""
    r = runner._Runner(scene, seed=scene.seed, gui=False, components={})
    r._build_sim()
    try:
        r.robot.apply(Command(0.3, 0.2), 1.0)
        step = r.world.client.stepSimulation
        n = int(round(sim_time * scene.body.rates.physics))
        t0 = time.process_time()
        for _ in range(n):
            step()
        return time.process_time() - t0
    finally:
        r.world.close()


def section_run(quick: bool) -> None:
    scene = bench_scene(quick)
    loc = scene.component("localizer")
    print(f"## Full run: {scene.name}, stack {scene.body.stack}, localizer {loc.get('type')} ", end="")
    print(f"({loc.get('particles', 'default')} particles)\n")
    repeats = 1 if quick else 3
    setups, ons, offs, bares = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):  # interleaved, the least disturbed (smallest) of each kept
            # a run of one control step: set-up (world, refinement, first plan, log header and maps) only
            setups.append(timed_run(load_scene("scene1", {"time_limit": 0.05}), True, Path(tmp))[1])
            result, cpu = timed_run(scene, True, Path(tmp))
            ons.append(cpu)
            offs.append(timed_run(scene, False, Path(tmp))[1])
            bares.append(bare_physics(scene, result.metrics.sim_time))
    setup, cpu, cpu_off, physics = min(setups), min(ons), min(offs), min(bares)
    sim = result.metrics.sim_time
    print(f"smallest CPU time of {repeats} interleaved repetitions of each\n")
    loop, loop_off = cpu - setup, cpu_off - setup
    print(f"outcome {result.outcome}, {sim:.1f} s simulated, wall real-time factor ", end="")
    print(f"{result.metrics.real_time_factor:.1f}x; set-up (a 1-step run) {setup:.3f} CPU s\n")
    print("| what | CPU s | real-time factor (sim / CPU) | / bare physics |")
    print("|---|---|---|---|")
    rows = (
        ("bare physics (stepSimulation only)", physics),
        ("run, log off", cpu_off),
        ("run, log on", cpu),
        ("run loop (minus set-up), log off", loop_off),
        ("run loop (minus set-up), log on", loop),
    )
    for name, t in rows:
        print(f"| {name} | {t:.3f} | {sim / t:.1f}x | {t / physics:.2f} |")
    print()
    print(
        f"stack overhead / physics (loop, log on): {(loop - physics) / physics:.2f} (target <= 1.00); ",
        end="",
    )
    print(f"of which the log: {(cpu - cpu_off) / physics:.2f}")
    print(f"real-time factor of the whole run {sim / cpu:.1f}x (target >= {RTF_TARGET:.0f}x)\n")
    if not quick:
        breakdown(scene)


#: (label, file suffix, function names) of the pieces a profiled run is broken into
PIECES = (
    ("physics (World.step)", "sim/world.py", ("step",)),
    ("contacts, clearance, true velocity", "sim/robot.py", ("contacts", "min_clearance", "true_velocity")),
    ("odometry", "sim/robot.py", ("read_odometry",)),
    ("lidar scan", "sim/lidar.py", ("scan",)),
    ("localizer predict", "localization/particle_filter.py", ("predict",)),
    ("localizer correct", "localization/particle_filter.py", ("correct",)),
    ("localizer estimate", "localization/particle_filter.py", ("estimate",)),
    ("controller step", "control/tunnel.py", ("step",)),
    ("log: per-step messages", "recording/writer.py", ("transforms", "pose_true", "pose_estimate", "odom",
                                                       "localization_error", "cmd_vel", "metrics")),
    ("log: /scan and /scan/info", "recording/writer.py", ("scan",)),
    ("log: /particles", "recording/writer.py", ("particles",)),
)  # fmt: skip


def breakdown(scene: Scene) -> None:
    """cProfile one run and print the cumulative time of each piece against the profiled World.step.
    (The profiler inflates Python-heavy pieces more than C calls: read the shares as indicative.)"""
    import cProfile
    import pstats

    with tempfile.TemporaryDirectory() as tmp:
        prof = cProfile.Profile()
        prof.enable()
        runner.run(scene, log_path=Path(tmp) / "profiled.mcap", overwrite=True)
        prof.disable()
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    cumulative: dict[str, float] = {}
    total = 0.0
    for (file, _, func), (_, _, _, cum, _) in stats.items():
        if file.endswith("gridnav_bullet/runner.py") and func == "run":
            total = cum
        for label, suffix, names in PIECES:
            if file.endswith(suffix) and func in names:
                cumulative[label] = cumulative.get(label, 0.0) + cum
    physics = cumulative.get(PIECES[0][0], math.nan)
    print(f"Profiled breakdown of the same run (cProfile; whole run {total:.2f} s):\n")
    print("| piece | profiled s | share of the run | / physics |\n|---|---|---|---|")
    for label, _, _ in PIECES:
        t = cumulative.get(label, 0.0)
        print(f"| {label} | {t:.3f} | {t / total:.0%} | {t / physics:.2f} |")
    rest = total - sum(cumulative.values())
    print(f"| everything else (planning, refinement, set-up, runner) | {rest:.3f} | {rest / total:.0%} | "
          f"{rest / physics:.2f} |\n")  # fmt: skip


# --- lidar ---------------------------------------------------------------------------------------------------


def section_lidar(quick: bool) -> None:
    import bench_sim

    grids = [("scene1's truth map", load_scene("scene1").truth_map())]
    if not quick and bench_sim.shared_map_yamls():
        grids.append(
            (
                "the largest shared map tiled",
                bench_sim.tiled(bench_sim.largest_shared_map(), bench_sim.BIG_SHAPE),
            )
        )
    print("## Lidar: Lidar.scan (130 beams, 8 m) against a bare rayTestBatch of the same rays\n")
    rows = []
    for name, grid in grids:
        print(f"### walls from {name} ({grid.width} x {grid.height} cells)")
        rows.append((name, *bench_sim.bench_scan(grid, 2 if quick else 5)))
    print("\n| walls | rayTestBatch us | Lidar.scan us | ratio |\n|---|---|---|---|")
    for name, t_bare, t_scan in rows:
        print(f"| {name} | {t_bare * 1e6:.1f} | {t_scan * 1e6:.1f} | {t_scan / t_bare:.2f} |")
    print()


# --- particle filter -----------------------------------------------------------------------------------------


def section_pf(quick: bool) -> None:
    import bench_localization as bl

    grid, pose, scan = bl.scene()
    repeats, naive_repeats = (20, 1) if quick else (200, 5)
    print(
        f"## Particle filter step (predict + correct + resample), {bl.BEAMS} beams, {grid.width} x {grid.height}"
    )
    print(
        "\n| model | N | median ms | budget ms | naive loop ms | naive / vectorized |\n|---|---|---|---|---|---|"
    )
    naive: dict[int, float] = {}
    for model in ("paper", "likelihood_field"):
        for n, budget in bl.BUDGET_MS.items():
            med = 1e3 * statistics.median(
                bl.time_vectorized(bl.vectorized(n, model, grid, pose), scan, repeats)
            )
            if n not in naive:
                naive[n] = 1e3 * statistics.median(bl.time_naive(n, pose, grid, scan, naive_repeats))
            print(f"| {model} | {n} | {med:.3f} | {budget:.1f} | {naive[n]:.1f} | {naive[n] / med:.0f}x |")
    print()


# --- refinement ----------------------------------------------------------------------------------------------


def section_refine(quick: bool) -> None:
    import bench_refine

    shapes = ((400, 400),) if quick else tuple(bench_refine.BUDGET_MS)
    bench_refine.time_refiners(3 if quick else 15, shapes)


# --- planning ------------------------------------------------------------------------------------------------


def section_planning(quick: bool) -> None:
    import bench_planning

    for size in (20.0,) if quick else (20.0, 40.0):
        bench_planning.bench_office(size, 3 if quick else 15)


# --- sweep ---------------------------------------------------------------------------------------------------


def sweep_spec(seeds: int, time_limit: float) -> object:
    from gridnav_bullet.sweep import spec_from_dict

    return spec_from_dict(
        {
            "name": "bench",
            "scenes": ["scene1"],
            "seeds": list(range(seeds)),
            "set": {
                "stack": "baseline",
                "localizer.type": "noisy",
                "localizer.level": 0.05,
                "time_limit": time_limit,
            },
            "record": False,
        }
    )


def section_sweep(quick: bool) -> None:
    from gridnav_bullet.sweep import run_sweep

    seeds, limit = (2, 3.0) if quick else (8, 120.0)
    spec = sweep_spec(seeds, limit)
    print(f"## Sweep throughput: scene1, baseline stack, noisy localizer, {seeds} runs, no logs\n")
    walls: dict[int, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            report = run_sweep(spec, Path(tmp) / f"w{workers}", workers=workers, progress=io.StringIO())
            walls[workers] = report.wall_time
    print("| workers | wall s | runs / s | speed-up |\n|---|---|---|---|")
    for w, t in walls.items():
        print(f"| {w} | {t:.2f} | {seeds / t:.2f} | {walls[1] / t:.2f}x |")
    load = os.getloadavg()[0]
    print(
        f"\nspeed-up with 2 workers {walls[1] / walls[2]:.2f}x (target >= {SWEEP_TARGET}x; load average {load:.2f})\n"
    )


RUNNERS: dict[str, Callable[[bool], None]] = {
    "run": section_run,
    "lidar": section_lidar,
    "pf": section_pf,
    "refine": section_refine,
    "planning": section_planning,
    "sweep": section_sweep,
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a smaller version of every section (smoke test)")
    ap.add_argument("--only", choices=SECTIONS, action="append", help="run only this section (repeatable)")
    args = ap.parse_args(argv)
    machine()
    for name in args.only or SECTIONS:
        t0 = time.perf_counter()
        RUNNERS[name](args.quick)
        print(f"({name}: {time.perf_counter() - t0:.1f} s wall)\n", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
