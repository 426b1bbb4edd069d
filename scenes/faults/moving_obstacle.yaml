# Fault scene: moving_obstacle on the scene2 layout (a copy of scenes/scene2.yaml; only name, description,
# events and expect differ). A 0.6 x 1.2 m trolley across the robot's lane drifts south at 0.12 m/s; the robot must stop for it
# (controller and safety layer), wait or go round, and never touch it.
name: fault_moving_obstacle
description: A box crosses the corridor in front of the robot.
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
expect: any
events:
  - {type: moving_obstacle, name: trolley, rect: [7.6, 4.6, 8.2, 5.8], velocity: [0.0, -0.12],
     when_near: [5.0, 5.0], distance: 0.6}
