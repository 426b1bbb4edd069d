# Tuning the robust stack to arrive under the degraded particle filter and noisy 0.5 m (docs/control.md,
# "Arriving under a considerable error"): tuning scenes and seeds only (the headline's are held out).
# 10 scenes x 3 seeds x 2 regimes = 60 runs a variant.
#   nice -n 10 gridnav sweep sweeps/robust_arrive.yaml -o out/robust_arrive --workers 1
name: robust_arrive
scenes: [scene1, scene2, scene3, "office:0", "office:1", "office:2", "office:3", "office:4", "field:0", "field:1"]
seeds: 0-2
record: false
grid:
  stack: [robust]
regimes:
  degraded: {localizer.preset: degraded}
  noisy0.5: {localizer.type: noisy, localizer.level: 0.5}
group_by: [regime, variant]
