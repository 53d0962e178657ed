# rl_zoo3 hyperparameters for PPO on every id predef_env registers (rl_zoo3's format: one file
# per algorithm, keyed by env id; SB3 PPO keyword arguments plus zoo keys such as n_envs,
# n_timesteps, normalize, env_kwargs, env_wrapper). tests/test_entry_points.py checks that each
# registered id has an entry and that train/enjoy run with it. The values are the project's own
# PPO settings (configs/train/ppo.yaml); they are a starting point, not tuned for these ids.
#
#   python -m rl_zoo3.train --algo ppo --env predef_env/QuantizedElectromechRL-v0 \
#       --gym-packages predef_env --conf-file agents.configs.zoo.ppo -f logs/ --seed 0
#   (agents.configs.zoo.ppo: this file, from any directory; in a checkout the path
#   configs/zoo/ppo.yml works too)
#   python -m rl_zoo3.enjoy --algo ppo --env predef_env/QuantizedElectromechRL-v0 \
#       --gym-packages predef_env -f logs/ --exp-id 0 -n 4000
#   # rl_zoo3 2.9's record_video has no --gym-packages: import predef_env first
#   python -c "import predef_env, runpy; runpy.run_module('rl_zoo3.record_video', run_name='__main__')" \
#       --algo ppo --env predef_env/QuantizedElectromechRL-v0 -f logs/ --exp-id 0 -n 1000 -o videos/
#
# (--exp-id 0: the latest run; add -n 2048 to train for a smoke test, --no-render to enjoy
# without a window.)

# RL task ids: actions are the supply fraction in [-1, 1], observations and rewards O(1).
predef_env/QuantizedElectromechRL-v0: &rl
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  n_steps: 512
  batch_size: 128
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

predef_env/QuantizedElectromechRL-Robust-v0:
  <<: *rl

# The reproduction id keeps the paper's units (u in rad/s^3, raw observations): bound u to
# +-1e4 rad/s^3 (about 16 V on the paper plant), rescale the action to [-1, 1] and normalise
# the observations (VecNormalize), as the project's scratch runs do.
predef_env/QuantizedElectromech-v0:
  <<: *rl
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_kwargs:
    u_max: 10000.0
  env_wrapper:
    - gymnasium.wrappers.RescaleAction:
        min_action: -1.0
        max_action: 1.0
