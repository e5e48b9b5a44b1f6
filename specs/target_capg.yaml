# Issue 9: the clipped-action policy gradient in its own setting, an unbounded mean
# (target_agent.actor_mean: linear) with the executed action's log-probability
# (target_agent.action_log_prob: clipped). With a tanh-bounded mean (specs/target_clipped.yaml)
# the mean cannot pass the bound, so the tail mass's pull toward the edge never fades and the
# pre-activation still grows; past the bound, with a linear mean, it fades. Pure self-play,
# the seeds and budget of results/selfplay and results/target_clipped.
name: target_capg
base:
  total_env_steps: 2000000
  sparring_fraction: 0.0
  target_agent.actor_mean: linear
  target_agent.action_log_prob: clipped
seeds: [0, 1, 2]
