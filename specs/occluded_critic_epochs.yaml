# Issue 9, "the learned team above greedy_pursuit where seeing is hard": the two probes that
# each helped on seed 0, together. occluded_critic (critic rate 1e-3, the actor's) doubled
# the team's return against evasive; occluded_epochs (10 PPO epochs, 40 optimiser steps a
# batch instead of 12) learned faster over its first 454k env-steps (BENCHMARKS.md).
# results/occluded_lambda with both changes, nothing else; a variant, not the default.
name: occluded_critic_epochs
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  epochs: 10
seeds: [0, 1, 2]
