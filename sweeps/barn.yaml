# BARN Challenge worlds (docs/barn.md: the challenge's start, goal, 1 m success radius, 100 s limit; score and
# SPL per run). ../shared/barn holds worlds N with N mod 6 != 0.
#
# HELD OUT, declared before any tuning on BARN worlds: the 50 worlds with N mod 5 == 3 (this file), every seed.
# Tuning may look only at the 50 worlds with N mod 5 == 1 (sweeps/barn_tune.yaml, seed 0); no other world is
# looked at while tuning. The challenge's published DWA figure (50 held-out worlds x 10 runs: success 0.88,
# collision 0.048, timeout 0.072, score 0.1693) is the peer for the dwa rows.
# 50 worlds x 2 seeds x 4 stacks x 3 regimes = 1200 runs.
#   nice -n 10 gridnav sweep sweeps/barn.yaml -o out/barn --workers 2
name: barn
scenes:
  - barn:3
  - barn:8
  - barn:13
  - barn:23
  - barn:28
  - barn:33
  - barn:38
  - barn:43
  - barn:53
  - barn:58
  - barn:63
  - barn:68
  - barn:73
  - barn:83
  - barn:88
  - barn:93
  - barn:98
  - barn:103
  - barn:113
  - barn:118
  - barn:123
  - barn:128
  - barn:133
  - barn:143
  - barn:148
  - barn:153
  - barn:158
  - barn:163
  - barn:173
  - barn:178
  - barn:183
  - barn:188
  - barn:193
  - barn:203
  - barn:208
  - barn:213
  - barn:218
  - barn:223
  - barn:233
  - barn:238
  - barn:243
  - barn:248
  - barn:253
  - barn:263
  - barn:268
  - barn:273
  - barn:278
  - barn:283
  - barn:293
  - barn:298
seeds: 0-1
grid:
  stack: [paper, robust, baseline, dwa]
regimes:
  pf: {localizer.type: particle_filter}
  degraded: {localizer.preset: degraded}   # docs/localization.md
  noisy0.3: {localizer.type: noisy, localizer.level: 0.3}
group_by: [stack, regime]
record: false   # outcomes, metrics, the BARN score and SPL (a run's log: gridnav run barn:N --seed S --set ...)
