# Issue 9: does a shorter advantage horizon let the learning target learn? One seed against
# the scripted random_walk team (BENCHMARKS.md, issue 9, "the reward ladder"): at GAE's
# lambda 0.95 the target's return stayed flat through 1M env-steps; at 0.5 it rose from
# ~70 to ~110 within 250k. Here the default config (Fig. 4's All-Needs cell) with lambda
# 0.5 for every robot, at the seeds and budget of the default runs it is compared with
# (results/fig4/runs/needs_mode=all-s0, -s1, results/target_mean/actor_mean=tanh-s2).
# Seeds 3 and 4 were added to decide at Fig. 4's five seeds (their default runs:
# results/fig4/runs/needs_mode=all-s3, -s4).
name: gae_lambda
base:
  total_env_steps: 2000000
  gae_lambda: 0.5
seeds: [0, 1, 2, 3, 4]
