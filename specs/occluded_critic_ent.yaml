# Issue 9, "the learned team above greedy_pursuit where seeing is hard": an entropy bonus.
# In results/occluded_critic (critic rate 1e-3, GAE lambda 0.5, occluded) every robot's
# policy entropy falls all run long with no bonus (ent_coef 0, the paper's PPO): the UGV's
# from 1.4 to -1.7 by 2M env-steps over three seeds, and to -2.3 by 3.6M in
# occluded_critic_long, whose training return peaked at 2.4-2.8M (BENCHMARKS.md).
# The same config with ent_coef 0.01, a value set before any run and not searched (the
# entropy coefficient of the original PPO's Atari setting and of CleanRL's Atari PPO;
# their continuous-control defaults have none), nothing else changed. It applies to every robot, the target too. Scored
# as the others: `needsrl bench contest --runs ...` and each learned target by
# `needsrl evaluate RUN --team greedy_pursuit --episodes 500 --json`.
# Seeds 3 and 4 added on 2026-12-25 as the sparring twin of occluded_selfplay_tent0's seeds
# 3 and 4 (self-play against sparring, seed for seed); the first three seeds are unchanged.
name: occluded_critic_ent
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
seeds: [0, 1, 2, 3, 4]
