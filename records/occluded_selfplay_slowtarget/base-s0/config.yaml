env:
  arena_size: 40.0
  n_obstacles: 36
  obstacle_side:
  - 1.5
  - 4.0
  low_obstacle_height:
  - 0.5
  - 2.5
  tall_obstacle_height:
  - 4.0
  - 8.0
  tall_fraction: 0.75
  layout: null
  wall_height: 10.0
  flight_altitude: 3.0
  decision_dt: 0.1
  physics_dt: 0.02
  max_steps: 100
  comm_range: 15.0
  collision_distance: 0.5
  safety_distance: 1.0
  goal_scale: 30.0
  destination_min_distance: 15.0
  team_spawn_distance:
  - 1.0
  - 5.0
  target_spawn_distance:
  - 3.0
  - 6.0
  share_floor: 0.05
  target_needs: paper
  target_zero_sum: total
  target_knows_pursuers: false
  share_sighting: false
  target_policy: null
  scenario: occluded
  render_pixels_per_metre: 10.0
  uav:
    max_speed: 3.5
    obs_range: 10.0
    radius: 0.3
    best_distance: 2.0
    fov_deg: 120.0
    map_cell: 1.0
    need_weights:
    - 1.0
    - 0.5
    - 1.0
  ugv:
    max_speed: 2.0
    obs_range: 2.0
    radius: 0.3
    best_distance: 1.2
    fov_deg: 120.0
    map_cell: 0.25
    need_weights:
    - 1.0
    - 0.5
    - 1.0
  target:
    max_speed: 2.0
    obs_range: 2.0
    radius: 0.3
    best_distance: 1.0
    fov_deg: 120.0
    map_cell: 0.25
    need_weights:
    - 1.0
    - 0.5
    - 1.0
team_agent:
  needs_mode: all
  fixed_shares: null
  aux_predictor: false
  cnn_channels:
  - 8
  - 16
  mlp_hidden: 128
  feature_dim: 64
  predictor_hidden: 32
  decision_hidden:
  - 42
  - 100
  actor_mean: tanh
  action_log_prob: density
  init_log_std: -0.5
  huber_delta: 1.5
  detach_needs: true
target_agent:
  needs_mode: all
  fixed_shares: null
  aux_predictor: false
  cnn_channels:
  - 8
  - 16
  mlp_hidden: 128
  feature_dim: 64
  predictor_hidden: 32
  decision_hidden:
  - 42
  - 100
  actor_mean: tanh
  action_log_prob: density
  init_log_std: -0.5
  huber_delta: 1.5
  detach_needs: true
target: learn
target_checkpoint: null
sparring_fraction: 0.0
sparring_policy: evasive
target_sparring_fraction: 0.0
pool_fraction: 0.0
pool_every: 10
pool_size: 10
target_sparring_policy: intercept
seed: 0
num_envs: 32
rollout_steps: 100
seq_len: 20
total_env_steps: 2000000
max_minutes: null
actor_lr: 0.001
critic_lr: 0.001
gamma: 0.9
gae_lambda: 0.5
clip_eps: 0.2
epochs: 3
minibatches: 4
target_kl: null
ent_coef: 0.01
target_ent_coef: 0.0
target_lr_scale: 0.25
vf_coef: 0.5
needs_coef: 1.0
max_grad_norm: 0.5
norm_adv: true
torch_threads: 1
parallel_updates: true
env_workers: 0
checkpoint_every: 10
select_every: 10
select_episodes: 20
select_target: to_destination
