name: occluded_selfplay_slowtarget
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
  target_ent_coef: 0.0
  target_lr_scale: 0.25
  sparring_fraction: 0.0
grid: {}
seeds:
- 0
- 1
- 2
