# The tuning part of sweeps/real_maps.yaml: pairs 0-1 of the five maps with run seeds 0-1, the only runs
# on the real maps that tuning may look at (pairs 2-3 and seeds 2-3 are held out): 10 scenes x 2 seeds x
# 3 stacks x 3 regimes = 180 runs.
#   nice -n 10 gridnav sweep sweeps/real_maps_tune.yaml -o out/real_maps_tune --workers 2
name: real_maps_tune
scenes:
  - real:aws_small_house:0
  - real:aws_small_house:1
  - real:aws_small_warehouse:0
  - real:aws_small_warehouse:1
  - real:freiburg_aces:0
  - real:freiburg_aces:1
  - real:freiburg_csail:0
  - real:freiburg_csail:1
  - real:tb4_maze:0
  - real:tb4_maze:1
seeds: 0-1
grid:
  stack: [paper, robust, baseline]
regimes:
  pf: {localizer.type: particle_filter}
  degraded: {localizer.preset: degraded}
  noisy0.3: {localizer.type: noisy, localizer.level: 0.3}
group_by: [stack, regime]
record: false
