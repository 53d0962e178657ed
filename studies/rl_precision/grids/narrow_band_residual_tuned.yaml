# The precision and residual-IAE targets: the residual on the tuned controller with its tuned config
# (configs/train/tuned/ppo_residual_tuned_QuantizedElectromechRL-v0.more_trials.yaml, study
# ppo_res_tuned_rl_v0_i12 trial 32) trained on the precision grid's reward (RL-v0's mapping with the
# band bonus paid only within 0.01 rad; studies/rl_precision/grids/narrow_band.yaml says why) and evaluated on
# RL-v0's own reward (eval_env_overrides.reward). verdict_tuned_residual's policies cut the tuned
# controller's IAE by 98.9 % but keep a periodic 0.049-0.063 rad error after T_j, just above the
# 0.05 rad band that RL-v0's reward pays for; here the reward pays only for 0.01 rad. 5 seeds, 2M
# env steps, the verdict grid's evaluation and plateau rule. Rows "ppo_res_tuned (precision_residual)".
#   predef sweep --grid studies/rl_precision/grids/narrow_band_residual_tuned.yaml
study: precision_residual
out: results/rl/precision_residual
heartbeat: 60
order: seed
set:
  eval.n_episodes: 5
  normalize.norm_reward: false
  eval.plateau_fraction: 0.2
  checkpoint_freq: 100000
  eval.freq: 40000
  env_overrides.reward: {tracking_weight: 1.0, error_clip: 1.0, effort_weight: 0.01,
                         effort_scale: 14953.296631697473, band: 0.01, band_bonus: 0.1,
                         divergence_penalty: remaining}
  eval_env_overrides.reward: {tracking_weight: 1.0, error_clip: 1.0, effort_weight: 0.01,
                              effort_scale: 14953.296631697473, band: 0.05, band_bonus: 0.1,
                              divergence_penalty: remaining}
blocks:
  - group: RL-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [tuned]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
    config: {ppo: configs/train/tuned/ppo_residual_tuned_QuantizedElectromechRL-v0.more_trials.yaml}
