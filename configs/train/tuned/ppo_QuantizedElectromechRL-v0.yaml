# NOT FOR USE (issue 12, first session): the 6-trial study's two best trials (0 and 5, return
# -197/-201, gamma 0.95) end every evaluation episode within ~1 s at the current limit: the
# undiscounted 40 s return of an episode ended early (-90 tracking, -110 termination penalty) beats
# any mediocre full-length episode, so the tune objective rewarded ending early (the RL ids now charge
# the remaining horizon instead, termination_penalty "remaining"; this study ran before). The verdict grid uses
# configs/train/ppo.yaml; see docs/RL_RESULTS.md "Issue 12".
# Tuned by predef tune (study ppo_rl_v0, trial 0 of 6, value -197.379)
# params: {"batch_size": 128, "n_steps": 2048, "gamma": 0.95, "learning_rate": 0.0019625245852390133, "ent_coef": 2.668187524237041e-08, "clip_range": 0.3, "n_epochs": 20, "gae_lambda": 0.9, "max_grad_norm": 1.0, "vf_coef": 0.4146619399905236, "net_arch": "medium", "activation_fn": "relu", "log_std_init": -3.9248407982545794}
algo: ppo
description: 'PPO, from scratch (u = u_limit a) or residual (u = u_base + scale a);
  tuned: study ''ppo_rl_v0'' trial 0, mean eval return -197.379'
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
  norm_reward: true
  clip_obs: 10.0
  clip_reward: 10.0
eval:
  freq: 20000
  n_episodes: 3
checkpoint_freq: 50000
torch_threads: 1
scratch:
  u_limit: 10000.0
residual:
  scale: 8000.0
  include_base_action_in_obs: false
  zero_init: true
  log_std_init: -1.6
  warmup_steps: 4096
  hyperparams: {}
hyperparams:
  policy: MlpPolicy
  n_steps: 64
  batch_size: 128
  n_epochs: 20
  learning_rate: 0.0019625245852390133
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.3
  ent_coef: 2.668187524237041e-08
  vf_coef: 0.4146619399905236
  max_grad_norm: 1.0
  policy_kwargs:
    net_arch:
      pi:
      - 256
      - 256
      vf:
      - 256
      - 256
    activation_fn: relu
    log_std_init: -3.9248407982545794
