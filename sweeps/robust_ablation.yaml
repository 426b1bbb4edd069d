# What each change of the robust stack buys (docs/control.md): the robust controller with its changes
# switched off one by one, under the correlated noisy model at 0.3 and 0.5 m, on the tuning scenes
# (scenes 1-3 and offices 0-4, run seed 0). 8 scenes x 2 levels x 4 variants = 64 runs.
#   nice -n 10 gridnav sweep sweeps/robust_ablation.yaml -o out/robust_ablation --workers 1
name: robust_ablation
scenes: [scene1, scene2, scene3, "office:0", "office:1", "office:2", "office:3", "office:4"]
seeds: [0]
record: false
grid:
  stack: [robust]
regimes:
  noisy0.3: {localizer.type: noisy, localizer.level: 0.3}
  noisy0.5: {localizer.type: noisy, localizer.level: 0.5}
variants:
  - label: odom_only
    set: {controller.register_stops: false, controller.register_anchor: false, controller.replan_from_correction: false}
  - label: odom_stops
    set: {controller.register_anchor: false, controller.replan_from_correction: false}
  - label: odom_stops_anchor
    set: {controller.replan_from_correction: false}
  - label: all
group_by: [regime, variant]
