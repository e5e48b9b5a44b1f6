# Issue 9, "self-play makes both sides better": a target that learns more slowly than the
# team. Over 24 self-play seeds in occluded, a team's return against evasive rises with how
# easy its own target is for greedy_pursuit (Spearman +0.51 pooled, +0.34 within configs,
# scripts/target_hardness.py; BENCHMARKS.md, "A harder self-play target goes with a weaker
# team"), which may mean a hard co-learning target slows the team at 2M env-steps. The
# question: with the target's learning rates at a quarter of the team's
# (TrainConfig.target_lr_scale 0.25, the one value tried), does the self-play team reach
# its sparring twin's return against evasive, and does its target still hold
# greedy_pursuit below evasive's rate? occluded_selfplay_tent0 with that one change, the
# same seeds and budget. Written on 2026-12-25 before any run of it. Compared with the
# sparring twin occluded_critic_ent and with occluded_selfplay_tent0, seed for seed, by
# `needsrl bench contest --runs ...` and scripts/selfplay_pairs.py; its targets by
# `needsrl evaluate RUN --team greedy_pursuit --episodes 500 --json`.
name: occluded_selfplay_slowtarget
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
  target_ent_coef: 0.0
  target_lr_scale: 0.25
  sparring_fraction: 0.0
seeds: [0, 1, 2]
