# Issue 9, "the learned team above greedy_pursuit where seeing is hard": more optimiser
# steps per batch. needsrl's default PPO takes 3 epochs of 4 minibatches (12 steps) per
# 3,200 env-steps; BenchMARL's on-policy recipe takes 675 per 6,000, and its IPPO beat
# needsrl's team per env-step in the baselines comparison (BENCHMARKS.md, issue 11, one
# seed). results/occluded_lambda at 10 epochs (40 steps a batch), nothing else changed; a
# variant, not the default.
name: occluded_epochs
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  epochs: 10
seeds: [0, 1, 2]
