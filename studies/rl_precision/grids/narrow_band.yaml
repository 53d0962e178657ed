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
study: precision
out: results/rl/precision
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
  eval_env_overrides.reward: {tracking_weight: 1.0, error_clip: 1.0, effort_weight: 0.01,
                              effort_scale: 14953.296631697473, band: 0.05, band_bonus: 0.1,
                              divergence_penalty: remaining}
blocks:
  - group: RL-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [paper, none]
    timesteps: 2000000
    seed: [0, 1, 2]
