# The precision target by fine-tuning (train config key init_from): the precision grid's seed-2
# best model (results/rl/precision/RL-v0/ppo_s2, best_model.zip: max|e| after T_j 0.0049 rad on all 850
# Monte Carlo starts inside U(-1, 1)^3, but its episodes from ||x0|| >= 1.29 end at the 4.8 A
# current limit within 0.2 s: it brakes from ~11 rad/s with nearly full reverse voltage) trained
# further on starts U(-3, 3)^3 (which cover the Monte Carlo's), at a third of its learning rate,
# on the same precision reward, with the EvalCallback's 10 episodes from U(-3, 3)^3 too (the
# evaluation reward is RL-v0's own). 5 seeds (the seed changes the new samples only), 1M env steps.
#   predef sweep --grid studies/rl_precision/grids/narrow_band_finetune.yaml
study: precision_finetune
out: results/rl/precision_finetune
heartbeat: 60
order: seed
set:
  init_from.run: results/rl/precision/RL-v0/ppo_s2
  init_from.which: best
  hyperparams.learning_rate: 1.0e-4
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
    timesteps: 1000000
    seed: [0, 1, 2, 3, 4]
