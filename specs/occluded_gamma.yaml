# Issue 9, "the learned team above greedy_pursuit where seeing is hard": a longer discount
# horizon. results/occluded_lambda's teams lose their return to greedy_pursuit in Eq. 2's
# relatedness (the UGV falls behind the UAV), and at the paper's gamma of 0.9 a step that
# brings the UGV 0.2 m closer from 5 m is worth about 0.04 in discounted return, far below
# the noise: the gain of closing in lies beyond the horizon. The returns reported are
# undiscounted sums over 100 steps. results/occluded_lambda at gamma 0.97 (a horizon of
# about 33 steps), nothing else changed; a variant of the paper's setting, not the default.
name: occluded_gamma
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  gamma: 0.97
seeds: [0, 1, 2]
