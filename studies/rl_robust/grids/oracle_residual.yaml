# The Robust-v0 target (the best learned IQM normalised score above every analytic
# controller's): PPO from scratch ties the model oracle there (robust_tight seed 0: 101.71
# [101.27, 101.93] against 101.49 [100.67, 101.87]). The oracle is exact feedback linearisation of
# the nominal model (configs/controller/oracle.yaml); on Robust-v0 the plant's parameters are drawn
# within +-30 % of it each episode, and its current limit is derated by that margin. Here PPO
# learns a residual on the oracle (u = oracle + scale a, the residual wrapper's usual zero-initialised
# actor, so training starts at the oracle's own return), on Robust-v0's own reward: can learning
# correct the model mismatch the oracle cannot see? 5 seeds, 2M env steps, the verdict grid's
# evaluation, the plateau rule with a 1M floor (eval.plateau_min_steps; studies/rl_precision/grids/steep_reward_patient.yaml
# says why). Rows "ppo_res_oracle (robust_oracle_residual)".
#   bash studies/rl_robust/run.sh oracle_residual   (one per core)
study: robust_oracle_residual
out: results/rl/robust_oracle_residual
heartbeat: 60
order: seed
set:
  eval.n_episodes: 5
  normalize.norm_reward: false
  eval.plateau_fraction: 0.2
  eval.plateau_min_steps: 1000000
  checkpoint_freq: 100000
  eval.freq: 40000
blocks:
  - group: RL-Robust-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-Robust-v0]
    base: [configs/controller/oracle.yaml]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
