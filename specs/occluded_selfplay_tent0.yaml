# Issue 9, "self-play makes both sides better", where a target can hide: the entropy
# bonus for the team only. In occluded_selfplay_ent (ent_coef 0.01 for every learner) the
# team stayed below its sparring twin (20.7 against 29.2 against evasive, three seeds) and
# one target of three let greedy_pursuit above its rate against evasive; without the bonus
# (occluded_selfplay_critic) every target held greedy_pursuit below it (0.79 [0.73, 0.85]).
# The question: does a team with the bonus, trained against a target without it, reach the
# sparring-trained team's return? occluded_selfplay_ent with target_ent_coef 0 (the
# learning target's own entropy bonus, TrainConfig.target_ent_coef), nothing else changed,
# the same seeds and budget. Written on 2026-12-25 before any run of it. Compared with the
# best sparring-trained team at 2M, occluded_critic_ent: `needsrl bench contest --runs
# OCCENT-s0 ... OCCTENT0-s0 ...`, its targets by `needsrl evaluate RUN --team
# greedy_pursuit --episodes 500 --json` (greedy_pursuit's success below its 0.888 against
# evasive), and the pairs by scripts/selfplay_pairs.py.
# Seeds 3 and 4 added on 2026-12-25 after the three seeds' reading (30.0 against the twin's
# 29.2, +0.8 [-25.4, 27.0], one seed each way), to narrow the interval; occluded_critic_ent
# gets the same two seeds so that the pairs stay seed for seed. BENCHMARKS.md reports the
# three seeds and the five apart.
name: occluded_selfplay_tent0
base:
  total_env_steps: 2000000
  env.scenario: occluded
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
  target_ent_coef: 0.0
  sparring_fraction: 0.0
seeds: [0, 1, 2, 3, 4]
