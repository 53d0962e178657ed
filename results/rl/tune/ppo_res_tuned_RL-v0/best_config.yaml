# Tuned by predef tune (study ppo_res_tuned_rl_v0_i12, trial 32 of 50, value 162.377)
# params: {"batch_size": 256, "n_steps": 16, "gamma": 0.98, "learning_rate": 0.0009819266266509234, "ent_coef": 8.964151915460966e-05, "clip_range": 0.2, "n_epochs": 10, "gae_lambda": 0.95, "max_grad_norm": 1.0, "vf_coef": 0.08243891626132194, "net_arch": "small", "activation_fn": "tanh", "log_std_init": -0.2975137188519266, "residual_scale": 8000.0}
algo: ppo
description: 'PPO, from scratch (u = u_limit a) or residual (u = u_base + scale a);
  tuned: study ''ppo_res_tuned_rl_v0_i12'' trial 32, mean eval return 162.377'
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
  log_std_init: -0.2975137188519266
  warmup_steps: 4096
  hyperparams: {}
hyperparams:
  policy: MlpPolicy
  n_steps: 16
  batch_size: 256
  n_epochs: 10
  learning_rate: 0.0009819266266509234
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 8.964151915460966e-05
  vf_coef: 0.08243891626132194
  max_grad_norm: 1.0
  policy_kwargs:
    net_arch:
      pi:
      - 64
      - 64
      vf:
      - 64
      - 64
    activation_fn: tanh
    log_std_init: -1.0
controller: configs/controller/tuned.yaml
