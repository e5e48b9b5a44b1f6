# Issue 9, "self-play makes both sides better", where a target can hide: pure self-play
# (no scripted opponent in any world) in the occluded scenario at GAE lambda 0.5, the
# seeds and budget of results/occluded_lambda, the same config with the team's sparring
# worlds, which it is compared with: `needsrl bench contest --runs OCCLAM-s0 ...
# OCCSP-s0 ...`, and its targets by `needsrl evaluate RUN --team greedy_pursuit
# --episodes 500 --json` (the occluded half of the target bar: greedy_pursuit's success
# below its 0.888 against evasive).
name: occluded_selfplay
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  sparring_fraction: 0.0
seeds: [0, 1, 2]
