# Tuned by predef tune (study td3_res_tuned_rl_v0_i12, trial 8 of 14, value 108.468)
# params: {"train_freq": 1, "gradient_steps_per_step": 2, "gamma": 0.99, "learning_rate": 0.0049364646445342174, "batch_size": 256, "buffer_size": 100000, "tau": 0.02, "net_arch": "small", "noise_std": 0.19564466869107128, "residual_scale": 15000.0}
algo: td3
description: 'TD3, from scratch (u = u_limit a) or residual (u = u_base + scale a);
  tuned: study ''td3_res_tuned_rl_v0_i12'' trial 8, mean eval return 108.468'
run_config: configs/tasks/QuantizedElectromechRL-v0.yaml
n_timesteps: 15000
n_envs: 8
env_overrides:
  t_final: 25.0
eval_env_overrides: {}
obs_exclude:
- t_over_T
normalize:
  norm_obs: true
  norm_reward: false
  clip_obs: 10.0
eval:
  freq: 5000
  n_episodes: 5
checkpoint_freq: 10000
checkpoint_keep: 2
torch_threads: 1
scratch:
  u_limit: 10000.0
residual:
  scale: 15000.0
  clip_base: true
  include_base_action_in_obs: false
  zero_init: true
  noise_std: 0.19564466869107128
  warmup_steps: 2000
  hyperparams:
    learning_starts: 100
    target_policy_noise: 0.05
    target_noise_clip: 0.1
    gamma: 0.99
    learning_rate: 0.0049364646445342174
    batch_size: 256
    buffer_size: 100000
    tau: 0.02
    train_freq: 1
    gradient_steps: 2
    policy_kwargs:
      net_arch:
      - 64
      - 64
hyperparams:
  policy: MlpPolicy
  learning_rate: 0.001
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 2
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  noise_type: normal
  noise_std: 0.1
  policy_kwargs:
    net_arch:
    - 64
    - 64
controller: configs/controller/tuned.yaml
