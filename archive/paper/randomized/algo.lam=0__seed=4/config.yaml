path: path2
seed: 4
run:
  name: algo.lam=0__seed=4
  out_dir: /work/wt_run/runs/paper/randomized
  episodes: 200
  env_steps: 0
  eval_every: 25
  eval_episodes: 5
  checkpoint_every: 10
  torch_threads: 1
algo:
  hidden: 64
  n_hidden_layers: 2
  lr: 0.0003
  gamma: 0.99
  tau: 0.005
  alpha: 1.0
  auto_alpha: false
  target_entropy: null
  batch_size: 512
  buffer_size: 2000000
  warmup_steps: 1000
  update_every: 1
  gradient_steps: 1
  reward_scale: 30.0
  device: auto
  cpu_matmul: fp32
  caps_temporal: 0.0
  caps_spatial: 0.0
  caps_sigma: 0.0
  name: lsac
  lam: 0.0
robot:
  drive: skid_steer
  urdf: pioneer3at.urdf
  wheel_radius: 0.111
  track_width: 0.4
  wheel_base: 0.27
  skid_factor: 1.47
  icr_expansion: 1.44
  max_wheel_torque: 10.0
  payload_kg: 2.0
  urdf_payload_kg: 2.0
  rated_payload_kg: 12.0
  max_wheel_speed: 9.0
  wheel_friction: 0.9
  lateral_friction_scale: 0.1
  trans_accel: 0.3
  trans_decel: 0.3
  rot_accel_deg: 100.0
  rot_decel_deg: 100.0
  camera:
    width: 80
    height: 60
    fov_deg: 38.2
    mount_x: 0.25
    mount_z: 0.3
    pitch_deg: 56.0
    near: 0.02
    far: 5.0
    pitch_error_deg: 0.0
    brightness: 1.0
sim:
  control_period: 0.1
  physics_substeps: 24
  latency_s: 0.12
  solver_iterations: 10
  gravity: 9.81
  line_width: 0.025
  line_gray: 0
  background_gray: 255
  texture_m_per_px: 0.0025
  texture_margin: 0.2
  renderer: warp
  randomize:
    latency_s:
    - 0.03
    - 0.3
    payload_kg:
    - 0.0
    - 12.0
    floor_friction:
    - 0.4
    - 0.9
    image_noise_std:
    - 1.0
    - 8.0
    brightness:
    - 0.6
    - 1.6
    pitch_error_deg: null
env:
  max_steps: 0
  line_lost_frames: 5
  max_lateral: 0.3
  success_radius: 0.3
  start_lateral: 0.03
  start_yaw_deg: 5.0
  image_noise_std: 4.0
  v_noise_std: 0.005
  w_noise_std: 0.01
  obs_prev_reward: false
  obs_commands: 2
perception:
  method: otsu
  threshold: 128
  min_contrast: 40
  min_run_px: 2
  min_seed_px: 2
  max_seed_px: 24
  search_px: 6
  max_gap_rows: 16
  direction_rows: 12
  edge_tol_px: 1.0
  max_junction_rows: 30
  stop_at_border: true
  min_rows: 3
  min_span_m: 0.05
  curvature_group: 0.16666666666666666
control:
  eta: 0.5
  a: 0.25
  b: 0.35
  omega_max: 1.5
  curvature_scale: 5.0
  kmp:
  - 0.0
  - 6.3
  kmi:
  - 0.0
  - 1.5
  kmd:
  - 0.0
  - 8.1
  kcp:
  - 0.0
  - 4.1
  kci:
  - 0.0
  - 3.0
  kcd:
  - 0.0
  - 7.6
  centre: null
  residual_range: 0.25
reward:
  beta:
  - 0.7
  - 0.2
  - 0.1
  zeta:
  - 0.5
  - 0.3
  - 0.2
  p: 10.0
