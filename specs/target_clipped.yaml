# Issue 9: does scoring the target's actions as the env executes them (the clipped-action
# log-probability, AgentConfig.action_log_prob: clipped) stop its mean from drifting out of
# the action box? Pure self-play (the paper's setting), as results/selfplay, whose targets'
# means all reach the box's edge between 0.7M and 1.5M env-steps; same seeds and budget.
# Compare `needsrl bench target-terms` and `needsrl bench contest` on both sweeps' runs.
name: target_clipped
base:
  total_env_steps: 2000000
  sparring_fraction: 0.0
  target_agent.action_log_prob: clipped
seeds: [0, 1, 2]
