algo: ppo
description: PPO, from scratch (u = u_limit a) or residual (u = u_base + scale a)
run_config: configs/tasks/QuantizedElectromechRL-Robust-v0.yaml
n_timesteps: 60000
n_envs: 64
env_overrides:
  t_final: 25.0
  reward:
    tracking_weight: 100.0
    error_clip: 0.1
    effort_weight: 0.01
    effort_scale: 14953.296631697473
    band: 0.005
    band_bonus: 0.1
    divergence_penalty: remaining
eval_env_overrides:
  reward:
    tracking_weight: 1.0
    error_clip: 1.0
    effort_weight: 0.01
    effort_scale: 14953.296631697473
    band: 0.05
    band_bonus: 0.1
    divergence_penalty: remaining
obs_exclude:
- t_over_T
normalize:
  norm_obs: true
  norm_reward: false
  clip_obs: 10.0
  clip_reward: 10.0
eval:
  freq: 40000
  n_episodes: 5
  plateau_fraction: 0.2
checkpoint_freq: 100000
checkpoint_keep: 2
torch_threads: 1
scratch:
  u_limit: 10000.0
residual:
  scale: 8000.0
  clip_base: true
  include_base_action_in_obs: false
  zero_init: true
  log_std_init: -1.6
  warmup_steps: 4096
  hyperparams: {}
init_from: null
config_path: configs/train/ppo.yaml
controller: configs/controller/mpc.yaml
residual_agent: true
seed: 1
timesteps: 2000000
hyperparams_resolved:
  policy: MlpPolicy
  n_steps: 64
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
      pi:
      - 64
      - 64
      vf:
      - 64
      - 64
    activation_fn: tanh
    log_std_init: -1.6
env_resolved:
  plant: dawson1994
  quantizer:
    kind: hysteresis
    rho: 0.96
    u_min: 0.99
    direction: signed
    memory: table
  reference:
    kind: switched
    kinds:
    - sine
    - multisine
    - step
    amplitude:
    - 0.2
    - 1.0
    omega:
    - 0.2
    - 2.0
    n_components: 3
    t_step:
    - 2.0
    - 30.0
    width:
    - 0.5
    - 2.0
  dt: 0.01
  t_final: 25.0
  predefined_time: 20.0
  substeps: null
  integrator: etdrk4
  u_max: null
  v0_max: 24.0
  x0: null
  x0_range:
  - 1.0
  - 1.0
  - 1.0
  divergence_bound:
  - 12.566370614359172
  - 53.33333333333333
  - 299.0659326339495
  reward:
    tracking_weight: 100.0
    error_clip: 0.1
    effort_weight: 0.01
    effort_scale: 14953.296631697473
    band: 0.005
    band_bonus: 0.1
    divergence_penalty: remaining
  normalize_obs: false
  obs_scale_x:
  - 3.141592653589793
  - 26.666666666666664
  - 74.76648315848738
  param_randomization: 0.3
  load_disturbance:
    bias: 0.0
    amplitude: 5.0
    omega: 2.0
    random_phase: true
  measurement_noise:
  - 0.001
  - 0.01
  - 0.15
  action_units: supply_fraction
  constraint_mode: terminate
  constraints:
    current_limit: 4.8
    voltage_limit: 24.0
    speed_limit: 26.666666666666664
    soft_margin: 0.1
    penalty: 0.1
    termination_penalty: remaining
  dead_time_steps: 0
  render_mode: null
  plant_resolved:
    kind: electromechanical
    preset: dawson1994
    M: 0.06419989007407408
    N: 2.2816033333333334
    B: 0.018055555555555557
    N_over_M: 35.53905358250319
    B_over_M: 0.281239664658662
    KB_over_ML: 560.7486236886552
    c_R: 200.0
    G: 9.8
    J: 0.001625
    m: 0.506
    B0: 0.01625
    R: 5.0
    L: 0.025
    R0: 0.023
    M0: 0.434
    L0: 0.305
    K_B: 0.9
    Kt: 0.9
    n_form: consistent
    x3_resistance: consistent
  u_max_resolved: 14953.296631697473
  substeps_resolved: 2
run_config_resolved:
  env: {}
  env_id: predef_env/QuantizedElectromechRL-Robust-v0
  x0: null
  band: 0.05
  seed: 0
obs_dim: 10
features:
- x1
- x2
- x3
- yr0
- yr1
- yr2
- yr3
- e
- q
feature_indices:
- 0
- 1
- 2
- 3
- 4
- 5
- 6
- 7
- 9
eval_seeds:
- 100000
- 100001
- 100002
- 100003
- 100004
eval_episodes: 5
versions:
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
controller_resolved:
  kind: mpc
  plant: env
  horizon: 12
  weights:
  - 1.0e4
  - 1.0
  - 0.0001
  input_weight: 10.0
  terminal_cost: true
  soft_penalty:
  - 1.0e6
  - 1.0e6
  current_limit: auto
  current_margin: 0.85
  speed_limit: auto
  speed_margin: 0.9
  voltage_margin: 0.9
  quantizer_error_feedback: 1.0
  u_limit: 1.0e6
  solver: daqp
  qp_max_iter: 1000
  screen_unconstrained: true
  dt: 0.01
residual_resolved:
  scale: 8000.0
  include_base_action_in_obs: false
  base_obs_scale: 14953.296631697473
  clip_base: true
backend: sb3
