# Tuning the robust stack under the filter regimes and noisy 0.5 m on tuning scenes and seeds only (the
# headline's offices 100-107, fields 100-101 and run seeds 100-103 are held out): 19 scenes x 3 seeds x
# 3 regimes = 171 runs.
#   nice -n 10 gridnav sweep sweeps/robust_tune.yaml -o out/robust_tune --workers 2
name: robust_tune
scenes: [scene1, scene2, scene3, "office:0", "office:1", "office:2", "office:3", "office:4", "office:5",
         "office:6", "office:7", "office:8", "office:9", "field:0", "field:1", "field:2", "field:3", house,
         warehouse]
seeds: 0-2
record: false
grid:
  stack: [robust]
regimes:
  degraded: {localizer.preset: degraded}
  paper_hits: {localizer.type: particle_filter, localizer.model: paper_hits}
  noisy0.5: {localizer.type: noisy, localizer.level: 0.5}
group_by: [regime]
