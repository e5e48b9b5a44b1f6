# Issue 9, "the learned team above greedy_pursuit where seeing is hard": the critic at the
# actor's rate and 10 PPO epochs, as occluded_critic_epochs, which learned faster for 200k
# env-steps and then collapsed (its approximate KL per update grew to 0.4-1.0;
# BENCHMARKS.md). Here each robot's epochs stop once an epoch's mean approximate KL passes
# 0.2: 1-10% of the stable 3-epoch runs' updates (occluded_critic) pass it, per robot, and
# 97-100% of the collapsing run's team robots' updates; a variant, not the default.
name: occluded_critic_kl
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  epochs: 10
  target_kl: 0.2
seeds: [0, 1, 2]
