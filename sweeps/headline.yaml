# The headline result: how often each stack reaches the goal (truth within the tolerance) and arrives
# (stops, believing it is at the goal), its contacts and its true final distance to the goal, under
# localization error regimes like real localizers' (docs/localization.md), on held-out scenes and seeds
# (tuning used office seeds 0-9 and run seeds 0-4; this sweep uses offices 100-107, fields 100-101 and run
# seeds 100-103). 15 scenes x 4 seeds = 60 runs per stack and regime; x 3 stacks x 8 regimes = 1440 runs.
#   nice -n 10 gridnav sweep sweeps/headline.yaml -o out/headline --workers 2 --plot out/headline.png
#   gridnav sweep sweeps/headline.yaml -o out/headline --resume     # after an interruption
name: headline
scenes:
  - scene1
  - scene2
  - scene3
  - office:100
  - office:101
  - office:102
  - office:103
  - office:104
  - office:105
  - office:106
  - office:107
  - field:100
  - field:101
  - house
  - warehouse
seeds: 100-103
grid:
  stack: [paper, robust, baseline]
regimes:
  pf: {localizer.type: particle_filter}
  paper_hits: {localizer.type: particle_filter, localizer.model: paper_hits}
  degraded: {localizer.preset: degraded}   # docs/localization.md
  ekf: {localizer.type: ekf}
  noisy0.1: {localizer.type: noisy, localizer.level: 0.1}
  noisy0.2: {localizer.type: noisy, localizer.level: 0.2}
  noisy0.3: {localizer.type: noisy, localizer.level: 0.3}
  noisy0.5: {localizer.type: noisy, localizer.level: 0.5}
group_by: [stack, regime]
record: false   # outcomes and metrics only (a run's log: gridnav run SCENE --seed N --set ...)
