# Issue 9, "the learned team above greedy_pursuit where seeing is hard", at twice the
# budget for the entropy-bonus config: results/occluded_critic_ent (critic rate 1e-3, GAE
# lambda 0.5, ent_coef 0.01, trained in occluded) ended at 2M env-steps level with
# greedy_pursuit against evasive (three seeds: 0.90 success and 29.2 team return on the mean,
# against 0.87 / 28.5, neither margin beyond noise), its team's training return in its
# sparring worlds still rising over the last 800k on every seed (9.2 -> 15.3, 14.4 -> 15.5,
# 7.4 -> 12.7 by 400k windows; the shared-sighting runs had levelled off by 1.6M:
# BENCHMARKS.md). The same config and seeds at 4M env-steps, nothing else changed. Written on
# 2026-12-23 before any run of it. Nothing anneals with the budget, so a 2M run resumed to
# 4M is the 4M run: scripts/queue.sh starts each run from a copy of its occluded_critic_ent
# run folder when one is there (total_env_steps is a resumable field), else from scratch.
# Scored as the others: `needsrl bench contest --runs ...` and each learned target by
# `needsrl evaluate RUN --team greedy_pursuit --episodes 500 --json`.
# Seeds 3 and 4 added on 2026-12-25 after the three seeds' reading (above greedy_pursuit on
# the mean in success and return, beyond noise in neither), to narrow the intervals; they
# train from scratch to 4M (there are no occluded_critic_ent runs of those seeds to grow
# from), which is the same run. BENCHMARKS.md reports the three seeds and the five apart.
name: occluded_ent_long
base:
  total_env_steps: 4000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
seeds: [0, 1, 2, 3, 4]
