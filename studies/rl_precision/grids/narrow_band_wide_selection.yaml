# The precision target, model selection: precision_wide's training (the precision reward, starts
# U(-3, 3)^3) with the EvalCallback's episodes drawn from U(-3, 3)^3 too (10 episodes instead of 5),
# so the best model is the one that does best over starts like the Monte Carlo's, not only inside
# RL-v0's U(-1, 1)^3: precision_wide's best models were chosen in-box and failed from ||x0|| >=
# 1.29, where the learned policy brakes from ~11 rad/s with nearly full reverse voltage and the
# current passes 4.8 A within a few steps. The evaluation reward is still RL-v0's own; `predef
# evaluate|montecarlo` and the report use the official task (the eval starts here only choose the
# best model).
#   predef sweep --grid studies/rl_precision/grids/narrow_band_wide_selection.yaml
study: precision_wide_select
out: results/rl/precision_wide_select
heartbeat: 60
order: seed
set:
  eval.n_episodes: 10
  scratch.u_limit: null
  normalize.norm_reward: false
  eval.plateau_fraction: 0.2
  checkpoint_freq: 100000
  eval.freq: 40000
  env_overrides.reward: {tracking_weight: 1.0, error_clip: 1.0, effort_weight: 0.01,
                         effort_scale: 14953.296631697473, band: 0.01, band_bonus: 0.1,
                         divergence_penalty: remaining}
  env_overrides.x0_range: [3.0, 3.0, 3.0]
  eval_env_overrides.x0_range: [3.0, 3.0, 3.0]
  eval_env_overrides.reward: {tracking_weight: 1.0, error_clip: 1.0, effort_weight: 0.01,
                              effort_scale: 14953.296631697473, band: 0.05, band_bonus: 0.1,
                              divergence_penalty: remaining}
blocks:
  - group: RL-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [none]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
