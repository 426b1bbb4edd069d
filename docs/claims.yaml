# Every outcome and figure of a single run that README.md and docs/*.md quote: the run, what it gives, where
# the docs quote it. `python -m pytest tests/docs/test_claims.py` runs each claim (no log) and fails, naming
# the claim, the doc and what the run gave, when the outcome or a figure differs; runs are deterministic per
# seed, so the tolerances are one control step (0.05 s) at most. A doc that quotes a new run adds its claim
# here; a change of behaviour changes the docs and these figures together.
#   id        the claim's name (the test's id)
#   run       a scene as `gridnav run` takes it; set: its --set items; seed: the run seed (default 0)
#   outcome   the run's outcome; reason: text its reason contains (optional)
#   figures   {metric: "value +- tolerance"} of RunMetrics (sim_time s, min_clearance m, goal_distance m,
#             contacts, replans, ...): the run's figure must lie within the tolerance (an integer: exactly)
#   tested_by instead of run, for a doc's Python example that a test already runs: {test: path::function,
#             expects: the output it compares with}; the test must exist and hold that text
#   needs     a module the claim needs (skips without it, fails without it under CI)
#   quoted    [{doc, anchor}]: where the docs quote it; the anchor is text of that doc (checked)
claims:
  # docs/faults.md, the fault scene table: one claim per scene and stack (tests/docs/test_claims.py checks
  # that every row has them and that each cell says the claim's outcome and time)
  - id: faults-blackout_short-paper
    run: "blackout_short"
    set: ["stack=paper"]
    seed: 0
    outcome: reached
    figures: {sim_time: "31.45 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| blackout_short (3 s at 8 s) |"}
  - id: faults-blackout_short-baseline
    run: "blackout_short"
    set: ["stack=baseline"]
    seed: 0
    outcome: reached
    figures: {sim_time: "22.4 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| blackout_short (3 s at 8 s) |"}
  - id: faults-blackout_long-paper
    run: "blackout_long"
    set: ["stack=paper"]
    seed: 0
    outcome: stuck
    reason: "no usable lidar scan"
    figures: {sim_time: "18.25 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| blackout_long (never ends) |"}
  - id: faults-blackout_long-baseline
    run: "blackout_long"
    set: ["stack=baseline"]
    seed: 0
    outcome: stuck
    reason: "no usable lidar scan"
    figures: {sim_time: "18.25 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| blackout_long (never ends) |"}
  - id: faults-beam_dropout-paper
    run: "beam_dropout"
    set: ["stack=paper"]
    seed: 0
    outcome: reached
    figures: {sim_time: "35.1 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| beam_dropout (0.9 for 6 s) |"}
  - id: faults-beam_dropout-baseline
    run: "beam_dropout"
    set: ["stack=baseline"]
    seed: 0
    outcome: reached
    figures: {sim_time: "25.4 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| beam_dropout (0.9 for 6 s) |"}
  - id: faults-spurious_returns-paper
    run: "spurious_returns"
    set: ["stack=paper"]
    seed: 0
    outcome: reached
    figures: {sim_time: "30.95 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| spurious_returns (0.05 for 10 s) |"}
  - id: faults-spurious_returns-baseline
    run: "spurious_returns"
    set: ["stack=baseline"]
    seed: 0
    outcome: reached
    figures: {sim_time: "19.6 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| spurious_returns (0.05 for 10 s) |"}
  - id: faults-wheel_slip-paper
    run: "wheel_slip"
    set: ["stack=paper"]
    seed: 0
    outcome: reached
    figures: {sim_time: "31.1 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| wheel_slip (0.15 for 4 s) |"}
  - id: faults-wheel_slip-baseline
    run: "wheel_slip"
    set: ["stack=baseline"]
    seed: 0
    outcome: reached
    figures: {sim_time: "19.35 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| wheel_slip (0.15 for 4 s) |"}
  - id: faults-odometry_bias-paper
    run: "odometry_bias"
    set: ["stack=paper"]
    seed: 0
    outcome: reached
    figures: {sim_time: "30.85 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| odometry_bias (0.05 rad/s for 6 s) |"}
  - id: faults-odometry_bias-baseline
    run: "odometry_bias"
    set: ["stack=baseline"]
    seed: 0
    outcome: reached
    figures: {sim_time: "19.35 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| odometry_bias (0.05 rad/s for 6 s) |"}
  - id: faults-kidnap-paper
    run: "kidnap"
    set: ["stack=paper"]
    seed: 0
    outcome: stuck
    reason: "the localizer lost"
    figures: {sim_time: "20.05 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| kidnap (to (3.0, 2.4, 1.0) at 10 s) |"}
  - id: faults-kidnap-baseline
    run: "kidnap"
    set: ["stack=baseline"]
    seed: 0
    outcome: reached
    figures: {sim_time: "42.5 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| kidnap (to (3.0, 2.4, 1.0) at 10 s) |"}
  - id: faults-push-paper
    run: "push"
    set: ["stack=paper"]
    seed: 0
    outcome: reached
    figures: {sim_time: "32.6 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| push (150 N, 0.4 s) |"}
  - id: faults-push-baseline
    run: "push"
    set: ["stack=baseline"]
    seed: 0
    outcome: reached
    figures: {sim_time: "22.65 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| push (150 N, 0.4 s) |"}
  - id: faults-moving_obstacle-paper
    run: "moving_obstacle"
    set: ["stack=paper"]
    seed: 0
    outcome: no_path
    reason: "NoPathFound"
    figures: {sim_time: "35.5 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| moving_obstacle (scene2 layout) |"}
  - id: faults-moving_obstacle-baseline
    run: "moving_obstacle"
    set: ["stack=baseline"]
    seed: 0
    outcome: reached
    figures: {sim_time: "25.05 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| moving_obstacle (scene2 layout) |"}
  - id: faults-spawn_ahead-paper
    run: "spawn_ahead"
    set: ["stack=paper"]
    seed: 0
    outcome: reached
    figures: {sim_time: "30.95 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| spawn_ahead (box ~0.5 m ahead) |"}
  - id: faults-spawn_ahead-baseline
    run: "spawn_ahead"
    set: ["stack=baseline"]
    seed: 0
    outcome: reached
    figures: {sim_time: "20.9 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "| spawn_ahead (box ~0.5 m ahead) |"}

  # docs/faults.md, the prose
  - id: faults-spurious0.3-baseline
    run: spurious_returns
    set: [stack=baseline, "events=[{type: spurious_returns, at_time: 6.0, value: 0.3, duration: 10.0}]"]
    outcome: no_path
    reason: "NoPathFound: grid_astar: no path: a route needs a clearance of 0.350 m"
    figures: {sim_time: "9.0 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "ends the baseline run `no_path` at 9.0 s"}
  - id: faults-spurious0.3-paper
    run: spurious_returns
    set: [stack=paper, "events=[{type: spurious_returns, at_time: 6.0, value: 0.3, duration: 10.0}]"]
    outcome: reached
    figures: {sim_time: "44.8 +- 0.01", replans: 5, contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "the paper stack reaches, 44.8 s with 5 replans"}
  - id: faults-curve-zone-office2
    run: "office:2"
    set: [stack=baseline, localizer.type=noisy_white, localizer.level=0.2]
    outcome: reached
    figures: {min_clearance: "0.075 +- 0.005", contacts: 0}
    quoted:
      - {doc: docs/faults.md, anchor: "localizer.level=0.2`), 0.08 m clearance"}

  # README.md (and docs/env.md)
  - id: readme-gym-controller
    tested_by:
      test: tests/run/test_env.py::test_the_readme_controller_reaches_the_goal_as_printed
      expects: "reached t = 27.2 s true clearance 1.05 m"
    quoted:
      - {doc: README.md, anchor: "It prints `reached t = 27.2 s true clearance 1.05 m`"}
      - {doc: docs/env.md, anchor: "it reaches scene1's goal in 27.2 s"}
  - id: readme-from-python
    tested_by:
      test: tests/cli/test_first_use.py::test_the_readme_example_works_as_printed
      expects: "reached | scene scene2 | stack paper with own planner | seed 3"
    quoted:
      - {doc: README.md, anchor: '# "... | stack paper with own planner | ..."'}
  - id: readme-scene2-figure
    run: scene2
    outcome: reached
    figures: {sim_time: "56.9 +- 0.01", replans: 1, contacts: 0}
    quoted:
      - {doc: README.md, anchor: "the box that appears in the corridor, the stop and the replanned path"}
      - {doc: docs/logging.md, anchor: "command on scene2's 56.9 s run (seed 0)"}
      - {doc: docs/performance.md, anchor: "the whole command 6.8x (scene2's 56.9 s run: 570 frames"}
  - id: default-scene1
    run: scene1
    outcome: reached
    figures: {sim_time: "30.95 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/performance.md, anchor: "the current stack reaches in 30.95 s"}
      - {doc: docs/live.md, anchor: "(scene1, seed 0, a 30.95 s run of 5,745"}
      - {doc: docs/live.md, anchor: "(scene1: 30.95 s simulated), the run took 30.95 s of"}
  - id: readme-scene2-seed3
    run: scene2
    seed: 3
    outcome: reached
    figures: {replans: 1, contacts: 0}
    quoted:
      - {doc: README.md, anchor: "gridnav run scene2 --seed 3                   # the paper's second test: a new obstacle, stop, replan"}

  # docs/control.md, the dwa controller: its runs (seed 0, particle filter) against the baseline's
  - id: dwa-scene1
    run: scene1
    set: [stack=dwa]
    outcome: reached
    figures: {sim_time: "20.85 +- 0.01", contacts: 0, min_clearance: "0.200 +- 0.005", replans: 0}
    quoted:
      - {doc: docs/control.md, anchor: "| scene1 | reached | 20.9 s | 0 | 0.20 m | 0 | reached 19.4 s, 0 |"}
      - {doc: docs/control.md, anchor: "for its 20.9 s (418 control steps)"}
  - id: dwa-baseline-scene1
    run: scene1
    set: [stack=baseline]
    outcome: reached
    figures: {sim_time: "19.35 +- 0.01", contacts: 0, replans: 0}
    quoted:
      - {doc: docs/control.md, anchor: "| scene1 | reached | 20.9 s | 0 | 0.20 m | 0 | reached 19.4 s, 0 |"}
      - {doc: docs/control.md, anchor: "against the baseline's 2.1 s for 19.4 s"}
  - id: dwa-scene2
    run: scene2
    set: [stack=dwa]
    outcome: reached
    figures: {sim_time: "28.35 +- 0.01", contacts: 0, min_clearance: "0.044 +- 0.005", replans: 1}
    quoted:
      - {doc: docs/control.md, anchor: "| scene2 | reached | 28.4 s | 0 | 0.04 m | 1 | reached 32.6 s, 2 |"}
  - id: dwa-baseline-scene2
    run: scene2
    set: [stack=baseline]
    outcome: reached
    figures: {sim_time: "32.55 +- 0.01", contacts: 0, replans: 2}
    quoted:
      - {doc: docs/control.md, anchor: "| scene2 | reached | 28.4 s | 0 | 0.04 m | 1 | reached 32.6 s, 2 |"}
  - id: dwa-office1
    run: "office:1"
    set: [stack=dwa]
    outcome: reached
    figures: {sim_time: "37.15 +- 0.01", contacts: 0, min_clearance: "0.038 +- 0.005", replans: 0}
    quoted:
      - {doc: docs/control.md, anchor: "| office:1 | reached | 37.1 s | 0 | 0.04 m | 0 | reached 33.1 s, 0 |"}
      - {doc: docs/control.md, anchor: "where 0.05 m reaches in 28.35 and 37.15 s"}
      - {doc: docs/control.md, anchor: "against 37.15, 36.0, 34.9 and 36.05 s"}
      - {doc: docs/control.md, anchor: "37.1 and 36.1 s against the baseline's 33.1 and 31.6 s"}
  - id: dwa-baseline-office1
    run: "office:1"
    set: [stack=baseline]
    outcome: reached
    figures: {sim_time: "33.05 +- 0.01", contacts: 0, replans: 0}
    quoted:
      - {doc: docs/control.md, anchor: "| office:1 | reached | 37.1 s | 0 | 0.04 m | 0 | reached 33.1 s, 0 |"}
  - id: dwa-field2
    run: "field:2"
    set: [stack=dwa]
    outcome: reached
    figures: {sim_time: "36.05 +- 0.01", contacts: 0, min_clearance: "0.038 +- 0.005", replans: 0}
    quoted:
      - {doc: docs/control.md, anchor: "| field:2 | reached | 36.1 s | 0 | 0.04 m | 0 | reached 31.6 s, 0 |"}
      - {doc: docs/control.md, anchor: "against 37.15, 36.0, 34.9 and 36.05 s"}
      - {doc: docs/control.md, anchor: "37.1 and 36.1 s against the baseline's 33.1 and 31.6 s"}
  - id: dwa-baseline-field2
    run: "field:2"
    set: [stack=baseline]
    outcome: reached
    figures: {sim_time: "31.6 +- 0.01", contacts: 0, replans: 0}
    quoted:
      - {doc: docs/control.md, anchor: "| field:2 | reached | 36.1 s | 0 | 0.04 m | 0 | reached 31.6 s, 0 |"}
  - id: dwa-office2
    run: "office:2"
    set: [stack=dwa]
    outcome: reached
    figures: {sim_time: "36.0 +- 0.01", contacts: 0, min_clearance: "0.066 +- 0.002"}
    quoted:
      - {doc: docs/control.md, anchor: "With the same defaults office:2 (36.0 s)"}
      - {doc: docs/control.md, anchor: "against 37.15, 36.0, 34.9 and 36.05 s"}
  - id: dwa-field1
    run: "field:1"
    set: [stack=dwa]
    outcome: reached
    figures: {sim_time: "34.9 +- 0.01", contacts: 0, replans: 0, min_clearance: "0.032 +- 0.002"}
    quoted:
      - {doc: docs/control.md, anchor: "and field:1 (34.9 s, no replan) reach too"}
      - {doc: docs/control.md, anchor: "against 37.15, 36.0, 34.9 and 36.05 s"}
  # the occdist_scale row: 0.01 on the six runs (its brief safety stops, from the logs' events and no run figure:
  # office:1 9, office:2 5, field:1 13, field:2 20 against 0.05's 4, 0, 5, 4)
  - id: dwa-occdist0.01-scene1
    run: scene1
    set: [stack=dwa, controller.occdist_scale=0.01]
    outcome: reached
    figures: {sim_time: "20.7 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "(scene1 and scene2: 20.7 and 27.5 s against 20.85 and 28.35 s)"}
  - id: dwa-occdist0.01-scene2
    run: scene2
    set: [stack=dwa, controller.occdist_scale=0.01]
    outcome: reached
    figures: {sim_time: "27.5 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "(scene1 and scene2: 20.7 and 27.5 s against 20.85 and 28.35 s)"}
  - id: dwa-occdist0.01-office1
    run: "office:1"
    set: [stack=dwa, controller.occdist_scale=0.01]
    outcome: reached
    figures: {sim_time: "41.4 +- 0.01", contacts: 0, min_clearance: "0.037 +- 0.002"}
    quoted:
      - {doc: docs/control.md, anchor: "office:1 41.4 s, office:2 38.55 s, field:1 40.75 s, field:2 44.7 s"}
  - id: dwa-occdist0.01-office2
    run: "office:2"
    set: [stack=dwa, controller.occdist_scale=0.01]
    outcome: reached
    figures: {sim_time: "38.55 +- 0.01", contacts: 0, min_clearance: "0.039 +- 0.002"}
    quoted:
      - {doc: docs/control.md, anchor: "office:1 41.4 s, office:2 38.55 s, field:1 40.75 s, field:2 44.7 s"}
  - id: dwa-occdist0.01-field1
    run: "field:1"
    set: [stack=dwa, controller.occdist_scale=0.01]
    outcome: reached
    figures: {sim_time: "40.75 +- 0.01", contacts: 0, min_clearance: "0.024 +- 0.002"}
    quoted:
      - {doc: docs/control.md, anchor: "office:1 41.4 s, office:2 38.55 s, field:1 40.75 s, field:2 44.7 s"}
  - id: dwa-occdist0.01-field2
    run: "field:2"
    set: [stack=dwa, controller.occdist_scale=0.01]
    outcome: reached
    figures: {sim_time: "44.7 +- 0.01", contacts: 0, min_clearance: "0.028 +- 0.002"}
    quoted:
      - {doc: docs/control.md, anchor: "office:1 41.4 s, office:2 38.55 s, field:1 40.75 s, field:2 44.7 s"}
  - id: dwa-lookahead0.6-scene1
    run: scene1
    set: [stack=dwa, controller.lookahead=0.6]
    outcome: reached
    figures: {sim_time: "34.1 +- 0.01"}
    quoted:
      - {doc: docs/control.md, anchor: "(scene1 34 s instead of 21 s, office:2 57 s instead of 36 s)"}
  - id: dwa-lookahead0.6-office2
    run: "office:2"
    set: [stack=dwa, controller.lookahead=0.6]
    outcome: reached
    figures: {sim_time: "56.7 +- 0.01"}
    quoted:
      - {doc: docs/control.md, anchor: "(scene1 34 s instead of 21 s, office:2 57 s instead of 36 s)"}
  - id: dwa-margin0.1-scene2
    run: scene2
    set: [stack=dwa, controller.margin=0.1, time_limit=30]
    outcome: timeout
    figures: {goal_distance: "7.15 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "still 7.15 and 14.45 m from the goal at 30 s (`--set controller.margin=0.1 --set time_limit=30`)"}
  - id: dwa-margin0.1-office1
    run: "office:1"
    set: [stack=dwa, controller.margin=0.1, time_limit=30]
    outcome: timeout
    figures: {goal_distance: "14.45 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "still 7.15 and 14.45 m from the goal at 30 s (`--set controller.margin=0.1 --set time_limit=30`)"}

  # docs/control.md, the robust stack's passing of nodes
  - id: robust-pass-nodes-office102
    run: "office:102"
    set: [stack=robust, localizer.preset=degraded]
    seed: 100
    outcome: reached
    figures: {sim_time: "110.15 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "with it, it reaches in 110.15 s"}
  - id: robust-pass-nodes-off-office102
    run: "office:102"
    set: [stack=robust, localizer.preset=degraded, controller.pass_nodes=false]
    seed: 100
    outcome: timeout
    figures: {sim_time: "156.5 +- 0.01", goal_distance: "2.23 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "the run times out 2.23 m short at 156.5 s"}
  - id: robust-pass-nodes-pf-office102
    run: "office:102"
    set: [stack=robust]
    seed: 100
    outcome: reached
    figures: {sim_time: "90.1 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "90.1 s with it and without it"}
  - id: robust-pass-nodes-off-pf-office102
    run: "office:102"
    set: [stack=robust, controller.pass_nodes=false]
    seed: 100
    outcome: reached
    figures: {sim_time: "90.1 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "90.1 s with it and without it"}

  # docs/control.md, the robust stack's re-localization on the fault scenes (behaviour reference, robust-pf)
  - id: robust-relocalize-push
    run: push
    set: [stack=robust, localizer.type=particle_filter]
    outcome: reached
    figures: {sim_time: "31.2 +- 0.01", loc_error_max: "0.83 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "31.2 s (position error at most 0.83 m), and without re-localization (`--set recovery.relocalize=false`)"}
  - id: robust-relocalize-off-push
    run: push
    set: [stack=robust, localizer.type=particle_filter, recovery.relocalize=false]
    outcome: reached
    figures: {sim_time: "36.85 +- 0.01", loc_error_max: "3.00 +- 0.01", replans: 0, contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "the error grows to 3.00 m and it reaches in 36.85 s"}
  - id: robust-relocalize-kidnap
    run: kidnap
    set: [stack=robust, localizer.type=particle_filter]
    outcome: reached
    figures: {sim_time: "39.25 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "the filter is reset where the scan fits and the run reaches in 39.25 s"}
      - {doc: docs/faults.md, anchor: "the kidnap reaches in 39.25 s"}
  - id: robust-relocalize-off-kidnap
    run: kidnap
    set: [stack=robust, localizer.type=particle_filter, recovery.relocalize=false]
    outcome: reached
    figures: {sim_time: "39.85 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "find the robot and it reaches in 39.85 s"}
  - id: robust-relocalize-moving-obstacle
    run: moving_obstacle
    set: [stack=robust, localizer.type=particle_filter]
    outcome: reached
    figures: {sim_time: "64.5 +- 0.01", loc_error_max: "0.072 +- 0.002", contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "The moving obstacle's run reaches in 64.5 s"}
  - id: robust-relocalize-off-moving-obstacle
    run: moving_obstacle
    set: [stack=robust, localizer.type=particle_filter, recovery.relocalize=false]
    outcome: no_path
    figures: {sim_time: "39.9 +- 0.01", loc_error_max: "3.90 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/control.md, anchor: "without re-localization it ends `no_path` at 39.9 s"}

  # docs/planning.md, time to goal on the offices (each office, both stacks, the particle filter)
  - id: planning-office0-paper
    run: "office:0"
    set: [stack=paper]
    outcome: reached
    figures: {sim_time: "54.7 +- 0.01", contacts: 0, min_clearance: "0.328 +- 0.005"}
    quoted:
      - {doc: docs/planning.md, anchor: "| 0 | 54.7 | 29.65 | 1.84 | 0.33 |"}
  - id: planning-office0-baseline
    run: "office:0"
    set: [stack=baseline]
    outcome: reached
    figures: {sim_time: "29.65 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/planning.md, anchor: "| 0 | 54.7 | 29.65 | 1.84 | 0.33 |"}
  - id: planning-office1-paper
    run: "office:1"
    set: [stack=paper]
    outcome: reached
    figures: {sim_time: "62.25 +- 0.01", contacts: 0, min_clearance: "0.033 +- 0.005", replans: 2}
    quoted:
      - {doc: docs/planning.md, anchor: "| 1 | 62.25 | 33.05 | 1.88 | 0.03 |"}
      - {doc: docs/planning.md, anchor: "(a backup and two safety replans) and drives 6.3 m of its 17.5 m"}
  - id: planning-office1-baseline
    run: "office:1"
    set: [stack=baseline]
    outcome: reached
    figures: {sim_time: "33.05 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/planning.md, anchor: "| 1 | 62.25 | 33.05 | 1.88 | 0.03 |"}
  - id: planning-office2-paper
    run: "office:2"
    set: [stack=paper]
    outcome: reached
    figures: {sim_time: "59.55 +- 0.01", contacts: 0, min_clearance: "0.255 +- 0.005"}
    quoted:
      - {doc: docs/planning.md, anchor: "| 2 | 59.55 | 34.45 | 1.73 | 0.26 |"}
  - id: planning-office2-baseline
    run: "office:2"
    set: [stack=baseline]
    outcome: reached
    figures: {sim_time: "34.45 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/planning.md, anchor: "| 2 | 59.55 | 34.45 | 1.73 | 0.26 |"}
  - id: planning-office3-paper
    run: "office:3"
    set: [stack=paper]
    outcome: reached
    figures: {sim_time: "63.9 +- 0.01", contacts: 0, min_clearance: "0.067 +- 0.005"}
    quoted:
      - {doc: docs/planning.md, anchor: "| 3 | 63.9 | 39.8 | 1.61 | 0.07 |"}
  - id: planning-office3-baseline
    run: "office:3"
    set: [stack=baseline]
    outcome: reached
    figures: {sim_time: "39.8 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/planning.md, anchor: "| 3 | 63.9 | 39.8 | 1.61 | 0.07 |"}
  - id: planning-office4-paper
    run: "office:4"
    set: [stack=paper]
    outcome: reached
    figures: {sim_time: "71.85 +- 0.01", contacts: 0, min_clearance: "0.049 +- 0.005"}
    quoted:
      - {doc: docs/planning.md, anchor: "| 4 | 71.85 | 45.25 | 1.59 | 0.05 |"}
  - id: planning-office4-baseline
    run: "office:4"
    set: [stack=baseline]
    outcome: reached
    figures: {sim_time: "45.25 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/planning.md, anchor: "| 4 | 71.85 | 45.25 | 1.59 | 0.05 |"}
  - id: planning-office5-paper
    run: "office:5"
    set: [stack=paper]
    outcome: reached
    figures: {sim_time: "48.0 +- 0.01", contacts: 0, min_clearance: "0.327 +- 0.005"}
    quoted:
      - {doc: docs/planning.md, anchor: "| 5 | 48.0 | 26.2 | 1.83 | 0.33 |"}
  - id: planning-office5-baseline
    run: "office:5"
    set: [stack=baseline]
    outcome: reached
    figures: {sim_time: "26.2 +- 0.01", contacts: 0}
    quoted:
      - {doc: docs/planning.md, anchor: "| 5 | 48.0 | 26.2 | 1.83 | 0.33 |"}

  # docs/plugins.md, the example components together (installed with pip install -e examples/)
  - id: examples-scene1
    run: "scene1"
    set: [planner.type=visibility, controller.type=go_to_goal, localizer.type=scan_odometry]
    outcome: reached
    figures: {contacts: 0}
    needs: gridnav_examples
    quoted:
      - {doc: docs/plugins.md, anchor: "reach `scene1`, `scene2` (the box that appears in the corridor: one"}
  - id: examples-scene2
    run: "scene2"
    set: [planner.type=visibility, controller.type=go_to_goal, localizer.type=scan_odometry]
    outcome: reached
    figures: {contacts: 0, replans: 1}
    needs: gridnav_examples
    quoted:
      - {doc: docs/plugins.md, anchor: "reach `scene1`, `scene2` (the box that appears in the corridor: one"}
  - id: examples-scene3
    run: "scene3"
    set: [planner.type=visibility, controller.type=go_to_goal, localizer.type=scan_odometry]
    outcome: reached
    figures: {contacts: 0}
    needs: gridnav_examples
    quoted:
      - {doc: docs/plugins.md, anchor: "reach `scene1`, `scene2` (the box that appears in the corridor: one"}
  - id: examples-office1
    run: "office:1"
    set: [planner.type=visibility, controller.type=go_to_goal, localizer.type=scan_odometry]
    outcome: reached
    figures: {contacts: 0}
    needs: gridnav_examples
    quoted:
      - {doc: docs/plugins.md, anchor: "reach `scene1`, `scene2` (the box that appears in the corridor: one"}
  - id: examples-field2
    run: "field:2"
    set: [planner.type=visibility, controller.type=go_to_goal, localizer.type=scan_odometry]
    outcome: reached
    figures: {contacts: 0}
    needs: gridnav_examples
    quoted:
      - {doc: docs/plugins.md, anchor: "reach `scene1`, `scene2` (the box that appears in the corridor: one"}
  - id: examples-visibility-scene2-noisy0.1
    run: scene2
    set: [stack=paper, planner.type=visibility, localizer.type=noisy, localizer.level=0.1]
    outcome: reached
    figures: {sim_time: "82.85 +- 0.01", replans: 9, contacts: 0}
    needs: gridnav_examples
    quoted:
      - {doc: docs/plugins.md, anchor: "the robot reaches in 82.85 s after 9 replans"}
