# The cluttered-field result: every generated field field:0 .. field:49 (docs/scenes.md), three stacks (paper, robust,
# baseline), the particle filter, one run each (run seed 0). 50 fields x 3 stacks = 150 runs, about 5 minutes of CPU.
#   gridnav sweep sweeps/fields.yaml -o out/fields --workers 2
name: fields
scenes: [
  'field:0', 'field:1', 'field:2', 'field:3', 'field:4', 'field:5', 'field:6', 'field:7', 'field:8',
  'field:9', 'field:10', 'field:11', 'field:12', 'field:13', 'field:14', 'field:15', 'field:16',
  'field:17', 'field:18', 'field:19', 'field:20', 'field:21', 'field:22', 'field:23', 'field:24',
  'field:25', 'field:26', 'field:27', 'field:28', 'field:29', 'field:30', 'field:31', 'field:32',
  'field:33', 'field:34', 'field:35', 'field:36', 'field:37', 'field:38', 'field:39', 'field:40',
  'field:41', 'field:42', 'field:43', 'field:44', 'field:45', 'field:46', 'field:47', 'field:48',
  'field:49'
]
seeds: [0]
set:
  localizer.type: particle_filter
grid:
  stack: [paper, robust, baseline]
group_by: [stack]
record: false
