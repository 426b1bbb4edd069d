# A real SLAM map: the AWS RoboMaker small house (MIT-0), in maps/aws_small_house/ (its SOURCE.md: origin, licence).
# Its occupied cells become the world's walls; the robot is given the same map with synthetic noise.
name: house
description: AWS small house SLAM map, ~19 x 11 m of rooms and furniture; start and goal 18 m apart.
seed: 0
stack: paper
world:
  map: maps/aws_small_house/map.yaml
start: [-8.6, -3.55, 0.0]
goal: [8.6, 2.45]
goal_tolerance: 0.3
time_limit: 240
prior:
  resolution: 0.05
  noise: {prob_sigma: 0.02}
