# BARN Challenge worlds (docs/barn.md: the challenge's start, goal, 1 m success radius, 100 s limit; score and
# SPL per run). ../shared/barn holds worlds N with N mod 6 != 0.
#
# HELD OUT, declared before any tuning on BARN worlds: the 50 worlds with N mod 5 == 3 (this file), every seed.
# Tuning may look only at the 50 worlds with N mod 5 == 1 (sweeps/barn_tune.yaml, seed 0); no other world is
# looked at while tuning. The challenge's published DWA figure (50 held-out worlds x 10 runs: success 0.88,
# collision 0.048, timeout 0.072, score 0.1693) is the peer for the dwa rows.
# The tuning part's particle-filter runs (sweeps/barn_tune.yaml with its pf regime alone): 50 worlds x seed 0 x
# 4 stacks = 200 runs, 10 minutes on 2 workers.
#   nice -n 10 gridnav sweep sweeps/barn_tune_pf.yaml -o out/barn_tune_pf --workers 2
name: barn_tune_pf
scenes:
  - barn:1
  - barn:11
  - barn:16
  - barn:21
  - barn:26
  - barn:31
  - barn:41
  - barn:46
  - barn:51
  - barn:56
  - barn:61
  - barn:71
  - barn:76
  - barn:81
  - barn:86
  - barn:91
  - barn:101
  - barn:106
  - barn:111
  - barn:116
  - barn:121
  - barn:131
  - barn:136
  - barn:141
  - barn:146
  - barn:151
  - barn:161
  - barn:166
  - barn:171
  - barn:176
  - barn:181
  - barn:191
  - barn:196
  - barn:201
  - barn:206
  - barn:211
  - barn:221
  - barn:226
  - barn:231
  - barn:236
  - barn:241
  - barn:251
  - barn:256
  - barn:261
  - barn:266
  - barn:271
  - barn:281
  - barn:286
  - barn:291
  - barn:296
seeds: [0]
grid:
  stack: [paper, robust, baseline, dwa]
regimes:
  pf: {localizer.type: particle_filter}
group_by: [stack, regime]
record: false   # outcomes, metrics, the BARN score and SPL (a run's log: gridnav run barn:N --seed S --set ...)
