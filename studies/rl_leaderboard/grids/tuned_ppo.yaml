# A grid of the tuned PPO config (configs/train/tuned/ppo_QuantizedElectromechRL-v0.yaml,
# study ppo_rl_v0_i12 in results/rl/tune/ppo_RL-v0: 20 trials of 320k env steps, best 188.3 at
# trial 13 against 117.0 for the shipped configs/train/ppo.yaml at the same seed and step):
# PPO from scratch (the tuned action scale, 10000 rad/s^3 = 67 % of the supply) and residual on
# the paper controller (the tuned hyperparameters; residual.* as shipped: tuned for scratch only)
# on RL-v0, and from scratch on -Robust-v0 (tuned on RL-v0, transferred); 5 seeds, 2M env steps,
# the verdict grid's evaluation and plateau rule. Study verdict_tuned; rows "ppo (verdict_tuned)".
#   predef sweep --grid studies/rl_leaderboard/grids/tuned_ppo.yaml          (any number of workers)
study: verdict_tuned
out: results/rl/verdict_tuned
heartbeat: 60
order: seed
set:
  eval.n_episodes: 5
  normalize.norm_reward: false
  eval.plateau_fraction: 0.2
  checkpoint_freq: 100000
  eval.freq: 40000
blocks:
  - group: RL-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [none, paper]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
    config: {ppo: configs/train/tuned/ppo_QuantizedElectromechRL-v0.yaml}
  - group: RL-Robust-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-Robust-v0]
    base: [none]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
    config: {ppo: configs/train/tuned/ppo_QuantizedElectromechRL-v0.yaml}
