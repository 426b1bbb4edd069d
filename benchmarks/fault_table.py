"""The safety figure: every fault over scene1-3, both stacks, N seeds, against the same seed without the fault.

For each (scene, stack, seed) the fault-free run comes first; the faults are placed on ITS trajectory, so
each lands where the robot really drives (see ``place``). Printed per fault and stack: runs, outcome counts,
contacts (physics steps), contacts at speed (true speed above 0.05 m/s at a contact, from the log's
/metrics), the least true clearance, and the time lost (fault run minus fault-free run, over the pairs that
both reached the goal). Also the wall time per run and its ratio to the fault-free runs of this process.

    python benchmarks/fault_table.py --seeds 10 --workers 2 [--no-safety] [--faults a,b]
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import sys
import tempfile
import time
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

SCENES = ("scene1", "scene2", "scene3")
STACKS = ("paper", "baseline")
FAULTS = (
    "lidar_blackout",
    "beam_dropout",
    "spurious_returns",
    "wheel_slip",
    "odometry_bias",
    "kidnap",
    "push",
    "spawn_obstacle",
    "moving_obstacle",
)
AT = 8.0  # s: when the timed faults start (every stack is driving in every scene by then)
SPEED_AT_CONTACT = 0.05  # m/s: a contact above this true speed is a contact "at speed"


@dataclass(frozen=True)
class Job:
    scene: str
    stack: str
    seed: int
    fault: str | None
    safety: bool
    trajectory: tuple[tuple[float, float, float], ...] = ()  # the fault-free run's true poses at 1 Hz


@dataclass(frozen=True)
class Row:
    job: Job
    outcome: str
    sim_time: float
    contacts: int
    contacts_at_speed: int
    min_clearance: float
    wall: float
    trajectory: tuple[tuple[float, float, float], ...] = ()


def pose_at(traj: tuple[tuple[float, float, float], ...], t: float) -> tuple[float, float, float]:
    return traj[min(int(round(t)), len(traj) - 1)]


def place(fault: str, traj: tuple[tuple[float, float, float], ...]) -> dict[str, Any]:
    """The event of ``fault`` placed on the fault-free trajectory (true poses at 1 Hz)."""
    timed = {
        "lidar_blackout": {"duration": 3.0},
        "beam_dropout": {"value": 0.9, "duration": 4.0},
        "spurious_returns": {"value": 0.05, "duration": 5.0},
        "wheel_slip": {"value": 0.15, "duration": 4.0},
        "odometry_bias": {"value": 0.05, "duration": 6.0},
    }
    if fault in timed:
        return {"type": fault, "at_time": AT, **timed[fault]}
    if fault == "kidnap":  # carried back to where it was 6 s earlier, turned by 1 rad
        x, y, th = pose_at(traj, 4.0)
        return {"type": "kidnap", "at_time": 10.0, "pose": [x, y, th + 1.0]}
    if fault == "push":  # 150 N sideways to its heading for 0.4 s
        th = pose_at(traj, AT)[2]
        return {
            "type": "push",
            "at_time": AT,
            "velocity": [-150 * math.sin(th), 150 * math.cos(th)],
            "duration": 0.4,
        }
    x, y, th = pose_at(traj, 12.0)
    if fault == "spawn_obstacle":  # a 0.5 m box where the robot would be 2 s later
        return {"type": "spawn_obstacle", "at_time": 10.0, "rect": [x - 0.25, y - 0.25, x + 0.25, y + 0.25]}
    # a 0.5 m box that starts 1.5 m to the side of where the robot is at 12 s and crosses its path at 0.25 m/s
    nx, ny = -math.sin(th), math.cos(th)
    cx, cy = x + 1.5 * nx, y + 1.5 * ny
    return {
        "type": "moving_obstacle",
        "at_time": 6.0,
        "rect": [cx - 0.25, cy - 0.25, cx + 0.25, cy + 0.25],
        "velocity": [-0.25 * nx, -0.25 * ny],
    }


def execute(job: Job) -> Row:
    from gridnav_bullet.errors import BadInput
    from gridnav_bullet.recording import read
    from gridnav_bullet.run.runner import run
    from gridnav_bullet.scene import load_scene

    overrides: dict[str, Any] = {"stack": job.stack, "safety.enabled": job.safety}
    if job.fault is not None:
        overrides["events"] = [place(job.fault, job.trajectory)]
    try:
        scene = load_scene(job.scene, overrides)
    except BadInput as exc:  # e.g. a box placed off the map
        return Row(job, f"bad_input: {exc.message[:40]}", 0.0, 0, 0, math.inf, 0.0)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run(scene, seed=job.seed, log_path=Path(tmp) / "run.mcap")
        wall = time.perf_counter() - t0
        log = read(result.log_path)
    m = log.metrics
    at_speed = int(np.count_nonzero((m.contacts > 0) & (m.speed > SPEED_AT_CONTACT)))
    traj = ()
    if job.fault is None:
        t = log.pose_true.t
        idx = [int(np.argmin(np.abs(t - s))) for s in range(int(t[-1]) + 1)]
        traj = tuple(tuple(float(v) for v in log.pose_true.xyt[i]) for i in idx)
    return Row(
        job,
        result.outcome,
        result.metrics.sim_time,
        result.metrics.contacts,
        at_speed,
        result.metrics.min_clearance,
        wall,
        traj,
    )


def table(rows: list[Row], refs: dict[tuple[str, str, int], Row]) -> str:
    groups: dict[tuple[str, str], list[Row]] = defaultdict(list)
    for r in rows:
        groups[(r.job.fault or "none", r.job.stack)].append(r)
    out = [
        "| fault | stack | runs | outcomes | contacts | at speed | min clearance (m) | time lost (s), mean / max |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for fault in ("none", *FAULTS):
        for stack in STACKS:
            g = groups.get((fault, stack))
            if not g:
                continue
            counts = Counter(r.outcome for r in g)
            outcomes = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
            lost = [
                r.sim_time - refs[(r.job.scene, stack, r.job.seed)].sim_time
                for r in g
                if r.outcome == "reached" and refs[(r.job.scene, stack, r.job.seed)].outcome == "reached"
            ]
            lost_s = (
                f"{np.mean(lost):.1f} / {np.max(lost):.1f} (n={len(lost)})"
                if lost and fault != "none"
                else "-"
            )
            clear = min(r.min_clearance for r in g)
            out.append(
                f"| {fault} | {stack} | {len(g)} | {outcomes} | {sum(r.contacts for r in g)} | "
                f"{sum(r.contacts_at_speed for r in g)} | {clear:.3f} | {lost_s} |"
            )
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--faults", default=",".join(FAULTS))
    ap.add_argument("--partial", default=None, help="rewrite the table so far to this file every 20 runs")
    ap.add_argument(
        "--no-safety", action="store_true", help="run with safety.enabled=false (what it prevents)"
    )
    args = ap.parse_args()
    scenes, faults = args.scenes.split(","), args.faults.split(",")
    safety = not args.no_safety
    t0 = time.perf_counter()
    # seed-major order: a run cut short still covers every scene and stack
    base_jobs = [Job(sc, st, s, None, safety) for s in range(args.seeds) for sc in scenes for st in STACKS]
    with mp.get_context("spawn").Pool(args.workers) as pool:
        refs_list = pool.map(execute, base_jobs)
        refs = {(r.job.scene, r.job.stack, r.job.seed): r for r in refs_list}
        jobs = [
            Job(r.job.scene, r.job.stack, r.job.seed, f, safety, r.trajectory)
            for r in refs_list
            for f in faults
        ]
        rows = []
        for i, row in enumerate(pool.imap_unordered(execute, jobs)):
            rows.append(row)
            if (i + 1) % 20 == 0:
                print(
                    f"  {i + 1}/{len(jobs)} fault runs, {time.perf_counter() - t0:.0f} s",
                    file=sys.stderr,
                    flush=True,
                )
    print(f"scenes {', '.join(scenes)}; seeds 0-{args.seeds - 1}; safety {'on' if safety else 'OFF'}")
    print(table(refs_list + rows, refs))
    walls = np.array([r.wall for r in rows if r.wall > 0])
    base = np.array([r.wall for r in refs_list if r.wall > 0])
    print(
        f"\nwall time per run: fault-free {base.mean():.2f} s, with a fault {walls.mean():.2f} s "
        f"(ratio {walls.mean() / base.mean():.2f}); total {time.perf_counter() - t0:.0f} s, {args.workers} workers"
    )


if __name__ == "__main__":
    main()
