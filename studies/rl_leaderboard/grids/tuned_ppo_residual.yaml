# The residual-IAE target: PPO residual on the tuned controller with its config tuned by studies/rl_tuning
# (configs/train/tuned/ppo_residual_tuned_QuantizedElectromechRL-v0.yaml: study
# ppo_res_tuned_rl_v0_i12 in results/rl/tune/ppo_res_tuned_RL-v0, best 102.9 at its 20th and last
# trial, the first to leave the current limit: std 0.86 at start instead of 0.2, lr 5e-4, gamma
# 0.98; every shipped-config point of the verdict grid stayed at -4430). 5 seeds, 2M env steps,
# the verdict grid's evaluation and plateau rule, on RL-v0 first (order: grid), then -Robust-v0
# (tuned on RL-v0, transferred). Study verdict_tuned_residual; rows "ppo_res_tuned (verdict_tuned_residual)".
#   predef sweep --grid studies/rl_leaderboard/grids/tuned_ppo_residual.yaml
study: verdict_tuned_residual
out: results/rl/verdict_tuned_residual
heartbeat: 60
order: grid
set:
  eval.n_episodes: 5
  normalize.norm_reward: false
  eval.plateau_fraction: 0.2
  checkpoint_freq: 100000
  eval.freq: 40000
blocks:
  - group: RL-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [tuned]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
    config: {ppo: configs/train/tuned/ppo_residual_tuned_QuantizedElectromechRL-v0.yaml}
  - group: RL-Robust-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-Robust-v0]
    base: [tuned]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
    config: {ppo: configs/train/tuned/ppo_residual_tuned_QuantizedElectromechRL-v0.yaml}
