# Issue 9, "the learned team above greedy_pursuit where seeing is hard", at twice the
# budget: results/occluded_critic (critic rate 1e-3, GAE lambda 0.5, trained in occluded)
# ended at 2M env-steps tied with greedy_pursuit's success against evasive and below its
# return (0.87 / 19.6 against 0.87 / 28.5, three seeds), its team's training return and its
# UGV's return still rising over the last 1M on seeds 0 and 1 (BENCHMARKS.md). The same config and seeds at
# 4M env-steps, nothing else changed. Nothing anneals with the budget, so a 2M run resumed
# to 4M is the 4M run: scripts/queue.sh starts each run from a copy of its occluded_critic
# run folder when one is there (total_env_steps is a resumable field), else from scratch.
# Scored as the others: `needsrl bench contest --runs ...` and each learned target by
# `needsrl evaluate RUN --team greedy_pursuit --episodes 500 --json`.
name: occluded_critic_long
base:
  total_env_steps: 4000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
seeds: [0, 1, 2]
