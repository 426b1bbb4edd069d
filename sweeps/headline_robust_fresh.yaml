# The headline sweep's robust rows on fresh run seeds (200-203): the same 15 held-out scenes x 8 regimes =
# 480 runs, on seeds no run looked at while the robust stack was tuned (its tuning: sweeps/robust_tune.yaml).
#   nice -n 10 gridnav sweep sweeps/headline_robust_fresh.yaml -o out/headline_robust_fresh --workers 1
name: headline_robust_fresh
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
seeds: 200-203
grid:
  stack: [robust]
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
