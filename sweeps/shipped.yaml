# Every shipped scene and the generated offices office:0 .. office:19 still reach, with every stack and
# the particle filter, one run each (run seed 0). 27 scenes x 3 stacks = 81 runs, a few minutes on 2 workers.
#   gridnav sweep sweeps/shipped.yaml -o out/shipped --workers 2
name: shipped
scenes: [
  scene1, scene2, scene3, house, warehouse, maze, hall,
  'office:0', 'office:1', 'office:2', 'office:3', 'office:4', 'office:5', 'office:6', 'office:7',
  'office:8', 'office:9', 'office:10', 'office:11', 'office:12', 'office:13', 'office:14', 'office:15',
  'office:16', 'office:17', 'office:18', 'office:19'
]
seeds: [0]
set:
  localizer.type: particle_filter
grid:
  stack: [paper, robust, baseline]
group_by: [stack]
record: false
