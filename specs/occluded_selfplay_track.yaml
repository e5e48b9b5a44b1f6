# Issue 9, "self-play makes both sides better", where a target can hide: the target's
# zero-sum term on the team's tracking only. Every learned team trained in occluded scores
# 65-120 team return against its co-learning target in the last 400k env-steps of a 2M run,
# against 0-20 against evasive in the same run's sparring worlds, at the same success
# (0.82-0.92 against 0.81-0.88; `python scripts/compare_curves.py
# records/occluded_critic_ent/base-s0 ... --window 400000`, BENCHMARKS.md): the learned
# targets break sight as often as evasive but let the pursuers stay close, so a team that
# trains only against them never meets an opponent as hard as evasive in return. A
# suspect in the reward: Eq. 7's -r_total also carries the team's existence and
# relatedness needs, which the target moves only by coming near the UGV (it is one of the
# UGV's hazards, Eq. 1) and which are otherwise noise to it. target_zero_sum tracking
# negates only the team's growth terms (its tracking of the target), which leaves
# evading as the target's one way to lower what it negates. This is
# occluded_selfplay_ent (no scripted opponent in any world) with env.target_zero_sum
# tracking, nothing else changed, the same seeds and budget; written on 2026-12-25 before
# any run of it. Compared with the sparring twin occluded_critic_ent (whose target has the
# whole of Eq. 7) and with occluded_selfplay_ent: `needsrl bench contest --runs OCCENT-s0
# ... OCCTRACK-s0 ...`, its targets by `needsrl evaluate RUN --team greedy_pursuit
# --episodes 500 --json`, and the pairs by scripts/selfplay_pairs.py. Not the paper's
# target reward: a measuring option, as target_zero_sum's docstring says.
name: occluded_selfplay_track
base:
  total_env_steps: 2000000
  env.scenario: occluded
  env.target_zero_sum: tracking
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
  sparring_fraction: 0.0
seeds: [0, 1, 2]
