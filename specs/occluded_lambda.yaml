# Issue 9, "the learned team above greedy_pursuit where seeing is hard", at GAE lambda 0.5:
# in the paper scenario lambda 0.5 gave the team a higher return against evasive on every
# seed and layout family (BENCHMARKS.md, issue 9). results/occluded at lambda 0.5, the
# same seeds and budget: `needsrl bench contest --runs ...` (each run in its own scenario).
name: occluded_lambda
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
seeds: [0, 1, 2]
