# Issue 9, "self-play makes both sides better", for the config with the teammate's sighting
# shared: specs/occluded_shared_sight.yaml (the faster critic, an entropy bonus and
# EnvConfig.share_sighting) without the team's sparring worlds, so no world has a scripted
# opponent (the paper's setting); the same seeds and budget. Written on 2026-12-23 before
# any run of it, while its sparring-trained twin trained. Compared with that twin:
# `needsrl bench contest --runs SHARED-s0 ... SELFPLAY-s0 ...` (the team's return against
# evasive, Welch's interval of the difference), and its targets by `needsrl evaluate RUN
# --team greedy_pursuit --episodes 500 --json` (greedy_pursuit's success below its 0.888
# against evasive).
name: occluded_selfplay_shared
base:
  total_env_steps: 2000000
  env.scenario: occluded
  env.share_sighting: true
  gae_lambda: 0.5
  critic_lr: 0.001
  ent_coef: 0.01
  sparring_fraction: 0.0
seeds: [0, 1, 2]
