# The Robust-v0 target: robust_oracle_residual (PPO residual on the model oracle on Robust-v0) trained
# on precision_tight's steep reward (100 min(e^2, (0.1 rad)^2), band bonus within 0.005 rad;
# studies/rl_precision/grids/steep_reward.yaml says why) and evaluated on Robust-v0's own reward
# (eval_env_overrides.reward), as robust_tight did for PPO from scratch. There, on Robust-v0's own
# reward, seed 2's best model beat the oracle on 17 of 20 paired episodes by a median 0.054 score
# points; the steep reward pays for the small errors that the e^2 term ignores. No plateau floor
# (the residual starts at the oracle, near its best). 5 seeds, 2M env steps.
# Rows "ppo_res_oracle (robust_oracle_residual_tight)".
#   bash studies/rl_robust/run.sh oracle_residual_steep_reward   (one per core)
study: robust_oracle_residual_tight
out: results/rl/robust_oracle_residual_tight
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
    base: [configs/controller/oracle.yaml]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
