# Issue 9, "the learned team above greedy_pursuit where seeing is hard", at twice the
# budget: results/occluded_lambda (the default config at GAE lambda 0.5, trained in
# occluded) stopped at 2M env-steps with its team's training return still rising (seed 0:
# -6.8, 1.2, 9.2, 14.8 over successive 400k) and its team at 0.86 / 13.1 against
# greedy_pursuit's 0.87 / 28.5 (BENCHMARKS.md). The same config and seeds at 4M env-steps,
# nothing else changed: `needsrl bench contest --runs ...` and each learned target by
# `needsrl evaluate RUN --team greedy_pursuit --episodes 500 --json`.
name: occluded_long
base:
  total_env_steps: 4000000
  env.scenario: occluded
  gae_lambda: 0.5
seeds: [0, 1, 2]
