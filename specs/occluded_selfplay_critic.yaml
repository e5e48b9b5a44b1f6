# Issue 9, "self-play makes both sides better", where a target can hide, with the faster
# critic: results/occluded_selfplay (pure self-play at GAE lambda 0.5) tied its
# sparring-trained twin (13.0 against 13.1); a critic rate of 1e-3 raised the
# sparring-trained team's mean return on every layout family (results/occluded_critic,
# 19.6; every Welch interval of the difference includes zero).
# This is occluded_critic without the team's sparring worlds (no scripted opponent in any
# world), the same seeds and budget, compared with it: `needsrl bench contest --runs
# OCCCRIT-s0 ... OCCSPC-s0 ...`, and its targets by `needsrl evaluate RUN --team
# greedy_pursuit --episodes 500 --json` (greedy_pursuit's success below its 0.888 against
# evasive).
name: occluded_selfplay_critic
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  sparring_fraction: 0.0
seeds: [0, 1, 2]
