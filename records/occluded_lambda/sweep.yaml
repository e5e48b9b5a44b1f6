name: occluded_lambda
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
grid: {}
seeds:
- 0
- 1
- 2
