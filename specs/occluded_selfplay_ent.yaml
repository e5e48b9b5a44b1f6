# Issue 9, "self-play makes both sides better", where a target can hide, with the entropy
# bonus: the three self-play configs tried in occluded so far (occluded_selfplay,
# occluded_selfplay_shared, occluded_selfplay_critic) gave one tie and two losses against
# their sparring-trained twins (BENCHMARKS.md). The entropy bonus made the best
# sparring-trained team at 2M (results/occluded_critic_ent: 0.90 / 29.2 against evasive,
# three seeds).
# This is occluded_critic_ent without the team's sparring worlds (no scripted opponent in
# any world), the same seeds and budget, written on 2026-12-25 before any run of it and
# compared with it: `needsrl bench contest --runs OCCENT-s0 ... OCCSPENT-s0 ...`, and its
# targets by `needsrl evaluate RUN --team greedy_pursuit --episodes 500 --json`
# (greedy_pursuit's success below its 0.888 against evasive).
name: occluded_selfplay_ent
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
  sparring_fraction: 0.0
seeds: [0, 1, 2]
