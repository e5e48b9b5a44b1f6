# Issue 9, "self-play makes both sides better", where a target can hide: a learned target
# that knows where the pursuers are. "Why the self-play team trails" (BENCHMARKS.md)
# measured that every learned target breaks sight about as often as evasive but lets the
# pursuers stay close (greedy_pursuit's return 24.4-71.8 against them, median 43.6, against
# 28.5 for evasive), so a team trained only against learned targets never meets one as
# hard as evasive in return. Negating only the team's tracking (occluded_selfplay_track)
# did not change that on its seed 0 (training return 105.4). The other cause measured in
# `paper` is the target's sensing: with env.target_knows_pursuers (the privileged option,
# every pursuer's position and velocity in the target's vector) the default target
# allowed greedy_pursuit 36.4 instead of 54.2, below evasive's 43.4 ("Why the learned
# target does not"). The question: does a self-play team trained against such a target
# reach its sparring twin's return against evasive? The team's own sensing is unchanged
# (the paper's), and no world has a scripted opponent. This is occluded_selfplay_ent with
# env.target_knows_pursuers true, nothing else changed, the same seeds and budget; written
# on 2026-12-25 before any run of it. Compared with the sparring twin occluded_critic_ent:
# `needsrl bench contest --runs OCCENT-s0 ... OCCORACLE-s0 ...`, its targets by `needsrl
# evaluate RUN --team greedy_pursuit --episodes 500 --json`, and the pairs by
# scripts/selfplay_pairs.py. Not the paper's target: its sensing is privileged on purpose,
# so its target-side scores say what a target could do, not what the paper's target does.
name: occluded_selfplay_oracle
base:
  total_env_steps: 2000000
  env.scenario: occluded
  env.target_knows_pursuers: true
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
  sparring_fraction: 0.0
seeds: [0, 1, 2]
