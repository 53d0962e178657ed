# Grids of the off-policy configs tuned by studies/rl_tuning that had none yet, at the verdict grid's
# off-policy budget (300k env steps), evaluation and plateau rule, 5 seeds:
# * SAC from scratch on -Robust-v0 with the config tuned on RL-v0 (study sac_rl_v0_i12 trial 0; in
#   verdict_tuned2 it reaches IQM score 100.0 on RL-v0, where the shipped config scores 19.6; the
#   shipped config scores -13.5 on Robust-v0 in verdict2);
# * TD3 residual on the tuned controller on RL-v0 with its tuned config (study
#   td3_res_tuned_rl_v0_i12 trial 8, the first of 14 trials above the shipped config: 108.5 against
#   -621.8 at 60k steps).
# Rows "sac (verdict_tuned3)" (Robust-v0) and "td3_res_tuned (verdict_tuned3)" (RL-v0).
#   bash studies/rl_leaderboard/run.sh tuned_offpolicy_transfer   (one per core)
study: verdict_tuned3
out: results/rl/verdict_tuned3
heartbeat: 60
order: seed
set:
  eval.n_episodes: 5
  normalize.norm_reward: false
  eval.plateau_fraction: 0.2
  checkpoint_freq: 25000
  eval.freq: 10000
blocks:
  - group: RL-Robust-v0
    algo: [sac]
    task: [predef_env/QuantizedElectromechRL-Robust-v0]
    base: [none]
    timesteps: 300000
    seed: [0, 1, 2, 3, 4]
    config: {sac: configs/train/tuned/sac_QuantizedElectromechRL-v0.yaml}
  - group: RL-v0
    algo: [td3]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [tuned]
    timesteps: 300000
    seed: [0, 1, 2, 3, 4]
    config: {td3: configs/train/tuned/td3_residual_tuned_QuantizedElectromechRL-v0.yaml}
