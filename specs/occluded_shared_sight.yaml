# Issue 9, "the learned team above greedy_pursuit where seeing is hard": the teammate's
# sighting of the target over the link. In results/occluded_critic_ent (seed 0) the learned
# team passes greedy_pursuit's success against evasive (0.93 against 0.87) but not its team
# return (25.2 against 28.5), the whole gap in relatedness (37.8 against 52.4: the UAV and
# the UGV farther apart); its UGV sees the target in 4% of the steps, and knows where the
# UAV sees it only from the teammate's map, which its network must learn to read.
# The same config with EnvConfig.share_sighting (the teammate's sighting as numbers),
# nothing else changed; decided before any run of it. Scored as the others:
# `needsrl bench contest --runs ...` and each learned target by
# `needsrl evaluate RUN --team greedy_pursuit --episodes 500 --json`.
name: occluded_shared_sight
base:
  total_env_steps: 2000000
  env.scenario: occluded
  env.share_sighting: true
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
seeds: [0, 1, 2]
