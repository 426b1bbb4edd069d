"""Stack presets and localizer presets: the overlays a scene's ``stack:`` and ``localizer.preset:`` name.

Resolution order (later wins): the component dataclasses' own defaults < the named ``stack`` preset < the
``localizer.preset`` regime < the scene file < ``--set`` overrides (:mod:`gridnav_bullet.scene.loader`). A preset
holds only what differs from the defaults, so every default is written once, in its component's dataclass; this
module is the one place that lists what each stack changes.
"""

from __future__ import annotations

from typing import Any

#: the recoveries of the paper's method and the baseline, in order (stack/recovery.py): a blocked start is
#: waited on for 5 s; an obstacle on the path stops the robot, is mapped and planned around, and so is one that
#: holds a safety stop for 3 s; an obstacle stop held 5 s is backed out of
PAPER_RECOVERY = ["wait_for_start", "replan", "safety_replan", "backup"]

#: Table 3 of the paper: R = 0.5 m, theta_m = 45 deg, K_d = 1, K_r = 0.05, K_o = 1, K_h = 0.1,
#: S_max = 0.5 m/s, N_s = 4, N_c = 1.
STACKS: dict[str, dict[str, Any]] = {
    "baseline": {
        "localizer": {"type": "particle_filter"},
        "refiner": {"type": "threshold"},
        "planner": {"type": "grid_astar"},
        "controller": {"type": "pure_pursuit"},
        "recovery": PAPER_RECOVERY,
    },
    "paper": {
        "localizer": {"type": "particle_filter"},
        "refiner": {"type": "hopfield"},
        "planner": {
            "type": "lattice",
            "s_max": 0.5,
            "full_speed_precision": 0.5,
            "tunnel_margin": 0.05,
            "start_tolerance": 0.2,
        },
        # the safety layer we add to the paper's all-round check at P*R (docs/architecture.md): stop for
        # points in a box 0.45 m ahead of the front face or within 0.5 m of the centre, and only for points
        # that are not already in the map (0.15 m plus twice the estimate's position std)
        "controller": {
            "type": "tunnel",
            "forward_stop_distance": 0.45,
            "min_stop_radius": 0.45,
            "ignore_mapped_within": 0.15,
            "ignore_std_factor": 2.0,
            "slow_twist_angle": 0.2,
            "exit_debounce": 3,
            "max_tunnel_exits": 30,
            "goal_reach": 0.1,
        },
        "recovery": PAPER_RECOVERY,
    },
}
#: the paper's stack with the changes the measurements support under a considerable localization error
#: (docs/control.md): the tunnel is tracked in the odometry frame between nodes, its correction and the
#: replans' start registered on the lidar, obstacle stops confirmed on a registered scan
#: (control/robust_tunnel.py)
STACKS["robust"] = {
    **STACKS["paper"],
    "controller": {**STACKS["paper"]["controller"], "type": "robust_tunnel", "pass_nodes": True},
    # a backup (or forward escape) keeps the flanks clear; two points of the stop zone within 0.1 m of the
    # body are an obstacle (a table leg's corner); a replan in a held stop that refuses every first twist
    # backs out at once
    "safety": {"careful_backup": True, "near_points": 2, "back_out_when_refused": True},
    # a prior obstacle cell a replan's scan sees through, with no end point beside it, is freed (an
    # outdated map's moved furniture; stack/map_update.py)
    "free_prior_after": 1,
    # the robust stack's recoveries, in order (stack/recovery.py; docs/control.md)
    "recovery": [
        "start_snap",  # a blocked start: plan from the nearest start with clearance within 2 position std
        "wait_for_start",  # still blocked: stand still and plan again every 0.25 s for up to 5 s
        "replan",  # the controller stopped for an obstacle: map the last scan, plan again
        "clear_map",  # a replan without path: clear what the map updates added, plan again (Nav2's)
        "shrink_far",  # still no path: plan with the obstacles beyond 3.5 m shrunk by a cell (the lidar checks)
        "safety_replan",  # a safety stop held 3 s: map the obstacle, plan again
        "backup",  # an obstacle stop held 5 s: back up 0.25 m
        "escape_forward",  # the strip behind blocked: move forward instead
        "lost_drive",  # the localizer lost: drive on the odometry track for up to 3 m, no safety stop
        "relocalize",  # lost, or far from the odometry track: reset where a wide scan match fits
    ],
}

#: a peer a user would pick: grid A* with move_base's dynamic window controller (control/dwa.py), on the
#: baseline's refiner and localizer
STACKS["dwa"] = {**STACKS["baseline"], "controller": {"type": "dwa"}}

#: both stacks localize with the particle filter (the error is real); scenes and sweeps override it
DEFAULT_LOCALIZER: dict[str, Any] = {"type": "particle_filter"}

#: ``localizer.preset: NAME``: a localization regime, as scene sections merged over the stack and under the
#: scene file (docs/localization.md, "Error regimes"). ``degraded``: a particle filter with 50 particles and
#: 8 beams that believes its odometry is poor (alphas 0.5), updates only every 0.5 m or 0.5 rad whatever
#: its spread, on an outdated map (free-standing furniture moved 0.4 m or missing) with slipping,
#: noisy wheel odometry; its error is about 0.1-0.2 m RMS, correlated over seconds, and it sometimes
#: diverges.
LOCALIZER_PRESETS: dict[str, dict[str, Any]] = {
    "degraded": {
        "localizer": {
            "type": "particle_filter",
            "particles": 50,
            "max_beams": 8,
            "motion": {"alpha1": 0.5, "alpha2": 0.5, "alpha3": 0.5, "alpha4": 0.5},
            "update_min_d": 0.5,
            "update_min_a": 0.5,
            "update_max_std": 1.0,
        },
        "prior": {"noise": {"furniture_missing": 0.3, "furniture_shift": 0.4}},
        "robot": {"drive": {"encoder_noise": 0.1, "slip": 0.3}},
    },
}
