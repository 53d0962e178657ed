# The precision target: the precision grid's residual on the paper controller, seed 2's best model
# (results/rl/precision/RL-v0/ppo_res_s2: all 1000 Monte Carlo starts settled, max|e| after T_j
# 0.0238 rad from every start), fine-tuned (train-config key init_from) at a third of its
# learning rate on precision_tight's reward (100 min(e^2, (0.1 rad)^2), band bonus within
# 0.005 rad; studies/rl_precision/grids/steep_reward.yaml says why), on RL-v0's starts, evaluated on
# RL-v0's own reward. 3 seeds (the seed changes the new samples only), 1M env steps.
# Rows "ppo_res (precision_tight_finetune)".
#   bash studies/rl_precision/run.sh steep_reward_finetune
study: precision_tight_finetune
out: results/rl/precision_tight_finetune
heartbeat: 60
order: seed
set:
  init_from.run: results/rl/precision/RL-v0/ppo_res_s2
  init_from.which: best
  hyperparams.learning_rate: 1.0e-4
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
    base: [paper]
    timesteps: 1000000
    seed: [0, 1, 2]
