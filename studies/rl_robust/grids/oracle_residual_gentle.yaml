# The Robust-v0 target: robust_oracle_residual with a gentler residual. There (residual scale
# 8000 rad/s^3 = 54 % of the supply, std 0.2, lr 3e-4) seed 0's evaluations rose from the
# oracle's level to 185.4 at 80k env steps and then collapsed to -950..-3000 (episodes ended at a
# limit) by 300k. Here the residual has a quarter of the authority (2000 rad/s^3, 13 % of the
# supply), std 0.1 (log_std_init -2.3), lr 1e-4 and a KL target of 0.01 (SB3 PPO target_kl: an
# update stops its epochs when the policy moves further), and no plateau floor (it starts at
# the oracle, near its best). Otherwise robust_oracle_residual's. Rows
# "ppo_res_oracle (robust_oracle_residual_gentle)".
#   bash studies/rl_robust/run.sh oracle_residual_gentle   (one per core)
study: robust_oracle_residual_gentle
out: results/rl/robust_oracle_residual_gentle
heartbeat: 60
order: seed
set:
  eval.n_episodes: 5
  normalize.norm_reward: false
  eval.plateau_fraction: 0.2
  residual.scale: 2000.0
  residual.log_std_init: -2.3
  hyperparams.learning_rate: 1.0e-4
  hyperparams.target_kl: 0.01
  checkpoint_freq: 100000
  eval.freq: 40000
blocks:
  - group: RL-Robust-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-Robust-v0]
    base: [configs/controller/oracle.yaml]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
