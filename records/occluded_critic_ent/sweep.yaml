name: occluded_critic_ent
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
grid: {}
seeds:
- 0
- 1
- 2
- 3
- 4
