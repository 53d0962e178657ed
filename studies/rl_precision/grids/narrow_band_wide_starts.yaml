# The precision target over the Monte Carlo's whole start distribution: the precision grid's PPO from
# scratch (band bonus within 0.01 rad in training, RL-v0's own reward in evaluation) with training
# starts x(0) ~ U(-3, 3)^3 (env_overrides.x0_range), which covers the 1000 Monte Carlo starts
# (||x0|| up to 3); evaluation episodes keep RL-v0's U(-1, 1)^3 (eval_env_overrides.x0_range).
# The precision grid's failures were all starts outside U(-1, 1)^3 (results/rl/precision/summary.md).
#   predef sweep --grid studies/rl_precision/grids/narrow_band_wide_starts.yaml
# The precision target (worst max|e| after T_j <= 0.01 rad): is the 0.03 rad of the best RL-v0
# policies a limit of learning or of the task's reward? RL-v0's reward barely pays for precision
# below its 0.05 rad band: a steady 0.03 rad error costs e^2 = 9e-4 per step, about 3 of a return
# of 190 over the 35 s after T_j. Here PPO (from scratch and residual on the paper controller,
# the verdict grid's settings otherwise) trains on RL-v0 with the band bonus paid only within
# 0.01 rad (env_overrides.reward; the rest of the mapping is RL-v0's), and is evaluated on RL-v0
# itself: eval_env_overrides.reward is RL-v0's own mapping, so the EvalCallback, `predef
# evaluate|montecarlo` and the normalised score see the official task.
#   predef sweep --grid studies/rl_precision/grids/narrow_band.yaml
#   predef report ... --results results/rl/precision   (rows "ppo (precision)", "ppo_res (precision)")
study: precision_wide
out: results/rl/precision_wide
heartbeat: 60
order: seed
set:
  eval.n_episodes: 5
  scratch.u_limit: null
  normalize.norm_reward: false
  eval.plateau_fraction: 0.2
  checkpoint_freq: 100000
  eval.freq: 40000
  env_overrides.reward: {tracking_weight: 1.0, error_clip: 1.0, effort_weight: 0.01,
                         effort_scale: 14953.296631697473, band: 0.01, band_bonus: 0.1,
                         divergence_penalty: remaining}
  env_overrides.x0_range: [3.0, 3.0, 3.0]
  eval_env_overrides.x0_range: [1.0, 1.0, 1.0]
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
