# Issue 9, "the learned team above greedy_pursuit where seeing is hard": the UAV's map at
# 0.5 m cells instead of 1 m. A learned UAV knows where the target is only as the target's
# cell in its top-down map; greedy_pursuit reads the exact position. Measured on scripted
# teams (`python scripts/pursuit_stop_distance.py STOP ... --uav-cell C ...`, 100 evaluation
# episodes against evasive, 2026-12-24): heading for the target's cell of a 1 m map, no stop
# distance of the UAV passes greedy_pursuit (0.87 / 28.5) in both success and return (the
# nearest: 1.7 m, 0.91 / 28.2); of a 0.5 m map, stopping at 1.5 m does (0.96 / 30.4), as
# with the exact position (0.94 / 30.1). So the 1 m map may hide what passing the bar needs.
# occluded_critic_ent's config (the best learned team so far) with env.uav.map_cell 0.5
# (41 x 41 cells over the same 10 m, shared to the UGV as its comm_map too), nothing else
# changed; written before any run. Scored as the others: `needsrl bench contest --runs
# ...` and each learned target by `needsrl evaluate RUN --team greedy_pursuit --episodes 500
# --json`.
name: occluded_fine_map
base:
  total_env_steps: 2000000
  env.scenario: occluded
  env.uav.map_cell: 0.5
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
seeds: [0, 1, 2]
