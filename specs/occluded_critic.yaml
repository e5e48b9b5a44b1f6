# Issue 9, "the learned team above greedy_pursuit where seeing is hard": a faster critic.
# At GAE lambda 0.5 (results/occluded_lambda) the advantages lean on the critic's values
# (half of each step's weight goes to V), and the paper's critic rate of 1e-4 is a tenth of
# the actor's: if the values lag, so do the advantages. results/occluded_lambda at a critic
# rate of 1e-3, the actor's, nothing else changed; a variant, not the default.
name: occluded_critic
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
seeds: [0, 1, 2]
