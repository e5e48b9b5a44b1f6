# Issue 9, "self-play makes both sides better (the paper's setting, plus whatever league or
# pool of learned opponents you add)", where a target can hide: the four pure self-play
# configs in occluded gave one tie and three losses against their sparring-trained twins
# (scripts/selfplay_pairs.py: -8.3 [-18.2, 1.5] in team return against evasive, BENCHMARKS.md).
# The opponent pool (fictitious self-play, training/pool.py) was measured only in the paper
# scenario, at 1M env-steps and two seeds. This is occluded_selfplay_ent with the pool at its
# one measured fraction (pool_fraction 0.25: 8 of 32 worlds the learning team against a frozen
# past target, 8 the learning target against a frozen past team; pool_every and pool_size at
# their defaults), still no scripted opponent in any world. Same seeds and budget; written on
# 2026-12-25 before any run of it, and compared with the sparring twin occluded_critic_ent
# (`needsrl bench contest --runs OCCENT-s0 ... LEAGUE-s0 ...`, scripts/selfplay_pairs.py)
# and its targets by `needsrl evaluate RUN --team greedy_pursuit --episodes 500 --json`.
name: occluded_league_ent
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
  sparring_fraction: 0.0
  pool_fraction: 0.25
seeds: [0, 1, 2]
