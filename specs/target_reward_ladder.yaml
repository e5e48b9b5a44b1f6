# Issue 9, a diagnostic: which term of Eq. 7 keeps the target's PPO from learning? The
# target plays the scripted random_walk team in three quarters of its worlds
# (target_sparring_fraction 0.75), without Eq. 7's zero-sum term (target_zero_sum: none),
# and its own needs enter one at a time: Eq. 5 alone (the other weights ~0; the config
# requires them positive), then Eq. 1, then Eq. 4. The top rung, the whole of Eq. 7, is
# specs/target_vs_script.yaml's random_walk cell (1M env-steps). Read it with
# `needsrl bench target-terms --team random_walk --reward paper --runs
# results/target_reward_ladder/*-s*` (--reward paper: every rung scored by the whole Eq. 7).
name: target_reward_ladder
base:
  total_env_steps: 480000
  sparring_fraction: 0.0
  target_sparring_fraction: 0.75
  target_sparring_policy: random_walk
  env.target_zero_sum: none
grid:
  env.target.need_weights: [[0.001, 0.001, 1.0], [1.0, 0.001, 1.0], [1.0, 0.5, 1.0]]
seeds: [0, 1]
