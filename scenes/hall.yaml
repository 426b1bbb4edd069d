# Open space: a hall larger than the lidar's range. Along the whole route every wall is more than the
# lidar's range_max (8 m) away, so every beam comes back without a return: free space, not a sensor fault.
# Both stacks must drive across and finish here (the safety layer's blind rule counts readings, not returns).
name: hall
description: A 24 x 20 m empty hall; start and goal 6 m apart, more than 8 m from every wall.
seed: 0
stack: paper
world:
  bounds: [0.0, 0.0, 24.0, 20.0]
  walls:
    - [0.0, 0.0, 24.0, 0.15]      # south
    - [0.0, 19.85, 24.0, 20.0]    # north
    - [0.0, 0.0, 0.15, 20.0]      # west
    - [23.85, 0.0, 24.0, 20.0]    # east
start: [9.0, 10.0, 0.0]
goal: [15.0, 10.0]
goal_tolerance: 0.3
time_limit: 60
prior:
  resolution: 0.05
  noise: {prob_sigma: 0.02, holes: 0.01}
