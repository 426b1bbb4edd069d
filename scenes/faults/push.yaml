# Fault scene: push on the scene1 layout (a copy of scenes/scene1.yaml; only name, description,
# events and expect differ). An external force the odometry does not see. Expect any: a shove may leave the robot
# facing a wall it then will not drive into (stuck), but never a contact.
name: fault_push
description: A sideways shove of 150 N for 0.4 s in the first room (below about 100 N the wheels hold).
seed: 0
stack: paper
world:
  bounds: [0.0, 0.0, 12.0, 8.0]
  walls:
    - [0.0, 0.0, 12.0, 0.15]      # south
    - [0.0, 7.85, 12.0, 8.0]      # north
    - [0.0, 0.0, 0.15, 8.0]       # west
    - [11.85, 0.0, 12.0, 8.0]     # east
    - [5.925, 0.0, 6.075, 3.4]    # dividing wall, below the doorway
    - [5.925, 4.6, 6.075, 8.0]    # dividing wall, above the doorway (door 3.4 .. 4.6)
  obstacles:
    - {name: table, rect: [2.2, 4.6, 3.6, 5.6]}
    - {name: shelf, rect: [0.15, 6.9, 2.0, 7.85]}
    - {name: desk, rect: [8.0, 1.6, 9.6, 2.4]}
    - {name: cabinet, rect: [10.6, 4.0, 11.85, 5.0]}
start: [1.2, 1.2, 0.0]
goal: [10.6, 6.6]
goal_tolerance: 0.3
time_limit: 120
prior:
  resolution: 0.05
  noise: {prob_sigma: 0.02, holes: 0.01}   # speckles: see docs/refinement.md
expect: any
events:
  - {type: push, at_time: 8.0, velocity: [0.0, 150.0], duration: 0.4}
