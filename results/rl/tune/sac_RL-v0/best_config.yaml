# Tuned by predef tune (study sac_rl_v0_i12, trial 0 of 12, value 178.55)
# params: {"train_freq": 2, "gradient_steps_per_step": 2, "gamma": 0.99, "learning_rate": 0.0003860866271460546, "batch_size": 128, "buffer_size": 100000, "tau": 0.005, "net_arch": "medium", "u_limit": 10000.0}
algo: sac
description: 'SAC, from scratch (u = u_limit a) or residual (u = u_base + scale a);
  tuned: study ''sac_rl_v0_i12'' trial 0, mean eval return 178.55'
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
  hyperparams:
    gamma: 0.99
    learning_rate: 0.0003860866271460546
    batch_size: 128
    buffer_size: 100000
    tau: 0.005
    train_freq: 2
    gradient_steps: 4
    policy_kwargs:
      net_arch:
      - 256
      - 256
residual:
  scale: 8000.0
  clip_base: true
  include_base_action_in_obs: false
  zero_init: true
  log_std_init: -3.0
  warmup_steps: 2000
  hyperparams:
    learning_starts: 100
    ent_coef: auto_0.01
    target_entropy: -3.0
hyperparams:
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto
  policy_kwargs:
    net_arch:
    - 64
    - 64
