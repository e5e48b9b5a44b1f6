# Issue 9, "the learned team above greedy_pursuit where seeing is hard": the critic at the
# actor's rate and 10 PPO epochs, as occluded_critic_epochs, which learned faster for 200k
# env-steps and then collapsed (its approximate KL per update grew to 0.4-1.0;
# BENCHMARKS.md). Here each robot's epochs stop once an epoch's mean approximate KL passes
# 0.1: just above the 0.03-0.08 per update of the stable 3-epoch runs (occluded_critic), so
# it cuts only the updates that go beyond what they do; a variant, not the default.
name: occluded_critic_kl
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  epochs: 10
  target_kl: 0.1
seeds: [0, 1, 2]
