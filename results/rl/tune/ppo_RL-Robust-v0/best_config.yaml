# Tuned by predef tune (study ppo_rl_robust_v0_i12, trial 10 of 20, value 186.943)
# params: {"batch_size": 512, "n_steps": 16, "gamma": 0.95, "learning_rate": 0.002640090780705323, "ent_coef": 3.854499994717601e-06, "clip_range": 0.2, "n_epochs": 5, "gae_lambda": 0.95, "max_grad_norm": 0.3, "vf_coef": 0.46848573522523085, "net_arch": "small", "activation_fn": "tanh", "log_std_init": -1.444243943471648, "u_limit": 10000.0}
algo: ppo
description: 'PPO, from scratch (u = u_limit a) or residual (u = u_base + scale a);
  tuned: study ''ppo_rl_robust_v0_i12'' trial 10, mean eval return 186.943'
run_config: configs/tasks/QuantizedElectromechRL-Robust-v0.yaml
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
  batch_size: 512
  n_epochs: 5
  learning_rate: 0.002640090780705323
  gamma: 0.95
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 3.854499994717601e-06
  vf_coef: 0.46848573522523085
  max_grad_norm: 0.3
  policy_kwargs:
    net_arch:
      pi:
      - 64
      - 64
      vf:
      - 64
      - 64
    activation_fn: tanh
    log_std_init: -1.444243943471648
