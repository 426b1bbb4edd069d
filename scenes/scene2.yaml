# Scene 2 (after the paper's Fig. 6b and Fig. 8): a new obstacle appears on the planned path. The robot
# must stop in time, add what its lidar sees to the map, replan and reach the goal.
name: scene2
description: Two rooms and a 3 m wide corridor; a 0.6 m box appears in the corridor when the robot nears it.
seed: 0
stack: paper
world:
  bounds: [0.0, 0.0, 14.0, 9.0]
  walls:
    - [0.0, 0.0, 14.0, 0.15]
    - [0.0, 8.85, 14.0, 9.0]
    - [0.0, 0.0, 0.15, 9.0]
    - [13.85, 0.0, 14.0, 9.0]
    # corridor (y 3 .. 6) between a south wall and a north wall, each with a doorway
    - [0.15, 2.925, 2.0, 3.075]
    - [3.2, 2.925, 13.85, 3.075]      # south room door at x 2.0 .. 3.2
    - [0.15, 5.925, 10.8, 6.075]
    - [12.0, 5.925, 13.85, 6.075]     # north room door at x 10.8 .. 12.0
    - [7.0, 0.15, 7.15, 2.925]        # splits the south side into two rooms
  obstacles:
    - {name: bench, rect: [4.5, 0.15, 6.5, 0.8]}
    - {name: sofa, rect: [1.0, 7.6, 3.5, 8.85]}
    - {name: crate, rect: [9.0, 1.0, 10.0, 2.0]}
start: [1.2, 1.3, 1.5708]
goal: [12.5, 7.6]
goal_tolerance: 0.3
time_limit: 150
prior:
  resolution: 0.05
  noise: {prob_sigma: 0.02, holes: 0.01}   # speckles: see docs/refinement.md
events:
  # in the corridor centre (gaps of 1.1 m either side): any path along the corridor meets it
  - {type: spawn_obstacle, name: new_box, rect: [6.7, 4.2, 7.3, 4.8], when_near: [7.0, 4.5], distance: 3.2}
