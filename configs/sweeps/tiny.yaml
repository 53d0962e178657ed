# A tiny grid for tests and CI (seconds per point): SAC and PPO from scratch and residual on the
# paper controller, 2 seeds, a few hundred env steps of 1 s episodes on the dawson1994 run config.
# predef sweep --grid configs/sweeps/tiny.yaml --out runs/sweeps/tiny [--storage URL]
# predef sweep --grid configs/sweeps/tiny.yaml --out runs/sweeps/tiny --status
study: tiny
out: runs/sweeps/tiny
heartbeat: 5
env: {t_final: 1.0, predefined_time: 0.5}
set:
  eval_env_overrides: {t_final: 1.0}
  eval.freq: 100
  eval.n_episodes: 1
  checkpoint_freq: 100
  residual.warmup_steps: 50
  hyperparams.policy_kwargs.net_arch: [8, 8]
blocks:
  - group: tiny
    algo: [sac]
    task: [configs/dawson1994.yaml]
    base: [none, paper]
    timesteps: 300
    seed: [0, 1]
    set: {hyperparams.learning_starts: 50, hyperparams.batch_size: 32, hyperparams.buffer_size: 1000,
          residual.hyperparams.learning_starts: 20}
  - group: tiny
    algo: [ppo]
    task: [configs/dawson1994.yaml]
    base: [none]
    timesteps: 256
    seed: [0]
    set: {n_envs: 2, hyperparams.n_steps: 64, hyperparams.batch_size: 32, hyperparams.n_epochs: 2,
          hyperparams.policy_kwargs.net_arch: {pi: [8, 8], vf: [8, 8]}}
