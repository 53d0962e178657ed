# PPO on the quantized dawson1994 plant (rl-baselines3-zoo style: one file per algorithm;
# `hyperparams` are Stable-Baselines3 PPO(...) keyword arguments; policy_kwargs.activation_fn
# is a name: tanh, relu, ...). Loaded by agents.learning.config.load_train_config; unknown keys are an error.
# predef train --algo ppo [--residual] --timesteps 60000 --seed 0 --out runs/rl/ppo_s0
algo: ppo
description: "PPO, from scratch (u = u_limit a) or residual (u = u_base + scale a)"
run_config: ../dawson1994.yaml   # env (plant dawson1994, hysteresis quantizer, dt 0.01 s) + controller
n_timesteps: 60000
n_envs: 64                       # rows of the batched vector env (QuantizedElectromechVectorEnv)
env_overrides:
  t_final: 25.0                  # s; training episodes end 5 s after T_j (evaluation: the full 40 s)
eval_env_overrides: {}
obs_exclude: [t_over_T]          # time-invariant policy (see agents/learning/training.py docstring)
# norm_reward false (it was true): on the RL ids VecNormalize's reward scaling divides every
# reward by a running return std that the end penalty's returns of about -4000 inflate, and
# PPO from scratch then stalled (best evaluation return 100 and 50 on seeds 0 and 1, against
# 190 without it: results/rl/norm_reward/summary.md, bash studies/rl_reward_normalisation/run.sh).
normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0, clip_reward: 10.0}
eval:
  freq: 20000                    # env steps between EvalCallback evaluations (~1 s each: 4000 steps)
  n_episodes: 3                  # held-out seeds 100000.. (full 40 s episodes)
checkpoint_freq: 50000
checkpoint_keep: 2                # newest checkpoints kept in RUN/checkpoints (0: all); resume needs one
torch_threads: 1                 # shared 2-core machine
# scratch.u_limit and residual.scale are rad/s^3 on every env; where the action is a supply fraction
# (the RL ids) the wrappers and the loader divide them by the env's u_max = v0_max/(M L), 14953
# rad/s^3 at 24 V (agents.learning.residual.u_per_action): 10000 -> 67 % of the supply.
scratch:
  u_limit: 10000.0               # rad/s^3 (~16 V); a = +-1 -> u = +-u_limit
residual:
  scale: 8000.0                  # rad/s^3 (~13 V) of residual authority at a = +-1
  clip_base: true                # u = clip(u_base, +-u_max) + scale a: a saturated base stays correctable
                                 # (results/rl/residual_ablation/summary.md: no seed spun, lowest IAE)
  include_base_action_in_obs: false  # true destabilised SAC/TD3 in pilots (docs/RL_RESULTS.md)
  zero_init: true                # final actor layer = 0: starts exactly at the analytic controller
  log_std_init: -1.6             # std 0.2 -> ~1600 rad/s^3 (PPO needs more than SAC/TD3 to move)
  warmup_steps: 4096             # actor held for the first 2 rollouts (value-head warm-up)
  hyperparams: {}
hyperparams:
  policy: MlpPolicy
  # Speed: 64 envs x 64 steps = 4096 samples per update (was 4 x 512 = 2048), and
  # minibatches of 1024 for 5 epochs: 20 gradient steps per update instead of 160, i.e. 16x
  # fewer per sample. A 0.64 s rollout per env is shorter than the 1 s horizon (gamma), so
  # GAE bootstraps from the value function there (SB3 does, as for any truncated rollout).
  n_steps: 64                    # per env -> 4096 samples per update
  batch_size: 1024
  n_epochs: 5
  learning_rate: 3.0e-4
  gamma: 0.99                    # 1 s horizon at dt = 0.01 s
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [64, 64]}
    activation_fn: tanh
    log_std_init: -1.0
