# The headline result: success rate and contacts against localization error, the paper's stack against the
# baseline, on the paper's three scenes. 3 scenes x 2 stacks x 5 error levels x 5 seeds = 150 runs.
#   gridnav sweep sweeps/headline.yaml -o out/headline --workers 2 --plot out/headline.png
name: headline
scenes: [scene1, scene2, scene3]
seeds: 0-4
set:
  localizer.type: noisy          # truth plus the NoiseModel.level(<level>) error model
grid:
  stack: [paper, baseline]
  localizer.level: [0.0, 0.05, 0.1, 0.2, 0.3]   # m, nominal position error
group_by: [stack, localizer.level]
