# Scene 3 (after the paper's Fig. 6c): four rooms around a hall, two doorways to pass, furniture of which
# some is missing from the robot's map (known: false): the map is only partially known.
name: scene3
description: Four rooms around a central hall; two pieces of furniture are not in the robot's map.
seed: 0
stack: paper
world:
  bounds: [0.0, 0.0, 16.0, 12.0]
  walls:
    - [0.0, 0.0, 16.0, 0.15]
    - [0.0, 11.85, 16.0, 12.0]
    - [0.0, 0.0, 0.15, 12.0]
    - [15.85, 0.0, 16.0, 12.0]
    # the hall is x 5 .. 11; rooms west (x < 5) and east (x > 11), split at y = 6
    - [4.925, 0.15, 5.075, 2.2]
    - [4.925, 3.3, 5.075, 8.7]           # west door (south room) y 2.2 .. 3.3
    - [4.925, 9.8, 5.075, 11.85]         # west door (north room) y 8.7 .. 9.8
    - [10.925, 0.15, 11.075, 2.5]
    - [10.925, 3.6, 11.075, 8.4]         # east doors y 2.5 .. 3.6 and 8.4 .. 9.5
    - [10.925, 9.5, 11.075, 11.85]
    - [0.15, 5.925, 4.925, 6.075]
    - [11.075, 5.925, 15.85, 6.075]
  obstacles:
    - {name: table_w, rect: [1.5, 2.0, 3.0, 3.0]}
    - {name: bed, rect: [0.15, 9.5, 2.2, 11.85]}
    - {name: hall_plant, rect: [7.6, 5.6, 8.4, 6.4]}
    - {name: desk_e, rect: [13.0, 9.0, 15.0, 10.0]}
    - {name: new_chair, rect: [7.0, 8.2, 7.6, 8.8], known: false}
    - {name: new_crate, rect: [12.4, 4.4, 13.2, 5.2], known: false}
start: [1.4, 4.6, 0.0]
goal: [14.0, 1.6]
goal_tolerance: 0.3
time_limit: 180
prior:
  resolution: 0.05
  noise: {prob_sigma: 0.02, holes: 0.01}   # speckles: see docs/refinement.md
