# rl_zoo3 hyperparameters for SAC on every id predef_env registers (format and commands as in
# configs/zoo/ppo.yml, with --algo sac). The values are the project's own SAC settings
# (configs/train/sac.yaml); a starting point, not tuned for these ids.

predef_env/QuantizedElectromechRL-v0: &rl
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  learning_rate: !!float 3e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.99

predef_env/QuantizedElectromechRL-Robust-v0:
  <<: *rl

# The reproduction id in the paper's units: bounded, rescaled and normalised (see ppo.yml).
predef_env/QuantizedElectromech-v0:
  <<: *rl
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_kwargs:
    u_max: 10000.0
  env_wrapper:
    - gymnasium.wrappers.RescaleAction:
        min_action: -1.0
        max_action: 1.0
