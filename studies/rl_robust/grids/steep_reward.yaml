# The Robust-v0 target (the best learned IQM normalised score above every analytic
# controller's): verdict_tuned2's PPO on Robust-v0 ties the model oracle (seed 0's best model
# 101.53 [101.03, 101.83] against 101.49 [100.67, 101.87]). Here it trains on precision_tight's
# reward (100 min(e^2, (0.1 rad)^2), band bonus within 0.005 rad; studies/rl_precision/grids/steep_reward.yaml
# says why), which on RL-v0 gave the residual on the paper controller a 0.003 rad error after T_j,
# and is evaluated on Robust-v0's own reward (eval_env_overrides.reward: the RL ids' mapping):
# from scratch with the config tuned on Robust-v0 (configs/train/tuned/ppo_QuantizedElectromechRL-Robust-v0.yaml)
# and as the residual on the paper controller (configs/train/ppo.yaml, precision_tight's settings).
# 5 seeds, 2M env steps, the verdict grid's evaluation and plateau rule.
# Rows "ppo (robust_tight)" and "ppo_res (robust_tight)".
#   bash studies/rl_robust/run.sh steep_reward   (one per core)
study: robust_tight
out: results/rl/robust_tight
heartbeat: 60
order: seed
set:
  eval.n_episodes: 5
  normalize.norm_reward: false
  eval.plateau_fraction: 0.2
  checkpoint_freq: 100000
  eval.freq: 40000
  env_overrides.reward: {tracking_weight: 100.0, error_clip: 0.1, effort_weight: 0.01,
                         effort_scale: 14953.296631697473, band: 0.005, band_bonus: 0.1,
                         divergence_penalty: remaining}
  eval_env_overrides.reward: {tracking_weight: 1.0, error_clip: 1.0, effort_weight: 0.01,
                              effort_scale: 14953.296631697473, band: 0.05, band_bonus: 0.1,
                              divergence_penalty: remaining}
blocks:
  - group: RL-Robust-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-Robust-v0]
    base: [none]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
    config: {ppo: configs/train/tuned/ppo_QuantizedElectromechRL-Robust-v0.yaml}
  - group: RL-Robust-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-Robust-v0]
    base: [paper]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
