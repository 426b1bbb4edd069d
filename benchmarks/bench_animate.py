"""Animation benchmark: ``gridnav animate`` of a scene2 run, the blitting renderer against a full redraw of
every frame (the old way), in the same process, on the same frames.

Run:  python benchmarks/bench_animate.py [--frames 150] [--seed 0]

It runs scene2 once with its log (into a temporary folder), then renders ``--frames`` evenly spaced frames
into a GIF both ways, alternated twice, and prints CPU seconds per frame and their ratio. The whole command
(every frame at the default 10 fps and 1 s per second, the new way with its frame skipping) is printed
against the old way's per-frame cost times the old frame count.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # run from a checkout, not installed

from gridnav_bullet.analysis import animate  # noqa: E402
from gridnav_bullet.recording import read  # noqa: E402
from gridnav_bullet.run.runner import run  # noqa: E402
from gridnav_bullet.scene import load_scene  # noqa: E402


def render_cpu(log, times: np.ndarray, out: Path, *, blit: bool) -> float:
    """CPU seconds to render ``times`` into the GIF ``out`` (figure set-up included)."""
    t0 = time.process_time()
    scene = animate.ReplayScene(log, blit=blit)
    animate._write_gif(scene, times, out, animate.DEFAULT_FPS, None)
    return time.process_time() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=150, help="frames rendered each way (default 150)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmpdir = Path(tmp)
        result = run(load_scene("scene2"), seed=args.seed, log_path=tmpdir / "scene2.mcap")
        log = read(result.log_path)
        t0, t1 = float(log.pose_true.t[0]), float(log.pose_true.t[-1])
        every = animate.frame_times(t0, t1, animate.DEFAULT_FPS, animate.DEFAULT_SPEED)
        sample = every[np.linspace(0, len(every) - 1, min(args.frames, len(every))).astype(int)]
        old, new = [], []
        for _ in range(2):
            old.append(render_cpu(log, sample, tmpdir / "old.gif", blit=False) / len(sample))
            new.append(render_cpu(log, sample, tmpdir / "new.gif", blit=True) / len(sample))
        old_frame, new_frame = min(old), min(new)
        t_cmd = time.process_time()
        n_cmd = animate.animate_run(log, tmpdir / "cmd.gif")
        cmd = time.process_time() - t_cmd
    print(f"scene2 seed {args.seed}: {t1 - t0:.1f} s simulated, {len(every)} frames at the old settings")
    print()
    print("| renderer | CPU ms / frame | ratio |")
    print("|---|---|---|")
    print(f"| full redraw (old) | {1000 * old_frame:.1f} | 1.00 |")
    print(f"| blit (new) | {1000 * new_frame:.1f} | **{old_frame / new_frame:.2f}x** faster |")
    print()
    print(
        f"whole command: new {cmd:.1f} CPU s for {n_cmd} frames; old {old_frame * len(every):.1f} CPU s "
        f"for {len(every)} frames (per-frame cost x frames): **{old_frame * len(every) / cmd:.1f}x**"
    )


if __name__ == "__main__":
    main()
