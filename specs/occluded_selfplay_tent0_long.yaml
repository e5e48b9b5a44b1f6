# Issue 9, "self-play makes both sides better", at twice the budget. At 2M env-steps the
# team-only entropy self-play config (occluded_selfplay_tent0) was level with its sparring
# twin against evasive over five seeds (25.7 against 26.5, -0.8 [-15.3, 13.7]), while the
# twin's config at 4M (occluded_ent_long) rose to 33.6 [27.9, 39.3]. The question: at the
# same larger budget, does the self-play team reach the sparring team, its co-learning
# target still improving? occluded_selfplay_tent0 at 4M env-steps, nothing else changed,
# the same seeds. Written on 2026-12-25 before any run of it. Nothing anneals with the
# budget, so each run starts from a copy of its 2M run folder (total_env_steps is a
# resumable field), as occluded_critic_long does. Compared with occluded_ent_long (five
# seeds, 4M) by `needsrl bench contest --runs ...` and scripts/selfplay_pairs.py; its
# targets by `needsrl evaluate RUN --team greedy_pursuit --episodes 500 --json`.
name: occluded_selfplay_tent0_long
base:
  total_env_steps: 4000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
  target_ent_coef: 0.0
  sparring_fraction: 0.0
seeds: [0, 1, 2, 3, 4]
