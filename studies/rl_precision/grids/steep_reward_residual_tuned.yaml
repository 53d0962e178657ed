# The precision and residual-IAE targets: the residual on the tuned controller (verdict_tuned_residual's
# config, configs/train/tuned/ppo_residual_tuned_QuantizedElectromechRL-v0.yaml, study trial 19) trained on
# precision_tight's reward (100 min(e^2, (0.1 rad)^2), band bonus within 0.005 rad;
# studies/rl_precision/grids/steep_reward.yaml says why) and evaluated on RL-v0's own reward.
# verdict_tuned_residual's seed-3 best model meets the residual-IAE target with a worst max|e| after
# T_j of 0.0498 rad, inside the 0.05 rad band by 0.0002; its other four seeds hold 0.052-0.063 rad
# and settle none. 5 seeds, 2M env steps, the verdict grid's evaluation and plateau rule.
# Rows "ppo_res_tuned (precision_tight_residual_tuned)".
#   bash studies/rl_precision/run.sh steep_reward_residual_tuned   (one per core)
study: precision_tight_residual_tuned
out: results/rl/precision_tight_residual_tuned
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
  - group: RL-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [tuned]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
    config: {ppo: configs/train/tuned/ppo_residual_tuned_QuantizedElectromechRL-v0.yaml}
