# Issue 9, a diagnostic: can the target's PPO learn a good answer to a team that does not
# change? In three quarters of its worlds the target plays a scripted team
# (target_sparring_fraction 0.75); the team never spars (sparring_fraction 0). Read
# charts/return_target_0_scripted_team and `needsrl bench target-terms --team POLICY`
# against what the scripted targets reach against the same team (to_destination is the
# best script by Eq. 7). A 320k-env-step first look against random_walk learned nothing,
# at gamma 0.9 or 0.99 (BENCHMARKS.md, issue 9): here the longer budget and both teams.
name: target_vs_script
base:
  total_env_steps: 1000000
  sparring_fraction: 0.0
  target_sparring_fraction: 0.75
grid:
  target_sparring_policy: [random_walk, greedy_pursuit]
seeds: [0, 1]
