# The precision and residual-IAE targets: verdict_tuned_residual's seed-3 best model (the residual
# on the tuned controller, results/rl/verdict_tuned_residual/RL-v0/ppo_res_tuned_s3: IQM IAE 98.9 %
# below the tuned controller's, all 1000 Monte Carlo starts settled, worst max|e| after T_j 0.0498
# rad, the only one of its row's 5 seeds to meet the residual-IAE target) fine-tuned (init_from) at
# a third of its tuned learning rate on precision_tight's reward
# (studies/rl_precision/grids/steep_reward.yaml says why), as precision_tight_finetune did for the
# residual on the paper controller; the residual on the tuned controller trained on that reward from
# scratch ends Monte Carlo starts at a limit (precision_tight_residual_tuned). Evaluated on RL-v0's
# own reward. 5 seeds, 1M env steps.
# Rows "ppo_res_tuned (precision_tight_finetune_tuned)".
#   bash studies/rl_precision/run.sh steep_reward_finetune_tuned   (one per core)
study: precision_tight_finetune_tuned
out: results/rl/precision_tight_finetune_tuned
heartbeat: 60
order: seed
set:
  init_from.run: results/rl/verdict_tuned_residual/RL-v0/ppo_res_tuned_s3
  init_from.which: best
  hyperparams.learning_rate: 1.7e-4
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
    timesteps: 1000000
    seed: [0, 1, 2, 3, 4]
    config: {ppo: configs/train/tuned/ppo_residual_tuned_QuantizedElectromechRL-v0.yaml}
