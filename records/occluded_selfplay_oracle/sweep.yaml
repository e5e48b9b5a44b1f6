name: occluded_selfplay_oracle
base:
  total_env_steps: 2000000
  env.scenario: occluded
  env.target_knows_pursuers: true
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
  sparring_fraction: 0.0
grid: {}
seeds:
- 0
- 1
- 2
