# Grids of the configs tuned by studies/rl_tuning that had none.
#  - PPO from scratch on -Robust-v0 with the config tuned on Robust-v0 itself
#    (configs/train/tuned/ppo_QuantizedElectromechRL-Robust-v0.yaml, study ppo_rl_robust_v0_i12,
#    `bash studies/rl_tuning/run.sh ppo_robust`: 186.9 against the shipped config's -64.4 at 320k);
#    for the Robust-v0 target. The RL-v0-tuned config transferred badly (verdict_tuned's Robust row).
#  - SAC and TD3 from scratch on RL-v0 with their tuned configs (studies sac_rl_v0_i12 trial 0,
#    178.5 against -1252.7 at 60k, and td3_rl_v0_i12 trial 4, 120.6 against -4408.2), each with its
#    tuned action scale, rollout (train_freq, gradient_steps) and 8 envs.
# 5 seeds, the verdict grid's budgets (PPO 2M, SAC/TD3 300k), evaluation and plateau rule.
# Rows "ppo (verdict_tuned2)" on Robust-v0, "sac (verdict_tuned2)", "td3 (verdict_tuned2)" on RL-v0.
#   predef sweep --grid studies/rl_leaderboard/grids/tuned_robust_ppo_and_offpolicy.yaml      (two workers: bash studies/rl_leaderboard/run.sh tuned_robust_ppo_and_offpolicy, twice)
study: verdict_tuned2
out: results/rl/verdict_tuned2
heartbeat: 60
order: seed
set:
  eval.n_episodes: 5
  normalize.norm_reward: false
  eval.plateau_fraction: 0.2
blocks:
  - group: RL-Robust-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-Robust-v0]
    base: [none]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
    config: {ppo: configs/train/tuned/ppo_QuantizedElectromechRL-Robust-v0.yaml}
    set: {checkpoint_freq: 100000, eval.freq: 40000}
  - group: RL-v0
    algo: [sac, td3]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [none]
    timesteps: 300000
    seed: [0, 1, 2, 3, 4]
    config: {sac: configs/train/tuned/sac_QuantizedElectromechRL-v0.yaml,
             td3: configs/train/tuned/td3_QuantizedElectromechRL-v0.yaml}
    set: {checkpoint_freq: 25000, eval.freq: 10000}
