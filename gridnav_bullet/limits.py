"""Resource limits, checked when a scene's parameters are validated, before anything is allocated.

Each limit is far above what the shipped scenes and sweeps use, so that research runs (a filter with many
particles, a dense lidar, a large map) fit, while a typo of a few zeros is one line naming the field and the
limit (exit 2) instead of gigabytes allocated, a traceback or a run that goes on for hours. The figures
below were measured on one core of a current laptop.

- :data:`MAX_PARTICLES`: particles of a particle filter. The default is 1,000; 200,000 particles take about
  0.4 s per correction with 60 beams.
- :data:`MAX_PARTICLE_BEAMS`: the (particle, beam) pairs one correction of a particle filter scores, about
  20 bytes of working memory each; 30 million (200,000 particles x 150 beams) need about 0.6 GB and 0.5-1.2 s
  per correction.
- :data:`MAX_CELLS`: cells of the robot's map over the scene (the prior at ``prior.resolution``); 40 million
  float32 cells are 160 MB per copy of the map, and the stack holds several.
- :data:`MAX_MAP_PIXELS`, :data:`MAX_MAP_SIDE`: the image of a ROS map, read from its header before it is
  decoded; 40 million pixels take about 1 GB while they are converted to probabilities.
- Lidar beams per scan are bounded by pybullet's batch of rays (``robot_params.MAX_RAYS_PER_BATCH``, 16,383;
  a scan that dense runs at about real time).
"""

from __future__ import annotations

from .errors import BadInput

MAX_PARTICLES = 200_000
MAX_PARTICLE_BEAMS = 30_000_000
MAX_CELLS = 40_000_000
MAX_MAP_PIXELS = 40_000_000
MAX_MAP_SIDE = 20_000


def particles_over_limit(particles: int) -> str:
    """The message for a particle filter given more than :data:`MAX_PARTICLES` particles."""
    return (
        f"must be at most {MAX_PARTICLES:,}, got {particles:,} (each particle is scored against every used "
        "beam of every scan: see gridnav_bullet/limits.py)"
    )


def scored_beams(max_beams: int, scan_beams: int) -> int:
    """The beams a particle filter scores per scan: at most ``max_beams`` (0 = all) of ``scan_beams``."""
    return min(max_beams, scan_beams) if max_beams > 0 else scan_beams


def check_particle_beams(particles: int, max_beams: int, scan_beams: int) -> None:
    """BadInput on ``localizer.particles`` when a correction with ``particles`` particles on scans of up to
    ``scan_beams`` beams (``max_beams`` of them scored, 0 = all) would score more than
    :data:`MAX_PARTICLE_BEAMS` pairs."""
    beams = scored_beams(max_beams, scan_beams)
    pairs = particles * beams
    if pairs > MAX_PARTICLE_BEAMS:
        raise BadInput(
            None,
            "localizer.particles",
            f"{particles:,} particles x {beams:,} beams scored per scan (localizer.max_beams, "
            f"robot.lidar.beams_max) = {pairs:,} pairs per correction; the limit is {MAX_PARTICLE_BEAMS:,} "
            f"(about {20 * MAX_PARTICLE_BEAMS / 1e9:.1f} GB of working memory per correction)",
        )
