# The Robust-v0 target (on -Robust-v0 the best learned policy's IQM normalised score above every
# analytic controller's; the oracle's is 101.5): verdict_tuned's Robust block (PPO from scratch
# with the RL-v0-tuned config, configs/train/tuned/ppo_QuantizedElectromechRL-v0.yaml) chose its
# best models on 5 evaluation episodes, whose mean is dominated by the episodes that end at a
# limit (-1000 on most evaluations, while the report's 20-episode IQM of seed 0's final model is
# 100.3). Here the EvalCallback averages 20 episodes, so the best model is chosen on a larger
# sample of Robust-v0's parameter draws; otherwise verdict_tuned's settings. 5 seeds, 2M env steps.
#   predef sweep --grid studies/rl_robust/grids/selection_20_episodes.yaml
study: robust_select
out: results/rl/robust_select
heartbeat: 60
order: seed
set:
  eval.n_episodes: 20
  normalize.norm_reward: false
  eval.plateau_fraction: 0.2
  checkpoint_freq: 100000
  eval.freq: 40000
blocks:
  - group: RL-Robust-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-Robust-v0]
    base: [none]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
    config: {ppo: configs/train/tuned/ppo_QuantizedElectromechRL-v0.yaml}
