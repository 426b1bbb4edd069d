# A real map: the TurtleBot 4 maze (Apache-2.0), the largest real map (670 x 669 cells at 0.03 m), in
# maps/tb4_maze/. Block interiors are unknown in the map (and so occupied for the robot).
name: maze
description: TurtleBot 4 block maze, 20 x 20 m, 1.5-3 m corridors; start and goal 12 m apart.
seed: 0
stack: paper
world:
  map: maps/tb4_maze/maze.yaml
start: [-3.96, 6.18, 0.0]
goal: [5.64, -1.02]
goal_tolerance: 0.3
time_limit: 300
prior:
  resolution: 0.05
  noise: {prob_sigma: 0.02}
