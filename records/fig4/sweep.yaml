name: fig4
base:
  total_env_steps: 2000000
  env.scenario: paper
grid:
  team_agent.needs_mode:
  - all
  - own
  - others
  - none
seeds:
- 0
- 1
- 2
- 3
- 4
