# Real maps nobody tuned on (docs/scenes.md, "Real maps"): pairs 0-3 of the five shared maps that hold
# pairs 10-40 m apart (tb3_world, a 5 m arena, holds none), run seeds 0-3, three stacks, three localization
# regimes: 20 scenes x 4 seeds = 80 runs per stack and regime; x 3 stacks x 3 regimes = 720 runs.
#
# HELD OUT, declared before any tuning on these maps: pairs 2 and 3 of every map (with every seed) and run
# seeds 2 and 3 (with every pair). Tuning may look only at pairs 0-1 with seeds 0-1 (sweeps/real_maps_tune.yaml,
# 180 runs). The figures are the held-out runs': pairs 2-3 with seeds 0-3 (new places) and pairs 0-1 with
# seeds 2-3 (fresh seeds on the tuning places), reported apart; filter results.csv by scene and seed.
#   nice -n 10 gridnav sweep sweeps/real_maps.yaml -o out/real_maps --workers 2
#   gridnav sweep sweeps/real_maps.yaml -o out/real_maps --resume     # after an interruption
name: real_maps
scenes:
  - real:aws_small_house:0
  - real:aws_small_house:1
  - real:aws_small_house:2
  - real:aws_small_house:3
  - real:aws_small_warehouse:0
  - real:aws_small_warehouse:1
  - real:aws_small_warehouse:2
  - real:aws_small_warehouse:3
  - real:freiburg_aces:0
  - real:freiburg_aces:1
  - real:freiburg_aces:2
  - real:freiburg_aces:3
  - real:freiburg_csail:0
  - real:freiburg_csail:1
  - real:freiburg_csail:2
  - real:freiburg_csail:3
  - real:tb4_maze:0
  - real:tb4_maze:1
  - real:tb4_maze:2
  - real:tb4_maze:3
seeds: 0-3
grid:
  stack: [paper, robust, baseline]
regimes:
  pf: {localizer.type: particle_filter}
  degraded: {localizer.preset: degraded}   # docs/localization.md
  noisy0.3: {localizer.type: noisy, localizer.level: 0.3}
group_by: [stack, regime]
record: false   # outcomes and metrics only (a run's log: gridnav run SCENE --seed N --set ...)
