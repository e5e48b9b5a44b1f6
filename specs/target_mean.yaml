# Issue 9: the default config's learned targets collapse to one constant, full-speed action
# (their tanh-bounded mean saturated in a corner of the action box, where it passes no
# gradient; BENCHMARKS.md). The same config with the target's mean unbounded (the env clips
# its actions), against the default, 3 seeds each at 2M env-steps
# (first read at 1M). Score with
# `needsrl bench contest --runs ...` and `needsrl bench target-terms --runs ...`.
name: target_mean
base:
  total_env_steps: 2000000
grid:
  target_agent.actor_mean: [tanh, linear]
seeds: [0, 1, 2]
