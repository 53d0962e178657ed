# The precision target, model selection on the target itself: precision_wide's training
# (bit-identical: the precision reward, starts U(-3, 3)^3, same seeds) with the best model chosen on
# 10 evaluation episodes from U(-3, 3)^3 scored with the *precision* reward (band bonus within 0.01
# rad), so the chosen model is the one that both survives wide starts (an early end costs the steps
# left) and holds 0.01 rad. precision_wide_select chose on RL-v0's reward (band 0.05) and got
# survivors at 0.05 rad. `predef evaluate|montecarlo` and the report still use the official RL-v0
# task.
#   predef sweep --grid studies/rl_precision/grids/narrow_band_precise_selection.yaml
study: precision_wide_select_precise
out: results/rl/precision_wide_select_precise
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
                              effort_scale: 14953.296631697473, band: 0.01, band_bonus: 0.1,
                              divergence_penalty: remaining}
blocks:
  - group: RL-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [none]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
