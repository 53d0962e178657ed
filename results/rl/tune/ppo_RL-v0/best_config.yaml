# Tuned by predef tune (study ppo_rl_v0_i12, trial 13 of 20, value 188.316)
# params: {"batch_size": 256, "n_steps": 16, "gamma": 0.999, "learning_rate": 0.00017730129679256832, "ent_coef": 0.0052364374319377365, "clip_range": 0.1, "n_epochs": 3, "gae_lambda": 0.99, "max_grad_norm": 2.0, "vf_coef": 0.1528590968160714, "net_arch": "small", "activation_fn": "tanh", "log_std_init": -0.10222686948793458, "u_limit": 10000.0}
algo: ppo
description: 'PPO, from scratch (u = u_limit a) or residual (u = u_base + scale a);
  tuned: study ''ppo_rl_v0_i12'' trial 13, mean eval return 188.316'
run_config: configs/tasks/QuantizedElectromechRL-v0.yaml
n_timesteps: 60000
n_envs: 64
env_overrides:
  t_final: 25.0
eval_env_overrides: {}
obs_exclude:
- t_over_T
normalize:
  norm_obs: true
  norm_reward: false
  clip_obs: 10.0
  clip_reward: 10.0
eval:
  freq: 20000
  n_episodes: 5
checkpoint_freq: 50000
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
hyperparams:
  policy: MlpPolicy
  n_steps: 16
  batch_size: 256
  n_epochs: 3
  learning_rate: 0.00017730129679256832
  gamma: 0.999
  gae_lambda: 0.99
  clip_range: 0.1
  ent_coef: 0.0052364374319377365
  vf_coef: 0.1528590968160714
  max_grad_norm: 2.0
  policy_kwargs:
    net_arch:
      pi:
      - 64
      - 64
      vf:
      - 64
      - 64
    activation_fn: tanh
    log_std_init: -0.10222686948793458
