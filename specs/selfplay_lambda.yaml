# Issue 9, "self-play makes both sides better", at GAE lambda 0.5: the one change that let
# the learning target learn against a scripted team (BENCHMARKS.md, issue 9, "the reward
# ladder"). Pure self-play (no scripted opponent in any world) at the seeds and budget of
# results/gae_lambda, the same config with the team's sparring worlds, which it is
# compared with: `needsrl bench contest --runs LAMBDA-s0 ... SELFPLAY_LAMBDA-s0 ...`.
name: selfplay_lambda
base:
  total_env_steps: 2000000
  sparring_fraction: 0.0
  gae_lambda: 0.5
seeds: [0, 1, 2]
