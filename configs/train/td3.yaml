# TD3 on the quantized dawson1994 plant (rl-baselines3-zoo style; `hyperparams` are SB3 TD3(...)
# keyword arguments, plus zoo's noise_type/noise_std). Unknown keys are an error.
# predef train --algo td3 [--residual] --timesteps 15000 --seed 0 --out runs/rl/td3_s0
algo: td3
description: "TD3, from scratch (u = u_limit a) or residual (u = u_base + scale a)"
run_config: ../dawson1994.yaml
n_timesteps: 15000
n_envs: 4                        # rows of the batched vector env
env_overrides:
  t_final: 25.0                  # s; evaluation uses the full 40 s
eval_env_overrides: {}
obs_exclude: [t_over_T]
normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
eval:
  freq: 5000
  n_episodes: 3
checkpoint_freq: 10000
checkpoint_keep: 2                # newest checkpoints kept in RUN/checkpoints (0: all); resume needs one
torch_threads: 1
# scratch.u_limit and residual.scale are rad/s^3 on every env; where the action is a supply fraction
# (the RL ids) the wrappers and the loader divide them by the env's u_max = v0_max/(M L), 14953
# rad/s^3 at 24 V (agents.learning.residual.u_per_action): 10000 -> 67 % of the supply.
scratch:
  u_limit: 10000.0               # rad/s^3
residual:
  scale: 8000.0                  # rad/s^3 (~13 V); tracking sin t needs ~5800 (9.4 V) of feedforward
  clip_base: true                # u = clip(u_base, +-u_max) + scale a: a saturated base stays correctable
                                 # (results/rl/residual_ablation/summary.md: no seed spun, lowest IAE)
  include_base_action_in_obs: false  # true destabilised SAC/TD3 in pilots (docs/RL_RESULTS.md)
  zero_init: true
  noise_std: 0.05                # Gaussian action noise on a (~400 rad/s^3)
  warmup_steps: 2000
  hyperparams:
    learning_starts: 100         # uniform random actions (+-scale) until then: keep it short
    target_policy_noise: 0.05
    target_noise_clip: 0.1
hyperparams:
  policy: MlpPolicy
  learning_rate: 1.0e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  tau: 0.005
  gamma: 0.99
  # Speed: 4 envs, one vector step (4 transitions) then 2 gradient steps: an
  # update-to-data ratio of 0.5 instead of 1 (fewer gradient steps per env step buys speed;
  # SB3's defaults are 1 env, train_freq 1, gradient_steps 1).
  train_freq: 1                  # vector steps (4 transitions each)
  gradient_steps: 2
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  noise_type: normal
  noise_std: 0.1
  policy_kwargs:
    net_arch: [64, 64]
