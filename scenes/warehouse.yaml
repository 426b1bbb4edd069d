# A real map: the AWS RoboMaker small warehouse (MIT-0), in maps/aws_small_warehouse/: racks, aisles, small offices.
name: warehouse
description: AWS small warehouse SLAM map, 14 x 21 m; start and goal 12 m apart along the aisles.
seed: 0
stack: paper
world:
  map: maps/aws_small_warehouse/map.yaml
start: [1.22, 4.48, -1.5708]
goal: [1.22, -7.52]
goal_tolerance: 0.3
time_limit: 240
prior:
  resolution: 0.05
  noise: {prob_sigma: 0.02}
