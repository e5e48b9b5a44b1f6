name: baselines
base:
  total_env_steps: 300000
  sparring_fraction: 0.0
grid: {}
seeds:
- 0
- 1
- 2
