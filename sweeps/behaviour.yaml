# Behaviour reference: every stack with every kind of localizer on the fast matrix's scenes and on every fault
# scene, one run each, logs recorded. Record it at two commits and compare the logs message by message; a
# refactor that claims to change nothing must print "identical" (docs/architecture.md, "Behaviour checks").
# 15 scenes x 9 variants = 135 runs, about 5 minutes on one worker. Run both sweeps from a checkout's root.
#   nice -n 10 gridnav sweep sweeps/behaviour.yaml -o out/behaviour-before --workers 1
#   nice -n 10 gridnav sweep sweeps/behaviour.yaml -o out/behaviour-after --workers 1
#   gridnav diff out/behaviour-before/logs out/behaviour-after/logs
name: behaviour
scenes:
  - scene1
  - scene2
  - scene3
  - office:1
  - field:2
  - scenes/faults/beam_dropout.yaml
  - scenes/faults/blackout_long.yaml
  - scenes/faults/blackout_short.yaml
  - scenes/faults/kidnap.yaml
  - scenes/faults/moving_obstacle.yaml
  - scenes/faults/odometry_bias.yaml
  - scenes/faults/push.yaml
  - scenes/faults/spawn_ahead.yaml
  - scenes/faults/spurious_returns.yaml
  - scenes/faults/wheel_slip.yaml
seeds: [0]
variants:
  - {label: paper-truth, set: {stack: paper, localizer.type: truth}}
  - {label: baseline-truth, set: {stack: baseline, localizer.type: truth}}
  - {label: paper-noisy0.1, set: {stack: paper, localizer.type: noisy, localizer.level: 0.1}}
  - {label: baseline-noisy0.1, set: {stack: baseline, localizer.type: noisy, localizer.level: 0.1}}
  - {label: robust-noisy0.2, set: {stack: robust, localizer.type: noisy, localizer.level: 0.2}}
  - {label: paper-pf, set: {stack: paper, localizer.type: particle_filter}}
  - {label: baseline-pf, set: {stack: baseline, localizer.type: particle_filter}}
  - {label: robust-pf, set: {stack: robust, localizer.type: particle_filter}}
  - {label: paper-ekf, set: {stack: paper, localizer.type: ekf}}
group_by: [variant]
record: true
