"""``gridnav map MAP_OR_SCENE [-o FILE.png] [--save-ros OUT.yaml] [--refiner NAME ...] [--set KEY=VALUE ...]``:
show what the map refiners make of a prior map, side by side with the prior and the paper's plain threshold,
and/or save the refined map as a ROS map_server pair."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ._output import add_overrides

DEFAULT_REFINER = "hopfield"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "map",
        help="draw a prior map next to its thresholded and refined versions",
        description=(
            "Draw the prior occupancy map, the paper's threshold (p >= 0.1) and the chosen refiners side by "
            "side (axes in metres). The input is a ROS map_server YAML (its probabilities are the prior) or "
            "a scene (its prior map: known obstacles with the scene's synthetic noise). Refined panels mark "
            "the cells each refiner added (blue) or removed (red) against the threshold. Prints the "
            "occupied share and the changed cells of each refiner. --save-ros writes the (first) refiner's map "
            "as a ROS map_server YAML + PGM pair, which a scene's world.map (or another gridnav map) loads back."
        ),
        epilog="examples:\n  gridnav map ../shared/maps/tb3_world/tb3_sandbox.yaml -o tb3.png\n"
        "  gridnav map scene1 -o scene1-map.png --refiner hopfield --refiner morphology\n"
        "  gridnav map scene1 -o scene1-map.png --set prior.noise.speckles=0.02\n"
        "  gridnav map scene1 --save-ros maps/scene1-refined.yaml",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "source", metavar="MAP_OR_SCENE", help="ROS map YAML, scene YAML, or a scene name from scenes/"
    )
    p.add_argument(
        "-o", "--out", type=Path, default=None, metavar="FILE", help="output image (.png, .pdf, .svg)"
    )
    p.add_argument(
        "--save-ros",
        type=Path,
        default=None,
        metavar="OUT.yaml",
        help="write the refined map as a ROS map_server pair (OUT.yaml + OUT.pgm)",
    )
    p.add_argument(
        "--refiner",
        dest="refiners",
        action="append",
        default=None,
        metavar="NAME",
        help="refiner to draw (repeatable; default: the scene's refiner, or hopfield for a ROS map)",
    )
    add_overrides(
        p,
        "override a scene entry by its dotted path (scenes only), e.g. --set refiner.block_size=8",
    )
    p.add_argument("--title", default=None, help="figure title (default: the input's name)")
    p.add_argument(
        "--overwrite", action="store_true", help="replace FILE (and OUT.yaml / OUT.pgm) if they exist"
    )
    p.set_defaults(func=run)


def _is_ros_map(path: Path) -> bool:
    """True when ``path`` is a readable YAML mapping with map_server's image and resolution keys."""
    import yaml

    if path.suffix not in (".yaml", ".yml") or not path.is_file():
        return False
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return False  # let the scene loader report it with its own message
    return isinstance(doc, dict) and "image" in doc and "resolution" in doc


def _from_ros_map(path: Path, names: list[str], overrides: list[str]) -> tuple[Any, dict[str, Any]]:
    import numpy as np

    from .. import registry
    from ..errors import BadInput
    from ..grid import load_ros_map
    from ..interfaces import ComponentContext

    if overrides:
        raise BadInput("--set", None, "applies to scene files only; a ROS map has no scene entries")
    ctx = ComponentContext(rng=np.random.default_rng(0))
    refiners = {n: registry.create("refiner", {"type": n}, ctx, source="--refiner") for n in names}
    return load_ros_map(path), refiners


def _from_scene(source: str, names: list[str] | None, overrides: list[str]) -> tuple[Any, dict[str, Any]]:
    from .. import registry
    from ..errors import BadInput

    try:
        from ..scene import load_scene
    except ImportError:
        raise BadInput(
            source, None, "scene files need gridnav_bullet.scene, which is not installed"
        ) from None
    scene = load_scene(source, overrides)
    if names is None:
        spec = scene.component("refiner")
        return scene.prior_map(), {str(spec.get("type", "refiner")): scene.build("refiner")}
    ctx = scene.context("refiner")
    refiners = {n: registry.create("refiner", {"type": n}, ctx, source="--refiner") for n in names}
    return scene.prior_map(), refiners


def run(args: argparse.Namespace) -> int:
    from .. import paths
    from ..analysis.map_figure import render_refinement
    from ..errors import BadInput
    from ..grid import save_ros_map
    from ..refine import ThresholdRefiner
    from ._output import prepare_file

    if args.out is None and args.save_ros is None:
        raise BadInput("-o", None, "give an output image (-o FILE.png) or --save-ros OUT.yaml (or both)")
    if args.out is not None:
        if args.out.suffix.lower() not in (".png", ".pdf", ".svg"):
            raise BadInput("-o", None, f"{args.out}: output must end in .png, .pdf or .svg")
        prepare_file(args.out, "-o", overwrite=args.overwrite)
    if args.save_ros is not None:
        if args.save_ros.suffix.lower() not in (".yaml", ".yml"):
            raise BadInput("--save-ros", None, f"{args.save_ros}: must end in .yaml")
        for target in (args.save_ros, args.save_ros.with_suffix(".pgm")):
            prepare_file(target, "--save-ros", overwrite=args.overwrite)
    path = paths.resolve_scene_name(args.source)
    if _is_ros_map(path):
        prior, refiners = _from_ros_map(path, args.refiners or [DEFAULT_REFINER], args.overrides)
    else:
        prior, refiners = _from_scene(args.source, args.refiners, args.overrides)
    panels = {"threshold": ThresholdRefiner(), **{k: v for k, v in refiners.items() if k != "threshold"}}
    title = args.title if args.title is not None else args.source
    if args.out is not None:
        refined = render_refinement(prior, panels, args.out, title)
    else:
        refined = {name: refiner.refine(prior) for name, refiner in panels.items()}
    thresholded = prior.occupied()
    for name, grid in refined.items():
        occ = grid.prob > 0.5
        added, removed = int((occ & ~thresholded).sum()), int((~occ & thresholded).sum())
        print(f"{name}: {occ.mean():.1%} occupied, +{added} / -{removed} cells vs threshold")
    if args.out is not None:
        print(f"wrote {args.out}")
    if args.save_ros is not None:
        name = next((n for n in refined if n != "threshold"), "threshold")
        save_ros_map(refined[name], args.save_ros)
        print(f"wrote {args.save_ros} and {args.save_ros.with_suffix('.pgm').name} ({name})")
    return 0
