name: occluded_selfplay_tent0_long
base:
  total_env_steps: 4000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
  target_ent_coef: 0.0
  sparring_fraction: 0.0
grid: {}
seeds:
- 0
- 1
- 2
- 3
- 4
