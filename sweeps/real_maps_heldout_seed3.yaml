# The held-out places of sweeps/real_maps.yaml (pairs 2 and 3 of the five maps, declared held out before any
# tuning) with run seed 3 (also held out; seed 2 is sweeps/real_maps_heldout_seed2.yaml). The paper and robust
# stacks with the particle filter, the robust stack under the degraded filter and noisy 0.3 m:
# 10 scenes x 4 = 40 runs, about 2 minutes on 2 workers. Nothing here is tuned on.
#   nice -n 10 gridnav sweep sweeps/real_maps_heldout_seed3.yaml -o out/real_maps_heldout_seed3 --workers 2
name: real_maps_heldout_seed3
scenes:
  - real:aws_small_house:2
  - real:aws_small_house:3
  - real:aws_small_warehouse:2
  - real:aws_small_warehouse:3
  - real:freiburg_aces:2
  - real:freiburg_aces:3
  - real:freiburg_csail:2
  - real:freiburg_csail:3
  - real:tb4_maze:2
  - real:tb4_maze:3
seeds: [3]
variants:
  - {label: paper-pf, set: {stack: paper, localizer.type: particle_filter}}
  - {label: robust-pf, set: {stack: robust, localizer.type: particle_filter}}
  - {label: robust-degraded, set: {stack: robust, localizer.preset: degraded}}
  - {label: robust-noisy0.3, set: {stack: robust, localizer.type: noisy, localizer.level: 0.3}}
group_by: [variant]
record: false
