# The measurements behind docs/architecture.md's decisions: the paper stack and the baseline with each of
# our additions switched back to the paper's (or off), under a white jitter of 0.1 m (noisy_white, the
# error the tunnel's debounce is for) and a correlated error of 0.2 m (noisy, tau 5 s).
# 4 scenes x 3 seeds x 2 regimes x 11 variants = 264 runs, no logs; about 30 minutes on one worker.
#   nice -n 10 gridnav sweep sweeps/decisions.yaml -o out/decisions --workers 1
# results.md groups them by variant and regime; results.csv has every run (scene, seed, outcome, reason).
name: decisions
scenes: [scene1, scene2, scene3, office:1]
seeds: 0-2
regimes:
  white0.1: {localizer.type: noisy_white, localizer.level: 0.1}
  noisy0.2: {localizer.type: noisy, localizer.level: 0.2}
variants:
  - {label: paper, set: {stack: paper}}
  - {label: paper-printed-inflation, set: {stack: paper, planner.inflation: paper}}
  - {label: paper-no-debounce, set: {stack: paper, controller.exit_debounce: 1}}
  - {label: paper-no-goal-reach, set: {stack: paper, controller.goal_reach: 0.0}}
  - {label: paper-10-exits, set: {stack: paper, controller.max_tunnel_exits: 10}}
  - {label: paper-unregistered-updates, set: {stack: paper, register_map_updates: false}}
  - {label: paper-no-patience, set: {stack: paper, recovery.wait_for_start: false}}
  - {label: paper-no-backup, set: {stack: paper, safety.backup_after: 0.0}}
  - {label: baseline, set: {stack: baseline}}
  - {label: baseline-no-patience, set: {stack: baseline, recovery.wait_for_start: false}}
  - {label: baseline-no-backup, set: {stack: baseline, safety.backup_after: 0.0}}
group_by: [variant, regime]
record: false
