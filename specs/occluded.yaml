# Issue 9, where seeing is hard: the default config trained in the occluded scenario, three
# seeds. Its target is the default run's learned target of the bar "lowers greedy_pursuit's
# success below what evasive allows" (`needsrl evaluate RUN --team greedy_pursuit --env
# scenario=occluded`), and its team is the learned team that should beat greedy_pursuit
# against evasive there (`needsrl bench contest --runs ...`). runs/i9/occluded-* were the
# old default (target sparring against intercept) and reached 0.77 success at 2M.
name: occluded
base:
  total_env_steps: 2000000
  env.scenario: occluded
seeds: [0, 1, 2]
